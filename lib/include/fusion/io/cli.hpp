#pragma once
// The edge of every tool: runs its body and turns errors into the contract's exit codes with one
// clear line on stderr ("<tool>: <message>"), never a stack trace.
#include <functional>
#include <string>
#include <vector>

namespace fusion::io {

/// Runs `body`; fusion::Error -> its code, fusion::InternalError and other exceptions -> 1.
int RunTool(const std::string& tool, const std::function<int()>& body);

/// "1.5,-2,0.3" -> {1.5, -2, 0.3}: a command-line list of numbers. An item that is not a number,
/// or a count that is none of `counts`, is an InputError naming `flag` and the text.
std::vector<double> ParseNumberList(const std::string& text, const std::vector<size_t>& counts, const std::string& flag);

/// A planar pose on the command line (fusion-plan --goal, fusion-sim --start): "X,Y" (metres; then
/// theta_rad is 0 and has_theta false) or, when `theta_allowed`, "X,Y,THETA" with THETA in radians,
/// as every angle of the project (rig.yaml's rpy, the pose streams). InputError naming `flag` and
/// the text for an item that is not a number, a wrong count, a number that is not finite, and a
/// THETA beyond 2 pi: degrees written where radians are meant (`--goal 10,5,90`), whose message
/// gives the value in radians.
struct PoseArg {
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;
  bool has_theta = false;
};
PoseArg ParsePoseArg(const std::string& text, const std::string& flag, bool theta_allowed);

}  // namespace fusion::io
