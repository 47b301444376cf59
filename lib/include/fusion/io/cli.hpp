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

}  // namespace fusion::io
