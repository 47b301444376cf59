// Output of a closed-loop run: the log directory writer and the top-down figure.
#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "fusion/core/error.hpp"
#include "fusion/costmap/map_output.hpp"
#include "fusion/experiments/closed_loop.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/plot.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/track/records.hpp"

namespace fusion::sim {

namespace fs = std::filesystem;

// ---- Log ------------------------------------------------------------------------------------

void RunLogOptions::Validate() const {
  if (depth_every < 1) throw InputError("run log: depth_every must be >= 1 (is " + std::to_string(depth_every) + ")");
  if (png_compression_level < -1 || png_compression_level > 9)
    throw InputError("run log: png_compression_level must lie in -1..9 (is " + std::to_string(png_compression_level) + ")");
}

// A bounded queue of depth frames to write, drained by one thread. Frames are written in the
// order queued; the first error stops the writing and is rethrown by Finish().
struct RunLogWriter::PngQueue {
  struct Job {
    fs::path path;
    cv::Mat image;  // owns a copy of the frame
  };
  static constexpr size_t kMaxQueued = 16;  // frames (bounded memory: 16 x 0.8 MB at 848x480)
  io::PngWriteOptions png;
  std::mutex mutex;
  std::condition_variable changed;
  std::deque<Job> jobs;
  bool closing = false;
  std::exception_ptr error;
  std::thread worker;

  explicit PngQueue(const io::PngWriteOptions& options) : png(options), worker([this] { Run(); }) {}
  ~PngQueue() {
    try {
      Finish();
    } catch (...) {  // an unfinished log is discarded by its OutputDir anyway
    }
  }
  void Push(Job job) {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait(lock, [&] { return jobs.size() < kMaxQueued || error; });
    if (error) std::rethrow_exception(error);
    jobs.push_back(std::move(job));
    changed.notify_all();
  }
  void Finish() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      closing = true;
    }
    changed.notify_all();
    if (worker.joinable()) worker.join();
    if (error) std::rethrow_exception(error);
  }
  void Run() {
    for (;;) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return !jobs.empty() || closing; });
        if (jobs.empty() || error) return;
        job = std::move(jobs.front());
        jobs.pop_front();
      }
      changed.notify_all();
      try {
        io::WritePng(job.path, job.image, png);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        error = std::current_exception();
        changed.notify_all();
        return;
      }
    }
  }
};

RunLogWriter::RunLogWriter(const fs::path& dir, const io::Rig& rig, const RunLogOptions& options)
    : dir_(dir), rig_(rig), options_(options) {
  options_.Validate();
  if (!options_.write_depth) {
    // A log without depth streams does not declare them (readers would look for their folders).
    for (auto it = rig_.sensors.begin(); it != rig_.sensors.end();) {
      if (it->second.type == io::StreamType::kDepth) {
        rig_.transforms.erase(std::remove_if(rig_.transforms.begin(), rig_.transforms.end(),
                                             [&](const io::RigTransform& tr) { return tr.child == it->first; }),
                              rig_.transforms.end());
        it = rig_.sensors.erase(it);
      } else {
        ++it;
      }
    }
  }
  if (options_.write_tracks && !rig_.sensors.count("tracks")) {
    io::SensorSpec tracks;
    tracks.name = "tracks";
    tracks.type = io::StreamType::kTracks;
    rig_.sensors["tracks"] = tracks;
  }
  if (!rig_.sensors.count("cmd_vel")) {
    io::SensorSpec cmd;
    cmd.name = "cmd_vel";
    cmd.type = io::StreamType::kCmdVel;
    rig_.sensors["cmd_vel"] = cmd;
  }
  io::WriteRig(dir_ / "rig.yaml", rig_);
  // Every stream of the rig exists, even when nothing was recorded.
  for (const auto& [name, spec] : rig_.sensors) {
    switch (spec.type) {
      case io::StreamType::kDepth:
        fs::create_directories(dir_ / name / "data");
        Stream(name, io::kImageHeader);
        break;
      case io::StreamType::kScan: Stream(name, io::kScanHeader); break;
      case io::StreamType::kPose: Stream(name, io::kPoseHeader); break;
      case io::StreamType::kOdometry: Stream(name, io::kOdometryHeader); break;
      case io::StreamType::kCmdVel: Stream(name, io::kCmdVelHeader); break;
      case io::StreamType::kTracks: Stream(name, io::kTrackHeader); break;
      case io::StreamType::kCamera: break;  // not rendered by the closed loop
    }
  }
}

RunLogWriter::~RunLogWriter() = default;

