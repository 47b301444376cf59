#pragma once
// Time: integer nanoseconds on the log's clock, and association of streams by timestamp.
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

namespace fusion {

using TimeNs = std::int64_t;

constexpr TimeNs kNsPerSecond = 1000000000LL;
inline double NsToSeconds(TimeNs t_ns) { return static_cast<double>(t_ns) * 1e-9; }
inline TimeNs SecondsToNs(double t_s) { return static_cast<TimeNs>(t_s * 1e9 + (t_s >= 0 ? 0.5 : -0.5)); }

/// Default tolerance for "the same instant" across cameras (log-format contract: 5 ms).
constexpr TimeNs kDefaultSyncToleranceNs = 5000000LL;

/// Index of the element of the sorted `times` nearest to t, if within tolerance_ns.
std::optional<size_t> NearestWithin(const std::vector<TimeNs>& times, TimeNs t, TimeNs tolerance_ns);

/// Index of the latest element of sorted `times` not newer than t and not older than
/// t - max_age_ns; nullopt if there is none.
std::optional<size_t> LatestNotNewer(const std::vector<TimeNs>& times, TimeNs t, TimeNs max_age_ns);

/// Pairs (i, j) of sorted a and b whose timestamps differ by at most tolerance_ns, each element
/// used at most once, greedily by smallest difference in time order. O(n + m).
std::vector<std::pair<size_t, size_t>> Associate(const std::vector<TimeNs>& a,
                                                 const std::vector<TimeNs>& b,
                                                 TimeNs tolerance_ns = kDefaultSyncToleranceNs);

}  // namespace fusion
