#pragma once
// Pinhole camera with the distortion models of the rig contract (Kalibr naming) and the ones
// that depth-camera drivers publish:
//   radtan                k1 k2 p1 p2 [k3]           OpenCV's plumb-bob (cv::projectPoints with 4 or
//                                                    5 coefficients); RealSense's brown_conrady
//   equidistant           k1 k2 k3 k4                OpenCV's fisheye / Kannala-Brandt
//   rational_polynomial   k1 k2 p1 p2 k3 k4 k5 k6    OpenCV's 8-coefficient rational model (ROS's
//                                                    rational_polynomial, Azure Kinect):
//                         radial = (1 + k1 r2 + k2 r4 + k3 r6) / (1 + k4 r2 + k5 r4 + k6 r6)
//   inverse_brown_conrady k1 k2 p1 p2 k3             librealsense's RS2_DISTORTION_INVERSE_BROWN_CONRADY
//                         as rs2_project_point_to_pixel applies it: the radial factor first, then
//                         the tangential terms on the radially distorted point (r2 of the
//                         undistorted one); undistortion is iterative, as in librealsense
//   none
// Optical frame: z forward, x right, y down. Pixel (0,0) is the centre of the top-left pixel
// (OpenCV's convention).
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion {

enum class DistortionModel { kNone, kRadTan, kEquidistant, kRationalPolynomial, kInverseBrownConrady };

/// Coefficients a model takes: none 0, radtan 4 or 5, equidistant 4, rational_polynomial 8,
/// inverse_brown_conrady 5.
bool ValidCoefficientCount(DistortionModel model, std::size_t n);

/// "none" | "radtan" | "equidistant" | "rational_polynomial" | "inverse_brown_conrady" (also
/// accepts "plumb_bob" and RealSense's "brown_conrady" for radtan, "fisheye" for equidistant, as
/// ROS camera_info and librealsense write them). nullopt when unknown.
std::optional<DistortionModel> ParseDistortionModel(const std::string& name);
std::string ToString(DistortionModel model);

struct CameraModel {
  int width = 0;   ///< pixels
  int height = 0;  ///< pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< pixels
  DistortionModel distortion = DistortionModel::kNone;
  /// radtan and inverse_brown_conrady: k1 k2 p1 p2 k3 (k3 = 0 when 4 were given);
  /// rational_polynomial: k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV's order); equidistant: k1 k2 k3 k4.
  /// Entries a model does not use are 0.
  std::array<double, 8> coeffs{0, 0, 0, 0, 0, 0, 0, 0};

  /// A distortion-free camera of the given size and horizontal field of view, principal point
  /// at the image centre ((w-1)/2, (h-1)/2), square pixels.
  static CameraModel FromHorizontalFov(int width, int height, double hfov_rad);

  /// Normalised undistorted coordinates (x/z, y/z) -> distorted normalised coordinates.
  Vec2 Distort(const Vec2& xn) const;
  /// Inverse of Distort by Gauss-Newton (converges to 1e-12 in a few iterations inside the
  /// image for well-behaved models). Returns nullopt if it fails to converge.
  std::optional<Vec2> Undistort(const Vec2& xd) const;

  /// Projects a point of the camera frame to pixels; nullopt when z <= 0.
  std::optional<Vec2> Project(const Vec3& p_cam) const;
  /// Unit-z ray (x, y, 1) through pixel uv (undistorted). nullopt when undistortion fails.
  std::optional<Vec3> Ray(const Vec2& uv) const;

  Mat3 K() const;
  bool InImage(const Vec2& uv, double margin_px = 0.0) const {
    return uv.x() >= -0.5 + margin_px && uv.y() >= -0.5 + margin_px &&
           uv.x() < width - 0.5 - margin_px && uv.y() < height - 0.5 - margin_px;
  }
};

/// A read-only view of a 16-bit depth image: row-major, stride in elements.
/// Value v means v * depth_scale metres; 0 means no measurement.
struct DepthImageView {
  const std::uint16_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride = 0;  ///< elements between the starts of consecutive rows
  double depth_scale = 0.001;  ///< metres per unit

  std::uint16_t at(int u, int v) const { return data[static_cast<size_t>(v) * stride + u]; }
};

}  // namespace fusion
