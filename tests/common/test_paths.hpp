#pragma once
// Paths for tests: the source tree's datasets/ and a fresh scratch directory per test.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace fusion::test {

inline std::filesystem::path SourceDir() { return FUSION_SOURCE_DIR; }
inline std::filesystem::path DatasetsDir() { return SourceDir() / "datasets"; }
inline std::filesystem::path ToolPath(const std::string& tool) {
  return std::filesystem::path(FUSION_BINARY_DIR) / "bin" / tool;
}

/// A fresh directory named after the running test, under the build tree.
inline std::filesystem::path ScratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path p = std::filesystem::path(FUSION_BINARY_DIR) / "test-scratch" /
                            (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// Runs a shell command; returns its exit code, with stdout+stderr in *output.
inline int RunCommand(const std::string& command, std::string* output = nullptr) {
  const std::string full = command + " 2>&1";
  FILE* pipe = popen(full.c_str(), "r");
  if (!pipe) return -1;
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  const int status = pclose(pipe);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace fusion::test
