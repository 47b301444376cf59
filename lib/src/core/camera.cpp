#include "fusion/core/camera.hpp"

#include <cmath>

namespace fusion {

std::optional<DistortionModel> ParseDistortionModel(const std::string& name) {
  if (name == "none" || name.empty()) return DistortionModel::kNone;
  if (name == "radtan" || name == "plumb_bob" || name == "rational_polynomial_5" || name == "brown_conrady")
    return DistortionModel::kRadTan;
  if (name == "equidistant" || name == "fisheye" || name == "equi") return DistortionModel::kEquidistant;
  if (name == "rational_polynomial") return DistortionModel::kRationalPolynomial;
  if (name == "inverse_brown_conrady") return DistortionModel::kInverseBrownConrady;
  return std::nullopt;
}

bool ValidCoefficientCount(DistortionModel model, std::size_t n) {
  switch (model) {
    case DistortionModel::kNone: return n == 0;
    case DistortionModel::kRadTan: return n == 4 || n == 5;
    case DistortionModel::kEquidistant: return n == 4;
    case DistortionModel::kRationalPolynomial: return n == 8;
    case DistortionModel::kInverseBrownConrady: return n == 5;
  }
  return false;
}

std::string ToString(DistortionModel model) {
  switch (model) {
    case DistortionModel::kNone: return "none";
    case DistortionModel::kRadTan: return "radtan";
    case DistortionModel::kEquidistant: return "equidistant";
    case DistortionModel::kRationalPolynomial: return "rational_polynomial";
    case DistortionModel::kInverseBrownConrady: return "inverse_brown_conrady";
  }
  return "none";
}

CameraModel CameraModel::FromHorizontalFov(int width, int height, double hfov_rad) {
  CameraModel c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = (width / 2.0) / std::tan(hfov_rad / 2.0);
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  return c;
}

Vec2 CameraModel::Distort(const Vec2& xn) const {
  const double x = xn.x(), y = xn.y();
  switch (distortion) {
    case DistortionModel::kNone: return xn;
    case DistortionModel::kRadTan: {
      const double k1 = coeffs[0], k2 = coeffs[1], p1 = coeffs[2], p2 = coeffs[3], k3 = coeffs[4];
      const double r2 = x * x + y * y;
      const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
      return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
              y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
    }
    case DistortionModel::kEquidistant: {
      const double r = std::sqrt(x * x + y * y);
      if (r < 1e-12) return xn;
      const double th = std::atan(r);
      const double th2 = th * th;
      const double thd =
          th * (1.0 + th2 * (coeffs[0] + th2 * (coeffs[1] + th2 * (coeffs[2] + th2 * coeffs[3]))));
      return xn * (thd / r);
    }
    case DistortionModel::kRationalPolynomial: {
      const double k1 = coeffs[0], k2 = coeffs[1], p1 = coeffs[2], p2 = coeffs[3], k3 = coeffs[4];
      const double k4 = coeffs[5], k5 = coeffs[6], k6 = coeffs[7];
      const double r2 = x * x + y * y;
      const double radial = (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)));
      return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
              y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
    }
    case DistortionModel::kInverseBrownConrady: {
      const double k1 = coeffs[0], k2 = coeffs[1], p1 = coeffs[2], p2 = coeffs[3], k3 = coeffs[4];
      const double r2 = x * x + y * y;
      const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
      const double xr = x * radial, yr = y * radial;
      return {xr + 2.0 * p1 * xr * yr + p2 * (r2 + 2.0 * xr * xr),
              yr + 2.0 * p2 * xr * yr + p1 * (r2 + 2.0 * yr * yr)};
    }
  }
  return xn;
}

std::optional<Vec2> CameraModel::Undistort(const Vec2& xd) const {
  if (distortion == DistortionModel::kNone) return xd;
  // Gauss-Newton on Distort(x) = xd with a numeric 2x2 Jacobian; starts from x = xd.
  Vec2 x = xd;
  for (int it = 0; it < 50; ++it) {
    const Vec2 f = Distort(x) - xd;
    if (f.norm() < 1e-14) return x;
    const double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (Distort(x + Vec2(h, 0)) - Distort(x - Vec2(h, 0))) / (2 * h);
    J.col(1) = (Distort(x + Vec2(0, h)) - Distort(x - Vec2(0, h))) / (2 * h);
    if (std::abs(J.determinant()) < 1e-12) return std::nullopt;
    x -= J.inverse() * f;
    if (!std::isfinite(x.x()) || !std::isfinite(x.y())) return std::nullopt;
  }
  if ((Distort(x) - xd).norm() < 1e-9) return x;
  return std::nullopt;
}

std::optional<Vec2> CameraModel::Project(const Vec3& p_cam) const {
  if (p_cam.z() <= 0.0) return std::nullopt;
  const Vec2 xd = Distort(Vec2(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z()));
  return Vec2(fx * xd.x() + cx, fy * xd.y() + cy);
}

std::optional<Vec3> CameraModel::Ray(const Vec2& uv) const {
  const Vec2 xd((uv.x() - cx) / fx, (uv.y() - cy) / fy);
  const auto xn = Undistort(xd);
  if (!xn) return std::nullopt;
  return Vec3(xn->x(), xn->y(), 1.0);
}

Mat3 CameraModel::K() const {
  Mat3 K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

}  // namespace fusion
