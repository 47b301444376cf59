#include "fusion/core/time.hpp"

#include <algorithm>
#include <cstdlib>

namespace fusion {

std::optional<size_t> NearestWithin(const std::vector<TimeNs>& times, TimeNs t, TimeNs tolerance_ns) {
  if (times.empty()) return std::nullopt;
  auto it = std::lower_bound(times.begin(), times.end(), t);
  size_t best = times.size();
  TimeNs best_dt = 0;
  auto consider = [&](std::vector<TimeNs>::const_iterator c) {
    const TimeNs dt = std::llabs(*c - t);
    if (best == times.size() || dt < best_dt) {
      best = static_cast<size_t>(c - times.begin());
      best_dt = dt;
    }
  };
  if (it != times.end()) consider(it);
  if (it != times.begin()) consider(std::prev(it));
  if (best == times.size() || best_dt > tolerance_ns) return std::nullopt;
  return best;
}

std::optional<size_t> LatestNotNewer(const std::vector<TimeNs>& times, TimeNs t, TimeNs max_age_ns) {
  auto it = std::upper_bound(times.begin(), times.end(), t);
  if (it == times.begin()) return std::nullopt;
  --it;
  if (t - *it > max_age_ns) return std::nullopt;
  return static_cast<size_t>(it - times.begin());
}

std::vector<std::pair<size_t, size_t>> Associate(const std::vector<TimeNs>& a,
                                                 const std::vector<TimeNs>& b, TimeNs tolerance_ns) {
  std::vector<std::pair<size_t, size_t>> out;
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const TimeNs d = a[i] - b[j];
    if (std::llabs(d) <= tolerance_ns) {
      // Take the pair unless the next element of either stream is a strictly better match.
      const bool next_a_better = i + 1 < a.size() && std::llabs(a[i + 1] - b[j]) < std::llabs(d);
      const bool next_b_better = j + 1 < b.size() && std::llabs(a[i] - b[j + 1]) < std::llabs(d);
      if (next_a_better) { ++i; continue; }
      if (next_b_better) { ++j; continue; }
      out.emplace_back(i, j);
      ++i;
      ++j;
    } else if (d < 0) {
      ++i;
    } else {
      ++j;
    }
  }
  return out;
}

}  // namespace fusion
