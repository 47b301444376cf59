#pragma once
// Private to fusion::calib: the detector back ends behind DetectMarkers.
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "fusion/calib/detect.hpp"

namespace fusion::calib::internal {

/// AprilTag 3 detector of one AprilTag dictionary (DICT_APRILTAG_16h5/25h9/36h10/36h11),
/// built once (its decode tables take ~150 ms for max_hamming 2). Detect() returns corners in
/// OpenCV's order and pixel convention, unrefined. Not thread-safe (AprilTag's scratch state).
class AprilTagBackend {
 public:
  AprilTagBackend(const std::string& dictionary, const DetectOptions& options);
  ~AprilTagBackend();
  AprilTagBackend(const AprilTagBackend&) = delete;
  AprilTagBackend& operator=(const AprilTagBackend&) = delete;
  std::vector<MarkerDetection> Detect(const cv::Mat& gray) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fusion::calib::internal