io::StreamCsvWriter& RunLogWriter::Stream(const std::string& sensor, const char* header) {
  auto it = streams_.find(sensor);
  if (it == streams_.end()) {
    fs::create_directories(dir_ / sensor);
    it = streams_.emplace(sensor, std::make_unique<io::StreamCsvWriter>(dir_ / sensor, header)).first;
  }
  return *it->second;
}

void RunLogWriter::OnPose(const std::string& sensor, const io::PoseRecord& truth) {
  Stream(sensor, io::kPoseHeader).Write(truth);
}
void RunLogWriter::OnOdometry(const std::string& sensor, const io::OdometryRecord& record) {
  Stream(sensor, io::kOdometryHeader).Write(record);
}
void RunLogWriter::OnScan(const std::string& sensor, const io::ScanRecord& scan) {
  Stream(sensor, io::kScanHeader).Write(scan);
}
void RunLogWriter::OnCommand(const io::CmdVelRecord& command) { Stream("cmd_vel", io::kCmdVelHeader).Write(command); }

void RunLogWriter::OnTracks(const std::vector<track::Track>& tracks) {
  if (!options_.write_tracks) return;
  io::StreamCsvWriter& w = Stream("tracks", io::kTrackHeader);
  for (const io::TrackRecord& r : track::ToRecords(tracks, /*confirmed_only=*/true)) w.Write(r);
}

void RunLogWriter::OnDepth(const std::string& sensor, TimeNs t_ns, const DepthImage& image) {
  if (!options_.write_depth) return;
  const long k = depth_count_[sensor]++;
  if (k % options_.depth_every != 0) return;
  const io::ImageRecord record{t_ns, std::to_string(t_ns) + ".png"};
  const cv::Mat mat(image.height, image.width, CV_16UC1, const_cast<std::uint16_t*>(image.data.data()));
  if (!png_queue_) {
    io::PngWriteOptions png;
    png.compression_level = options_.png_compression_level;
    png_queue_ = std::make_unique<PngQueue>(png);
  }
  png_queue_->Push({dir_ / sensor / "data" / record.filename, mat.clone()});
  Stream(sensor, io::kImageHeader).Write(record);
}

void RunLogWriter::Close() {
  if (png_queue_) png_queue_->Finish();
  for (auto& [name, writer] : streams_) writer->Close();
}

// ---- Figure ---------------------------------------------------------------------------------

