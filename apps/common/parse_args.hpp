#pragma once
// The command line of every tool: parse errors as one line "<tool>: <message>" (exit 2), and
// input files and folders checked with what the file system said (a symlink loop, a name
// longer than the file system allows), not CLI11's "File does not exist" for every failure.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>

namespace fusion::apps {

/// Parses argv into `app`. --help prints the help and gives 0; a parse error prints ONE line
/// "<tool>: <message naming the flag>" and gives 2 (bad usage); nullopt when parsing succeeded.
inline std::optional<int> ParseArgs(CLI::App& app, int argc, char** argv, const std::string& tool) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string message = e.what();
    for (char& c : message)
      if (c == '\n' || c == '\r') c = ' ';
    std::cerr << tool << ": " << message << std::endl;
    return 2;
  }
  return std::nullopt;
}

namespace internal {
inline std::string CheckPath(const std::string& path, std::filesystem::file_type want) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (st.type() == std::filesystem::file_type::not_found) return path + ": no such file or directory";
  if (ec) return path + ": " + ec.message();  // ELOOP, ENAMETOOLONG, EACCES, ...
  if (want == std::filesystem::file_type::directory && st.type() != want) return path + ": not a directory";
  if (want == std::filesystem::file_type::regular && st.type() == std::filesystem::file_type::directory)
    return path + ": a directory, not a file";
  return "";
}
}  // namespace internal

/// CLI::ExistingFile with the file system's reason: "--rig: PATH: Too many levels of symbolic links".
inline CLI::Validator ExistingFile() {
  return CLI::Validator(
      [](std::string& p) { return internal::CheckPath(p, std::filesystem::file_type::regular); }, "FILE");
}
/// CLI::ExistingDirectory likewise.
inline CLI::Validator ExistingDirectory() {
  return CLI::Validator(
      [](std::string& p) { return internal::CheckPath(p, std::filesystem::file_type::directory); }, "DIR");
}

/// A number in [lo, hi] (or (lo, hi] with `lo_open`), NaN never: CLI::Range and
/// CLI::PositiveNumber let NaN through. The message names the flag: "--v-max: 1e9 is not in (0, 10] m/s".
inline CLI::Validator InRange(double lo, double hi, const std::string& unit, bool lo_open = false) {
  auto text = [](double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  };
  const std::string range = (lo_open ? "(" : "[") + text(lo) + ", " + text(hi) + "]" + (unit.empty() ? "" : " " + unit);
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (s.empty() || end != s.c_str() + s.size()) return "'" + s + "' is not a number";
        if (!(lo_open ? v > lo : v >= lo) || !(v <= hi)) return s + " is not in " + range;
        return "";
      },
      range);
}

}  // namespace fusion::apps
