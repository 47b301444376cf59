#include "fusion/pipeline/scan_replay.hpp"

#include <algorithm>
#include <mutex>
#include <optional>
#include <tuple>

#include "fusion/core/error.hpp"
#include "fusion/project/prefetch.hpp"

namespace fusion::pipeline {

std::vector<std::vector<long>> ScanFrameChoice(const ScanReplayInput& input, double max_age_s) {
  FUSION_CHECK(input.scans != nullptr, "ScanFrameChoice: no scans");
  const TimeNs max_age_ns = SecondsToNs(max_age_s);
  std::vector<std::vector<long>> choice(input.scans->size(), std::vector<long>(input.cameras.size(), -1));
  for (std::size_t i = 0; i < input.scans->size(); ++i)
    for (std::size_t c = 0; c < input.cameras.size(); ++c)
      if (const auto f = LatestNotNewer(input.cameras[c].times, (*input.scans)[i].t_ns, max_age_ns))
        choice[i][c] = static_cast<long>(*f);
  return choice;
}

void ReplayScans(const PipelineOptions& options, const ScanReplayInput& input,
                 const std::function<void(std::size_t scan, const ScanTick& tick)>& on_scan) {
  FUSION_CHECK(input.scans != nullptr && input.load, "ReplayScans: needs scans and a loader");
  const std::vector<io::ScanRecord>& scans = *input.scans;
  PipelineOptions o = options;
  o.scans_only = true;
  RobotPipeline robot(o);
  for (const ScanReplayCamera& c : input.cameras)
    robot.AddCamera(c.name, c.model, c.depth_scale, c.T_base_cam, input.T_base_laser);

  // The frames some scan takes, each fed once, before the first scan that takes it (at its own
  // time: the frames of a scan's instant come before it).
  struct Event {
    TimeNs t_ns;
    int kind;  // 0: depth frame, 1: scan
    std::size_t stream, index;
    bool operator<(const Event& e) const {
      return std::tie(t_ns, kind, stream, index) < std::tie(e.t_ns, e.kind, e.stream, e.index);
    }
  };
  std::vector<Event> events;
  const std::vector<std::vector<long>> choice = ScanFrameChoice(input, o.max_age_s);
  std::vector<long> last_fed(input.cameras.size(), -1);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    events.push_back({scans[i].t_ns, 1, 0, i});
    for (std::size_t c = 0; c < input.cameras.size(); ++c) {
      const long f = choice[i][c];
      if (f < 0 || f == last_fed[c]) continue;
      FUSION_CHECK(f > last_fed[c], "ReplayScans: scans out of time order");
      last_fed[c] = f;
      events.push_back({input.cameras[c].times[static_cast<std::size_t>(f)], 0, c, static_cast<std::size_t>(f)});
    }
  }
  std::stable_sort(events.begin(), events.end());
  std::vector<const Event*> jobs;  // the depth events, in feeding order
  for (const Event& e : events)
    if (e.kind == 0) jobs.push_back(&e);

  // Each frame is read and prepared (RobotPipeline::PrepareDepth: its projection onto the last
  // scan's beams) on a worker, side by side (scans_only: a prepared frame holds nothing of its
  // camera's), and committed here in feeding order (with keep_band_points: read there, added here). The beams
  // are those of a scan before the frame: in a log whose grid does not change, those of the scan that takes
  // it; where it changes, OnScan projects the frame again onto its own scan's beams, so the rows are those of
  // feeding the frames one by one.
  // Image memory is reused (a fresh 16-bit image per frame costs its page faults): an image the
  // pipeline has let go of (only `lent` still holds it) goes back to `spare` for the next read.
  // The images handed out are copied or dropped only on this thread once got, so their
  // reference counts are read without a race.
  std::mutex spare_mutex;
  std::vector<cv::Mat> spare, lent;
  struct Prepared {
    cv::Mat depth;
    std::optional<RobotPipeline::PreparedDepth> frame;
  };
  project::OrderedPrefetch<Prepared> frames(
      jobs.size(), input.window, std::max<std::size_t>(input.threads, 1),
      [&](std::size_t j, std::size_t thread) {
        const Event& e = *jobs[j];
        Prepared out;
        {
          const std::lock_guard<std::mutex> lock(spare_mutex);
          if (!spare.empty()) {
            out.depth = std::move(spare.back());
            spare.pop_back();
          }
        }
        input.load(e.stream, e.index, thread, &out.depth);
        // Band points kept: a camera's arrivals are serialised (its band buffers), so the frame
        // is added on the feeding thread.
        if (!o.keep_band_points) out.frame.emplace(robot.PrepareDepth(e.stream, e.t_ns, out.depth));
        return out;
      });
  std::size_t job = 0;
  for (const Event& e : events) {
    if (e.kind == 0) {
      Prepared& p = frames.Get(job);
      lent.push_back(p.depth);
      // The pipeline keeps the image (shared).
      if (p.frame)
        robot.CommitDepth(std::move(*p.frame));
      else
        robot.AddDepth(e.stream, e.t_ns, p.depth);
      frames.Release(job++);
      continue;
    }
    on_scan(e.index, robot.OnScan(scans[e.index], input.T_base_laser, Pose2{}, plan::Velocity{}, false));
    const std::lock_guard<std::mutex> lock(spare_mutex);
    for (std::size_t k = 0; k < lent.size();) {
      if (lent[k].u != nullptr && lent[k].u->refcount == 1) {
        spare.push_back(std::move(lent[k]));
        lent[k] = std::move(lent.back());
        lent.pop_back();
      } else {
        ++k;
      }
    }
  }
}

}  // namespace fusion::pipeline