cv::Mat RenderRunFigure(const World& world, const ClosedLoopResult& result, double success_radius_m,
                        const RunFigureOptions& options, const std::string& title) {
  FUSION_CHECK(result.costmap.has_value(), "RenderRunFigure: the run has no costmap");
  const costmap::LayeredCostmap& cm = *result.costmap;
  std::vector<Pose2> path;
  path.reserve(result.trajectory.size());
  for (const io::PoseRecord& r : result.trajectory) path.push_back(r.pose);
  costmap::RenderOptions ro;
  ro.max_side_px = options.max_side_px;
  ro.robot_radius_m = options.robot_radius_m;
  ro.robot_polygon_m = options.robot_polygon_m;
  cv::Mat img = costmap::RenderLayers(cm, path, ro);

  // The same cell-to-pixel mapping as RenderLayers (integer pixels per cell, north up).
  const costmap::GridGeometry& g = cm.geometry();
  const int scale = std::max(1, options.max_side_px / std::max(1, std::max(g.width, g.height)));
  const double px_per_m = scale / g.resolution_m;
  const auto to_px = [&](const Vec2& p) {
    const Vec2 u = (p - g.origin_m) * px_per_m;
    return cv::Point(static_cast<int>(std::lround(u.x())), static_cast<int>(std::lround(g.height * scale - u.y())));
  };
  const int thick = std::max(1, scale / 3);

  if (options.draw_truth) {
    const cv::Scalar kTruth(110, 110, 110);
    const auto touchable = [&](double z0, double z1) { return z0 < options.robot_height_m && z1 > 0.0; };
    for (const Box& b : world.boxes) {
      if (!touchable(b.z_min_m, b.z_max_m)) continue;
      if (b.object >= 0 && world.objects[b.object].kind == ObjectKind::kMapCell) continue;  // the map is drawn already
      const double c = std::cos(b.yaw_rad), s = std::sin(b.yaw_rad);
      std::vector<cv::Point> corners;
      for (const Vec2& k : {Vec2(1, 1), Vec2(-1, 1), Vec2(-1, -1), Vec2(1, -1)}) {
        const Vec2 l(0.5 * b.size_xy.x() * k.x(), 0.5 * b.size_xy.y() * k.y());
        corners.push_back(to_px(b.center_xy + Vec2(c * l.x() - s * l.y(), s * l.x() + c * l.y())));
      }
      cv::polylines(img, corners, true, kTruth, 1, cv::LINE_AA);
    }
    for (const Cylinder& cy : world.cylinders)
      if (touchable(cy.z_min_m, cy.z_max_m))
        cv::circle(img, to_px(cy.center_xy), std::max(1, static_cast<int>(std::lround(cy.radius_m * px_per_m))), kTruth, 1,
                   cv::LINE_AA);
    for (const Prism& p : world.prisms) {
      if (!touchable(p.z_min_m, p.z_max_m)) continue;
      std::vector<cv::Point> pts;
      for (const Vec2& v : p.polygon_xy) pts.push_back(to_px(v));
      cv::polylines(img, pts, true, kTruth, 1, cv::LINE_AA);
    }
    const TimeNs t_end = result.trajectory.empty() ? 0 : result.trajectory.back().t_ns;
    for (const Person& person : world.people) {
      // The walk (thin) and the body at the end of the run.
      for (size_t i = 1; i < person.waypoints_xy.size(); ++i)
        cv::line(img, to_px(person.waypoints_xy[i - 1]), to_px(person.waypoints_xy[i]), cv::Scalar(200, 160, 200), 1,
                 cv::LINE_AA);
      const Cylinder body = person.BodyAt(t_end);
      cv::circle(img, to_px(body.center_xy), std::max(1, static_cast<int>(std::lround(body.radius_m * px_per_m))),
                 cv::Scalar(160, 0, 160), thick, cv::LINE_AA);
    }
  }
  // The navigator's last global path (orange, thin).
  for (size_t k = 1; k < result.global_path.size(); ++k)
    cv::line(img, to_px(result.global_path[k - 1]), to_px(result.global_path[k]), cv::Scalar(0, 140, 255), 1, cv::LINE_AA);
  // Start (dark blue disc) and goal (magenta cross in its success circle).
  cv::circle(img, to_px(world.start.translation()), std::max(3, 2 * thick), cv::Scalar(120, 40, 0), cv::FILLED, cv::LINE_AA);
  const cv::Point goal = to_px(world.goal.translation());
  const int arm = std::max(4, static_cast<int>(std::lround(0.2 * px_per_m)));
  const cv::Scalar kGoal(200, 0, 200);
  cv::line(img, goal - cv::Point(arm, arm), goal + cv::Point(arm, arm), kGoal, thick + 1, cv::LINE_AA);
  cv::line(img, goal - cv::Point(arm, -arm), goal + cv::Point(arm, -arm), kGoal, thick + 1, cv::LINE_AA);
  cv::circle(img, goal, std::max(3, static_cast<int>(std::lround(success_radius_m * px_per_m))), kGoal, 1, cv::LINE_AA);
  if (result.outcome.collided && !path.empty())
    cv::circle(img, to_px(path.back().translation()),
               std::max(5, static_cast<int>(std::lround(options.robot_radius_m * px_per_m)) + 3), cv::Scalar(0, 0, 255),
               thick + 1, cv::LINE_AA);

  // More legend rows: what this figure draws over the layers (RenderLayers' row names those),
  // wrapped to the figure's width.
  const int map_w = g.width * scale, map_h = g.height * scale;
  {
    enum class Mark { kRobot, kObject, kWalk, kPerson, kGlobal, kStart, kGoal, kCollision };
    std::vector<std::pair<Mark, std::string>> entries = {{Mark::kRobot, "robot at the end"}};
    if (options.draw_truth) {
      entries.push_back({Mark::kObject, "object (truth, below the robot's height)"});
      if (!world.people.empty()) {
        entries.push_back({Mark::kWalk, "person's walk"});
        entries.push_back({Mark::kPerson, "person at the end"});
      }
    }
    if (!result.global_path.empty()) entries.push_back({Mark::kGlobal, "last global path"});
    entries.push_back({Mark::kStart, "start"});
    entries.push_back({Mark::kGoal, "goal (success radius)"});
    if (result.outcome.collided) entries.push_back({Mark::kCollision, "collision"});
    std::vector<int> widths;
    for (const auto& e : entries) {
      int base = 0;
      widths.push_back(22 + cv::getTextSize(e.second, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base).width + 14);
    }
    int rows = 1;
    for (int x = 4, k = 0; k < static_cast<int>(entries.size()); x += widths[k++])
      if (x + widths[k] > img.cols && x > 4) {
        ++rows;
        x = 4;
      }
    cv::Mat legend2(26 * rows + 2, img.cols, CV_8UC3, cv::Scalar(255, 255, 255));
    int x = 4, y = 2;
    for (std::size_t k = 0; k < entries.size(); ++k) {
      if (x + widths[k] > img.cols && x > 4) {
        x = 4;
        y += 26;
      }
      const int cy = y + 9, cx = x + 9;
      switch (entries[k].first) {
        case Mark::kRobot:
          if (options.robot_polygon_m.empty())
            cv::circle(legend2, {cx, cy}, 8, cv::Scalar(200, 90, 0), 1, cv::LINE_AA);
          else
            cv::rectangle(legend2, cv::Rect(x + 1, y + 3, 17, 12), cv::Scalar(200, 90, 0), 1);
          break;
        case Mark::kObject:
          cv::rectangle(legend2, cv::Rect(x + 1, y + 2, 16, 14), cv::Scalar(110, 110, 110), 1);
          break;
        case Mark::kWalk:
          cv::line(legend2, {x, cy}, {x + 18, cy}, cv::Scalar(200, 160, 200), 1, cv::LINE_AA);
          break;
        case Mark::kPerson:
          cv::circle(legend2, {cx, cy}, 7, cv::Scalar(160, 0, 160), 2, cv::LINE_AA);
          break;
        case Mark::kGlobal:
          cv::line(legend2, {x, cy}, {x + 18, cy}, cv::Scalar(0, 140, 255), 1, cv::LINE_AA);
          break;
        case Mark::kStart:
          cv::circle(legend2, {cx, cy}, 5, cv::Scalar(120, 40, 0), cv::FILLED, cv::LINE_AA);
          break;
        case Mark::kGoal:
          cv::line(legend2, {x + 3, cy - 6}, {x + 15, cy + 6}, kGoal, 2, cv::LINE_AA);
          cv::line(legend2, {x + 3, cy + 6}, {x + 15, cy - 6}, kGoal, 2, cv::LINE_AA);
          break;
        case Mark::kCollision:
          cv::circle(legend2, {cx, cy}, 8, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
          break;
      }
      cv::putText(legend2, entries[k].second, cv::Point(x + 22, y + 14), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      x += widths[k];
    }
    cv::vconcat(img, legend2, img);
  }

  // Axes: world metres along the map's left and top edges (ticks every NiceStep).
  constexpr int kLeft = 46, kTop = 18, kTitle = 22;
  cv::Mat framed;
  cv::copyMakeBorder(img, framed, kTitle + kTop, 0, kLeft, 0, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  const cv::Point o(kLeft, kTitle + kTop);  // the map's top-left pixel in `framed`
  const cv::Scalar kAxis(60, 60, 60);
  cv::rectangle(framed, cv::Rect(o.x, o.y, map_w, map_h), kAxis, 1);
  const double x_lo = g.origin_m.x(), x_hi = x_lo + g.width * g.resolution_m;
  const double y_lo = g.origin_m.y(), y_hi = y_lo + g.height * g.resolution_m;
  auto fmt = [](double v, double step) {
    char buf[32];
    std::snprintf(buf, sizeof buf, step < 1.0 ? "%.1f" : "%.0f", std::abs(v) < 1e-9 ? 0.0 : v);
    return std::string(buf);
  };
  const double sx = io::NiceStep(x_hi - x_lo, std::max(2, map_w / 90));
  for (double v = std::ceil(x_lo / sx) * sx; v <= x_hi + 1e-9; v += sx) {
    const int px = o.x + static_cast<int>(std::lround((v - x_lo) * px_per_m));
    cv::line(framed, cv::Point(px, o.y), cv::Point(px, o.y - 4), kAxis, 1);
    const std::string t = fmt(v, sx);
    cv::putText(framed, t, cv::Point(px - 4 * static_cast<int>(t.size()), o.y - 6), cv::FONT_HERSHEY_SIMPLEX,
                0.35, kAxis, 1, cv::LINE_AA);
  }
  const double sy = io::NiceStep(y_hi - y_lo, std::max(3, map_h / 40));
  for (double v = std::ceil(y_lo / sy) * sy; v <= y_hi + 1e-9; v += sy) {
    const int py = o.y + map_h - static_cast<int>(std::lround((v - y_lo) * px_per_m));
    cv::line(framed, cv::Point(o.x, py), cv::Point(o.x - 4, py), kAxis, 1);
    cv::putText(framed, fmt(v, sy), cv::Point(4, py + 4), cv::FONT_HERSHEY_SIMPLEX, 0.35, kAxis, 1,
                cv::LINE_AA);
  }
  cv::putText(framed, "x, y [m]", cv::Point(2, kTitle + 12), cv::FONT_HERSHEY_SIMPLEX, 0.35, kAxis, 1,
              cv::LINE_AA);
  cv::putText(framed, title, cv::Point(4, 16), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return framed;
}

}  // namespace fusion::sim
