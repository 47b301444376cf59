#pragma once
// A log's camera_scan / fused_scan made by the robot's pipeline (fusion-project's rows): the
// depth frames and the control laser's scans fed, in time order, to a RobotPipeline in
// PipelineOptions::scans_only mode (no costmap, no poses needed), the rows being its
// RobotPipeline::OnScan's ScanTick::camera_scan / fused_scan.
//
// Order: at one instant the depth frames come before the scan, so each scan takes each camera's
// latest frame not newer than itself (RobotPipeline's rule, fusion-project's contract). (LogReplay
// feeds them after the scan, as the simulator's robot received them, to replay a run bit for
// bit; its rows differ from these at the scans that share an instant with a frame.)
// Only the frames some scan takes are fed (OnScan takes none other, so the rows are those of
// feeding every frame); their PNGs are read ahead on worker threads, a bounded window ahead.
#include <cstddef>
#include <functional>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/core/time.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"

namespace fusion::pipeline {

/// A depth camera of a scan replay: RobotPipeline::AddCamera's arguments and its frames' times.
struct ScanReplayCamera {
  std::string name;
  CameraModel model;
  double depth_scale = 0.001;  ///< metres per unit of the 16-bit images
  Isometry3 T_base_cam = Isometry3::Identity();
  std::vector<TimeNs> times;  ///< of its frames, increasing
};

struct ScanReplayInput {
  Isometry3 T_base_laser = Isometry3::Identity();  ///< the control laser's mount
  const std::vector<io::ScanRecord>* scans = nullptr;  ///< the control laser's scans, in time order
  std::vector<ScanReplayCamera> cameras;
  /// Reads frame `frame` of camera `camera` into *depth (a CV_16UC1 image of the camera's size;
  /// *depth is empty or an image the pipeline no longer holds, to reuse), on worker `thread`;
  /// throws for an unreadable file.
  std::function<void(std::size_t camera, std::size_t frame, std::size_t thread, cv::Mat* depth)> load;
  std::size_t threads = 1;  ///< reading (and projecting) threads, >= 1
  std::size_t window = 8;   ///< frames read ahead of the pipeline (>= 1)
};

/// Which frame of each camera each scan takes: [scan][camera] = frame index, or -1 (none within
/// max_age_s: the latest frame not newer than the scan is older, or there is none).
std::vector<std::vector<long>> ScanFrameChoice(const ScanReplayInput& input, double max_age_s);

/// Feeds input's frames and scans to a RobotPipeline of `options` (scans_only set here) and calls
/// on_scan(i, tick) with the ScanTick of scan i, for every scan in order. Errors: those of load,
/// rethrown on the calling thread.
void ReplayScans(const PipelineOptions& options, const ScanReplayInput& input,
                 const std::function<void(std::size_t scan, const ScanTick& tick)>& on_scan);

}  // namespace fusion::pipeline
