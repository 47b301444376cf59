#include "fusion/io/cli.hpp"

#include <yaml-cpp/exceptions.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <optional>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/core/types.hpp"

namespace fusion::io {
namespace {

// `text` with every control character (a newline, a NUL, ... of a value quoted from a hostile file
// or argument) written as \xNN: the tool's message stays one line of printable bytes.
std::string Printable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c != 0x7f) {
      out += ch;
    } else {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  return out;
}

}  // namespace

int RunTool(const std::string& tool, const std::function<int()>& body) {
  // OpenCV's own log lines ("[ WARN:0@...]", "[ERROR:0@...]") are not the tool's: its failures
  // reach the user as the tool's one line.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  try {
    return body();
  } catch (const Error& e) {
    std::cerr << tool << ": " << Printable(e.what()) << std::endl;
    return static_cast<int>(e.code());
  } catch (const InternalError& e) {
    std::cerr << tool << ": " << Printable(e.what()) << std::endl;
    return static_cast<int>(ExitCode::kInternal);
  } catch (const std::filesystem::filesystem_error& e) {
    // What the file system refused (a symlink loop, a name longer than it allows, no access):
    // the path is the user's input or output, not a bug of the tool.
    std::string paths = e.path1().string();
    if (!e.path2().empty()) paths += " -> " + e.path2().string();
    std::cerr << tool << ": " << Printable(paths) << ": " << e.code().message() << std::endl;
    return static_cast<int>(ExitCode::kInvalidInput);
  } catch (const cv::Exception& e) {
    std::cerr << tool << ": internal error (OpenCV): " << Printable(e.err) << std::endl;
    return static_cast<int>(ExitCode::kInternal);
  } catch (const std::exception& e) {
    std::cerr << tool << ": internal error: " << Printable(e.what()) << std::endl;
    return static_cast<int>(ExitCode::kInternal);
  }
}

namespace {
// The comma-separated items of `text` as numbers, with the items as written; nullopt and
// *bad set to the first item that is not a number.
std::optional<std::vector<double>> Numbers(const std::string& text, std::vector<std::string>* items,
                                           std::string* bad) {
  std::vector<double> v;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');) {
    try {
      size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      *bad = item;
      return std::nullopt;
    }
    items->push_back(item);
  }
  return v;
}
}  // namespace

std::vector<double> ParseNumberList(const std::string& text, const std::vector<size_t>& counts,
                                    const std::string& flag) {
  std::vector<std::string> items;
  std::string bad;
  const std::optional<std::vector<double>> v = Numbers(text, &items, &bad);
  if (!v) throw InputError(flag + " '" + text + "': '" + bad + "' is not a number");
  if (std::find(counts.begin(), counts.end(), v->size()) == counts.end()) {
    std::string n;
    for (size_t i = 0; i < counts.size(); ++i) n += (i ? " or " : "") + std::to_string(counts[i]);
    throw InputError(flag + " '" + text + "': expected " + n + " comma-separated numbers");
  }
  return *v;
}

PoseArg ParsePoseArg(const std::string& text, const std::string& flag, bool theta_allowed) {
  const std::string form = theta_allowed ? "X,Y or X,Y,THETA (metres, radians)" : "X,Y (metres)";
  std::vector<std::string> items;
  std::string bad;
  const std::optional<std::vector<double>> v = Numbers(text, &items, &bad);
  if (!v || (v->size() != 2 && !(theta_allowed && v->size() == 3)))
    throw InputError(flag + ": '" + text + "' is not " + form);
  for (const double x : *v)
    if (!std::isfinite(x)) throw InputError(flag + ": '" + text + "': the numbers must be finite");
  PoseArg pose{(*v)[0], (*v)[1], 0.0, v->size() == 3};
  if (pose.has_theta) {
    pose.theta_rad = (*v)[2];
    if (std::abs(pose.theta_rad) > 2.0 * kPi + 1e-9) {
      char rad[64];
      std::snprintf(rad, sizeof rad, "%.4f", pose.theta_rad * kPi / 180.0);
      throw InputError(flag + ": '" + text + "': THETA " + items[2] +
                       " is beyond 2 pi: THETA is in radians (" + items[2] + " degrees is " + rad + ")");
    }
  }
  return pose;
}

}  // namespace fusion::io
