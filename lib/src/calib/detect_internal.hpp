#pragma once
// Private to fusion::calib: the detector back ends behind DetectMarkers.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "fusion/calib/detect.hpp"

namespace fusion::calib::internal {

/// AprilTag 3 detection of an AprilTag dictionary (DICT_APRILTAG_16h5/25h9/36h10/36h11),
/// corners converted to OpenCV's order and pixel convention, unrefined.
std::vector<MarkerDetection> DetectWithAprilTag(const cv::Mat& gray, const std::string& dictionary,
                                                const DetectOptions& options);

}  // namespace fusion::calib::internal
