#pragma once
// Progress for long work: a single updating line on stderr when stderr is a terminal, nothing
// otherwise (pipelines and CI stay quiet). No global state: each job owns its Progress.
#include <chrono>
#include <cstddef>
#include <string>

namespace fusion {

class Progress {
 public:
  /// `label` names the work ("calibrate: detecting"); total 0 means unknown.
  Progress(std::string label, std::size_t total, bool enabled);
  /// Enabled when stderr is a terminal and quiet is false.
  static bool StderrIsTerminal();
  void Update(std::size_t done);
  void Finish();
  ~Progress();

 private:
  std::string label_;
  std::size_t total_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace fusion
