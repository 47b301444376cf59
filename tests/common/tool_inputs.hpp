#pragma once
// Inputs for the end-to-end tests of the tools: a small simulated log, and the exact state of a
// folder to hold against after a run (an input must be left byte for byte as it was).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "common/test_paths.hpp"

namespace fusion::test {

/// Every file below `root` (relative path -> content): the exact state to compare against.
inline std::map<std::string, std::string> Snapshot(const std::filesystem::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    std::error_code ec;  // a symlink loop among the inputs is no regular file, and no error here
    if (!e.is_regular_file(ec)) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    files[e.path().lexically_relative(root).generic_string()] = s.str();
  }
  return files;
}

inline size_t Lines(const std::string& text) {
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
}

inline void WriteFile(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

/// A 6 m corridor, the paper's robot driving 3 s: a small but complete log (depth at 1/8), in
/// `dir`/run, its world file in `dir`/corridor.yaml.
inline std::filesystem::path SimLog(const std::filesystem::path& dir) {
  WriteFile(dir / "corridor.yaml",
            "rig: paper_robot\nstart: [1.0, 0.0, 0]\ngoal: [4.5, 0.0, 0]\nwalls:\n"
            "  - {from: [0, -1.55], to: [6, -1.55], thickness: 0.1, height: 2.5}\n"
            "  - {from: [0, 1.55], to: [6, 1.55], thickness: 0.1, height: 2.5}\n");
  std::string out;
  const int code =
      RunCommand(ToolPath("fusion-sim").string() + " --quiet --depth-decimation 8 --timeout 3 --world " +
                     (dir / "corridor.yaml").string() + " --out " + (dir / "run").string(),
                 &out);
  EXPECT_EQ(code, 0) << out;
  return dir / "run";
}

}  // namespace fusion::test
