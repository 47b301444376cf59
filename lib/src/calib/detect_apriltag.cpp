// AprilTag 3 back end. Kept in its own translation unit so that the C library's headers stay
// out of everything else.
#include <memory>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
}

#include "calib/detect_internal.hpp"
#include "fusion/core/error.hpp"

namespace fusion::calib::internal {
namespace {

struct Family {
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

Family FamilyOf(const std::string& dictionary) {
  if (dictionary == "DICT_APRILTAG_36h11") return {tag36h11_create, tag36h11_destroy};
  if (dictionary == "DICT_APRILTAG_36h10") return {tag36h10_create, tag36h10_destroy};
  if (dictionary == "DICT_APRILTAG_25h9") return {tag25h9_create, tag25h9_destroy};
  if (dictionary == "DICT_APRILTAG_16h5") return {tag16h5_create, tag16h5_destroy};
  throw InputError("AprilTag: no AprilTag family for dictionary '" + dictionary + "'");
}

// AprilTag 3 corners p[0..3] wrap counter-clockwise in the image starting at the top-right
// corner of the upright tag as printed: top-right, top-left, bottom-left, bottom-right.
// OpenCV's order is top-left, top-right, bottom-right, bottom-left (clockwise): OpenCV corner
// k is AprilTag corner kCvFromAt[k]. Measured on renders of OpenCV's DICT_APRILTAG_* bits
// (test_calib_detect: a wrong order shows as errors of a marker side).
constexpr int kCvFromAt[4] = {1, 0, 3, 2};
// AprilTag places (0.5, 0.5) at the centre of the top-left pixel (its quads are fitted on
// pixel corners, see AprilRobotics/apriltag#121); OpenCV places (0, 0) there.
constexpr double kAprilTagToOpenCvPx = -0.5;

}  // namespace

struct AprilTagBackend::Impl {
  // Declared family first: the detector refers to it and is destroyed before it.
  std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> family{nullptr, nullptr};
  std::unique_ptr<apriltag_detector_t, void (*)(apriltag_detector_t*)> detector{nullptr, nullptr};
};

AprilTagBackend::AprilTagBackend(const std::string& dictionary, const DetectOptions& options)
    : impl_(std::make_unique<Impl>()) {
  const Family family = FamilyOf(dictionary);
  impl_->family = {family.create(), family.destroy};
  impl_->detector = {apriltag_detector_create(), apriltag_detector_destroy};
  apriltag_detector_t* td = impl_->detector.get();
  apriltag_detector_add_family_bits(td, impl_->family.get(), options.max_hamming);
  td->quad_decimate = static_cast<float>(options.apriltag_quad_decimate);
  td->quad_sigma = static_cast<float>(options.apriltag_quad_sigma);
  td->nthreads = options.apriltag_threads;
  td->refine_edges = options.apriltag_refine_edges;
}

AprilTagBackend::~AprilTagBackend() = default;

std::vector<MarkerDetection> AprilTagBackend::Detect(const cv::Mat& gray) const {
  cv::Mat img = gray.isContinuous() ? gray : gray.clone();
  image_u8_t im{img.cols, img.rows, static_cast<int32_t>(img.step[0]), img.data};
  zarray_t* detections = apriltag_detector_detect(impl_->detector.get(), &im);
  std::vector<MarkerDetection> out;
  out.reserve(static_cast<size_t>(zarray_size(detections)));
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(detections, i, &det);
    MarkerDetection m;
    m.id = det->id;
    for (int k = 0; k < 4; ++k) {
      const double* p = det->p[kCvFromAt[k]];
      m.corners_px[k] = Vec2(p[0] + kAprilTagToOpenCvPx, p[1] + kAprilTagToOpenCvPx);
    }
    out.push_back(m);
  }
  apriltag_detections_destroy(detections);
  return out;
}

}  // namespace fusion::calib::internal
