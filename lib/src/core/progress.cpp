#include "fusion/core/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace fusion {

Progress::Progress(std::string label, std::size_t total, bool enabled)
    : label_(std::move(label)), total_(total), enabled_(enabled),
      start_(std::chrono::steady_clock::now()), last_(start_ - std::chrono::seconds(1)) {}

bool Progress::StderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

void Progress::Update(std::size_t done) {
  if (!enabled_ || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < std::chrono::milliseconds(100) && done != total_) return;
  last_ = now;
  const double elapsed_s = std::chrono::duration<double>(now - start_).count();
  if (total_ > 0) {
    const double frac = static_cast<double>(done) / static_cast<double>(total_);
    const int bar = static_cast<int>(frac * 30.0);
    std::fprintf(stderr, "\r%s [%-30.*s] %zu/%zu %5.1f s", label_.c_str(), bar,
                 "==============================", done, total_, elapsed_s);
  } else {
    std::fprintf(stderr, "\r%s %zu %5.1f s", label_.c_str(), done, elapsed_s);
  }
  std::fflush(stderr);
}

void Progress::Finish() {
  if (!enabled_ || finished_) return;
  finished_ = true;
  std::fprintf(stderr, "\n");
}

Progress::~Progress() { Finish(); }

}  // namespace fusion
