#pragma once
// Checks of a log's clocks that every replaying tool makes when it opens a log: timestamps that
// are not nanoseconds (milliseconds or microseconds written where the contract says ns) and
// streams whose time spans do not overlap (recorded on different clocks or at different times).
// Either gives "0 of 0 frames" downstream with exit 0; here it becomes one clear message.
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/io/log.hpp"

namespace fusion::io {

struct StreamTimeSpan {
  std::string stream;
  size_t records = 0;
  TimeNs first_ns = 0, last_ns = 0;
  /// Median step between consecutive records (ns); 0 with fewer than 2 records.
  TimeNs median_step_ns = 0;
};

struct LogTimeCheckOptions {
  /// A stream whose median step between records is below this does not count nanoseconds: no
  /// sensor of a robot log publishes above 10 kHz (ns; 100 us). A 40 Hz scan in ms steps by 25.
  TimeNs min_median_step_ns = 100'000;
  /// Streams must share at least this much time (ns, >= 0): a log whose streams overlap by less
  /// has (almost) no instant with data of every stream.
  TimeNs min_overlap_ns = 0;
  void Validate() const;
};

struct LogTimeCheck {
  std::vector<StreamTimeSpan> spans;  ///< in the order of the streams asked for
  /// The common time of all streams with records (first_ns <= last_ns when `overlap`).
  bool overlap = false;
  TimeNs overlap_first_ns = 0, overlap_last_ns = 0;
  /// Sentences naming the stream(s), e.g. "scan: median step 25 ns between records (40 MHz):
  /// ...". Unit problems first, then the overlap.
  std::vector<std::string> unit_problems;
  std::string overlap_problem;  ///< empty when the spans overlap (or fewer than 2 streams have records)
  bool ok() const { return unit_problems.empty() && overlap_problem.empty(); }
};

/// The time spans of `streams` of `log` (each must have a data.csv: InputError otherwise, as
/// the stream readers raise for a malformed one) and what is wrong with them. Reads only the
/// first column of every data.csv. Streams without records take no part in the overlap.
LogTimeCheck CheckStreamTimes(const LogDir& log, const std::vector<std::string>& streams,
                              const LogTimeCheckOptions& options = {});

/// The span of records already read (records, first and last timestamp; no median step).
template <typename Record>
StreamTimeSpan SpanOf(const std::string& stream, const std::vector<Record>& records) {
  StreamTimeSpan s;
  s.stream = stream;
  s.records = records.size();
  if (!records.empty()) s.first_ns = records.front().t_ns, s.last_ns = records.back().t_ns;
  return s;
}

/// Streams recorded together carry one clock (the contract). Of three or more streams, one that
/// shares no time (within slack_ns) with any other while the others share time among themselves
/// is on another clock: InputError (exit 2) naming its data.csv and the others' time. Two streams
/// that share no time cannot say which is off: UnsolvableError (exit 3) naming both, as
/// RequireStreamTimes. Streams without records take no part.
void RequireOneClock(const LogDir& log, const std::vector<StreamTimeSpan>& spans, TimeNs slack_ns = 0);

/// Throws for a failed check: InputError (exit 2) naming the data.csv for timestamps that are
/// not nanoseconds, UnsolvableError (exit 3) for streams that share no time. For the tools'
/// edge: `RequireStreamTimes(CheckStreamTimes(log, streams))`.
void RequireStreamTimes(const LogDir& log, const LogTimeCheck& check);

/// The unit check alone, for tools that check the clocks' overlap themselves (RequireOneClock):
/// InputError (exit 2) naming the data.csv of the first stream of the rig's sensors whose
/// timestamps are not nanoseconds (a 40 Hz scan written in milliseconds: "the median step between
/// records is 25 ns"). Sensors without a stream are skipped. Reads the first column of each data.csv.
void RequireNanosecondTimestamps(const LogDir& log, const LogTimeCheckOptions& options = {});

}  // namespace fusion::io
