#pragma once
// OrderedPrefetch: runs a numbered list of independent jobs (e.g. decode and project depth frame j)
// on worker threads, a bounded number ahead of the consumer, and hands each result to the
// consumer when it asks for it. The consumer's order, and so the output, does not depend on the
// thread timing; a job's exception reaches the consumer when (and only when) it asks for that job.
#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "fusion/core/error.hpp"

namespace fusion::project {

template <typename Result>
class OrderedPrefetch {
 public:
  /// work(job, thread): computes job `job` (0..n_jobs-1) on worker `thread` (0..threads-1; for
  /// per-thread scratch). Jobs start in increasing order, at most `window` beyond the highest job
  /// the consumer has asked for (memory bound: window + jobs not yet released).
  using Work = std::function<Result(std::size_t job, std::size_t thread)>;

  OrderedPrefetch(std::size_t n_jobs, std::size_t window, std::size_t threads, Work work)
      : work_(std::move(work)), slots_(n_jobs), window_(std::max<std::size_t>(window, 1)) {
    FUSION_CHECK(threads >= 1, "OrderedPrefetch: needs a thread");
    for (std::size_t t = 0; t < threads; ++t) pool_.emplace_back([this, t] { Worker(t); });
  }
  ~OrderedPrefetch() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    work_cv_.notify_all();
    for (auto& t : pool_) t.join();
  }
  OrderedPrefetch(const OrderedPrefetch&) = delete;
  OrderedPrefetch& operator=(const OrderedPrefetch&) = delete;

  /// Waits for job `job` and returns its result (valid until Release(job)); rethrows the
  /// exception the job threw.
  Result& Get(std::size_t job) {
    FUSION_CHECK(job < slots_.size(), "OrderedPrefetch::Get: no such job");
    std::unique_lock<std::mutex> lock(mutex_);
    if (job + 1 > horizon_) {
      horizon_ = job + 1;
      work_cv_.notify_all();
    }
    done_cv_.wait(lock, [&] { return slots_[job].done; });
    Slot& s = slots_[job];
    FUSION_CHECK(!s.released, "OrderedPrefetch::Get: job already released");
    if (s.error) std::rethrow_exception(s.error);
    return *s.result;
  }
  /// Frees the result of `job` (it must have been got).
  void Release(std::size_t job) {
    std::lock_guard<std::mutex> lock(mutex_);
    slots_[job].result.reset();
    slots_[job].released = true;
  }

 private:
  struct Slot {
    std::optional<Result> result;
    std::exception_ptr error;
    bool done = false, released = false;
  };

  void Worker(std::size_t thread) {
    for (;;) {
      std::size_t job = 0;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        work_cv_.wait(lock, [&] { return stop_ || (next_ < slots_.size() && next_ < horizon_ + window_); });
        if (stop_) return;
        job = next_++;
      }
      std::optional<Result> result;
      std::exception_ptr error;
      try {
        result.emplace(work_(job, thread));
      } catch (...) {
        error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        slots_[job].result = std::move(result);
        slots_[job].error = error;
        slots_[job].done = true;
      }
      done_cv_.notify_all();
    }
  }

  Work work_;
  std::vector<Slot> slots_;
  std::size_t window_;
  std::size_t next_ = 0, horizon_ = 0;
  bool stop_ = false;
  std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  std::vector<std::thread> pool_;
};

}  // namespace fusion::project
