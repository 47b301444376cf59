#include "fusion/io/log_check.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>

#include "fusion/core/error.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::io {
namespace {

std::string Seconds(TimeNs t_ns) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.3f s", static_cast<double>(t_ns) * 1e-9);
  return text;
}

std::string Format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char text[200];
  std::snprintf(text, sizeof(text), fmt, a, b, c);
  return text;
}

}  // namespace

void LogTimeCheckOptions::Validate() const {
  if (min_median_step_ns < 0) throw InputError("LogTimeCheckOptions.min_median_step_ns must be >= 0");
  if (min_overlap_ns < 0) throw InputError("LogTimeCheckOptions.min_overlap_ns must be >= 0");
}

LogTimeCheck CheckStreamTimes(const LogDir& log, const std::vector<std::string>& streams,
                              const LogTimeCheckOptions& options) {
  options.Validate();
  LogTimeCheck check;
  for (const auto& name : streams) {
    if (!log.HasStream(name))
      throw InputError(DataCsv(log.StreamDir(name)).string() + ": stream '" + name + "' is missing (no data.csv)");
    // A tracks stream has one row per track of an update: its times are the updates'.
    const auto spec = log.rig.sensors.find(name);
    const std::vector<TimeNs> t = ReadStreamTimestamps(
        log.StreamDir(name), spec != log.rig.sensors.end() && spec->second.type == StreamType::kTracks);
    StreamTimeSpan span;
    span.stream = name;
    span.records = t.size();
    if (!t.empty()) span.first_ns = t.front(), span.last_ns = t.back();
    if (t.size() >= 2) {
      std::vector<TimeNs> steps(t.size() - 1);
      for (size_t i = 1; i < t.size(); ++i) steps[i - 1] = t[i] - t[i - 1];
      std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
      span.median_step_ns = steps[steps.size() / 2];
      if (span.median_step_ns < options.min_median_step_ns) {
        const double step = static_cast<double>(span.median_step_ns);
        check.unit_problems.push_back(
            name + ": the median step between records is " + Format("%.0f ns (%.3g Hz)", step, 1e9 / step) +
            ": timestamps are not nanoseconds (" + Format("%g ms apart if they are milliseconds, %g us if microseconds", step, step) +
            "; the log format wants integer ns)");
      }
    }
    check.spans.push_back(span);
  }
  // The common time of every stream with records.
  TimeNs lo = std::numeric_limits<TimeNs>::min(), hi = std::numeric_limits<TimeNs>::max();
  const StreamTimeSpan *latest_start = nullptr, *earliest_end = nullptr;
  int with_records = 0;
  for (const auto& s : check.spans) {
    if (s.records == 0) continue;
    ++with_records;
    if (s.first_ns > lo || !latest_start) lo = std::max(lo, s.first_ns), latest_start = &s;
    if (s.last_ns < hi || !earliest_end) hi = std::min(hi, s.last_ns), earliest_end = &s;
  }
  if (with_records >= 1) {
    check.overlap = hi - lo >= options.min_overlap_ns && lo <= hi;
    if (check.overlap) check.overlap_first_ns = lo, check.overlap_last_ns = hi;
  }
  if (with_records >= 2 && !check.overlap) {
    check.overlap_problem = "the streams share no time: " + latest_start->stream + " starts at " +
                            Seconds(latest_start->first_ns) + ", after " + earliest_end->stream + " ended at " +
                            Seconds(earliest_end->last_ns) +
                            " (different clocks, or recorded apart; streams recorded together carry one clock)";
    if (lo <= hi)
      check.overlap_problem = "the streams share only " + Seconds(hi - lo) + " (" + latest_start->stream + " from " +
                              Seconds(lo) + " to " + earliest_end->stream + "'s end at " + Seconds(hi) +
                              "), less than the " + Seconds(options.min_overlap_ns) + " asked for";
  }
  return check;
}

void RequireOneClock(const LogDir& log, const std::vector<StreamTimeSpan>& all, TimeNs slack_ns) {
  std::vector<const StreamTimeSpan*> spans;
  for (const auto& s : all)
    if (s.records > 0) spans.push_back(&s);
  // last + slack saturated: a log near INT64_MAX (valid int64 nanoseconds) overflowed, and its
  // streams, which share their time, were refused as sharing none.
  const auto plus_slack = [&](TimeNs t) {
    return t > std::numeric_limits<TimeNs>::max() - slack_ns ? std::numeric_limits<TimeNs>::max()
                                                             : t + slack_ns;
  };
  const auto overlap = [&](const StreamTimeSpan& a, const StreamTimeSpan& b) {
    return a.first_ns <= plus_slack(b.last_ns) && b.first_ns <= plus_slack(a.last_ns);
  };
  const auto time = [](const StreamTimeSpan& s) { return Seconds(s.first_ns) + " to " + Seconds(s.last_ns); };
  if (spans.size() == 2 && !overlap(*spans[0], *spans[1]))
    throw UnsolvableError(
        log.root.string() + ": the streams share no time: " + spans[0]->stream + " from " + time(*spans[0]) +
        ", " + spans[1]->stream + " from " + time(*spans[1]) +
        " (different clocks, or recorded apart; streams recorded together carry one clock)");
  for (std::size_t i = 0; spans.size() >= 3 && i < spans.size(); ++i) {
    std::vector<const StreamTimeSpan*> others;
    bool shares = false;
    for (std::size_t j = 0; j < spans.size(); ++j) {
      if (j == i) continue;
      others.push_back(spans[j]);
      shares = shares || overlap(*spans[i], *spans[j]);
    }
    if (shares) continue;
    bool others_share = false;  // a common clock to hold the stream against
    for (std::size_t a = 0; a < others.size(); ++a)
      for (std::size_t b = a + 1; b < others.size(); ++b)
        others_share = others_share || overlap(*others[a], *others[b]);
    if (!others_share) continue;
    TimeNs lo = std::numeric_limits<TimeNs>::max(), hi = std::numeric_limits<TimeNs>::min();
    std::string names;
    for (const StreamTimeSpan* o : others) {
      lo = std::min(lo, o->first_ns);
      hi = std::max(hi, o->last_ns);
      names += (names.empty() ? "" : ", ") + o->stream;
    }
    throw InputError(DataCsv(log.StreamDir(spans[i]->stream)).string() + ": its records (" + time(*spans[i]) +
                     ") share no time with the other streams " + names + " (" + Seconds(lo) + " to " +
                     Seconds(hi) + "): streams recorded together carry one clock");
  }
}

void RequireStreamTimes(const LogDir& log, const LogTimeCheck& check) {
  if (!check.unit_problems.empty()) {
    const std::string& p = check.unit_problems.front();
    const std::string stream = p.substr(0, p.find(':'));
    throw InputError(DataCsv(log.StreamDir(stream)).string() + ": " + p.substr(p.find(':') + 2));
  }
  if (!check.overlap_problem.empty()) throw UnsolvableError(log.root.string() + ": " + check.overlap_problem);
}

void RequireNanosecondTimestamps(const LogDir& log, const LogTimeCheckOptions& options) {
  std::vector<std::string> present;
  for (const auto& [name, spec] : log.rig.sensors)
    if (log.HasStream(name)) present.push_back(name);
  LogTimeCheck check = CheckStreamTimes(log, present, options);
  check.overlap_problem.clear();  // the caller's own clock check decides on the overlap
  RequireStreamTimes(log, check);
}

}  // namespace fusion::io
