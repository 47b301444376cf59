// Ray-traced target images: printed-target geometry and the renderer.
#include "fusion/sim/markers.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fusion/calib/detect.hpp"
#include "fusion/core/error.hpp"

namespace fusion::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Marker bit matrices, row-major (marker_bits x marker_bits), 1 = white.
struct MarkerBits {
  int n = 0;  // bits per side, without the border
  std::map<int, std::vector<std::uint8_t>> bits;
};

MarkerBits BitsOf(const PrintedTarget& target) {
  MarkerBits out;
  if (target.markers.empty()) return out;
  const int dict_id = calib::PredefinedDictionaryId(target.dictionary);
  if (dict_id < 0) throw InputError("RenderTargets: unknown dictionary '" + target.dictionary + "'");
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(dict_id);
  out.n = dict->markerSize;
  for (const PrintedMarker& m : target.markers) {
    if (m.id < 0 || m.id >= dict->bytesList.rows)
      throw InputError("RenderTargets: marker id " + std::to_string(m.id) + " is not in " +
                       target.dictionary);
    const cv::Mat bits =
        cv::aruco::Dictionary::getBitsFromByteList(dict->bytesList.rowRange(m.id, m.id + 1), out.n);
    std::vector<std::uint8_t> b(static_cast<size_t>(out.n * out.n));
    for (int r = 0; r < out.n; ++r)
      for (int c = 0; c < out.n; ++c) b[r * out.n + c] = bits.at<std::uint8_t>(r, c) ? 1 : 0;
    out.bits[m.id] = std::move(b);
  }
  return out;
}

// A target prepared for shading: plane in the camera frame, marker axes in the plane.
struct PreparedMarker {
  Vec2 origin, ex, ey;  // corner 0, and edge vectors to corner 1 / corner 3 divided by |.|^2
  const std::uint8_t* bits = nullptr;
};

struct PreparedTarget {
  Mat3 R_cam_target;
  Vec3 t_cam_target;
  Vec3 normal_cam;   // target z axis in the camera frame
  Vec3 face_cam;     // printed face normal in the camera frame
  double plane_d = 0.0;  // normal_cam . t
  const PrintedTarget* target = nullptr;
  std::vector<PreparedMarker> markers;
  int n_bits = 0;
};

enum Shade : int { kBlack = 0, kWhite = 1, kBack = 2 };

// Albedo class of a point of the target plane (target x, y), or -1 when off the sheet.
int ShadeAt(const PreparedTarget& pt, double x, double y) {
  const PrintedTarget& t = *pt.target;
  if (x < t.sheet_min_m.x() || y < t.sheet_min_m.y() || x > t.sheet_max_m.x() ||
      y > t.sheet_max_m.y())
    return -1;
  for (const auto& sq : t.black_squares_m)
    if (x >= sq[0].x() && x < sq[1].x() && y >= sq[0].y() && y < sq[1].y()) return kBlack;
  const int cells = pt.n_bits + 2;
  for (const PreparedMarker& m : pt.markers) {
    const Vec2 d(x - m.origin.x(), y - m.origin.y());
    const double s = d.dot(m.ex), r = d.dot(m.ey);
    if (s < 0.0 || s >= 1.0 || r < 0.0 || r >= 1.0) continue;
    const int cx = static_cast<int>(s * cells), cy = static_cast<int>(r * cells);
    if (cx == 0 || cy == 0 || cx == cells - 1 || cy == cells - 1) return kBlack;
    return m.bits[(cy - 1) * pt.n_bits + (cx - 1)] ? kWhite : kBlack;
  }
  return kWhite;
}

// Label of the first surface along unit-z ray (x, y, 1): -1 background, else 3*target + shade.
// Also returns the hit point's image-independent data needed for shading (none beyond label).
inline int Trace(const std::vector<PreparedTarget>& targets, double rx, double ry) {
  if (!std::isfinite(rx)) return -1;
  const Vec3 r(rx, ry, 1.0);
  double best_z = std::numeric_limits<double>::infinity();
  int label = -1;
  for (size_t i = 0; i < targets.size(); ++i) {
    const PreparedTarget& pt = targets[i];
    const double denom = pt.normal_cam.dot(r);
    if (std::abs(denom) < 1e-12) continue;
    const double z = pt.plane_d / denom;
    if (z <= 1e-6 || z >= best_z) continue;
    const Vec3 p_t = pt.R_cam_target.transpose() * (z * r - pt.t_cam_target);
    const int shade = ShadeAt(pt, p_t.x(), p_t.y());
    if (shade < 0) continue;
    best_z = z;
    label = 3 * static_cast<int>(i) + (pt.face_cam.dot(r) < 0.0 ? shade : kBack);
  }
  return label;
}

// A normalised line kernel from -d/2 to +d/2 (the exposure centred on the image's instant):
// the line's points splatted bilinearly, odd size.
cv::Mat MotionKernel(const Vec2& d) {
  const int half = static_cast<int>(std::ceil(0.5 * d.cwiseAbs().maxCoeff())) + 1;
  cv::Mat k = cv::Mat::zeros(2 * half + 1, 2 * half + 1, CV_64F);
  const int n = std::max(16, static_cast<int>(16 * d.norm()));
  for (int i = 0; i < n; ++i) {
    const Vec2 p = ((i + 0.5) / n - 0.5) * d + Vec2(half, half);
    const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
    const double a = p.x() - x0, b = p.y() - y0;
    k.at<double>(y0, x0) += (1 - a) * (1 - b);
    k.at<double>(y0, x0 + 1) += a * (1 - b);
    k.at<double>(y0 + 1, x0) += (1 - a) * b;
    k.at<double>(y0 + 1, x0 + 1) += a * b;
  }
  return k / cv::sum(k)[0];
}

// A normalised disc of radius r (pixels), each kernel cell weighted by the disc's area in it
// (8 x 8 samples a cell).
cv::Mat DiscKernel(double r) {
  const int half = static_cast<int>(std::ceil(r + 0.5));
  cv::Mat k = cv::Mat::zeros(2 * half + 1, 2 * half + 1, CV_64F);
  constexpr int kSub = 8;
  for (int y = -half; y <= half; ++y)
    for (int x = -half; x <= half; ++x) {
      int inside = 0;
      for (int j = 0; j < kSub; ++j)
        for (int i = 0; i < kSub; ++i) {
          const double px = x - 0.5 + (i + 0.5) / kSub, py = y - 0.5 + (j + 0.5) / kSub;
          inside += px * px + py * py <= r * r;
        }
      k.at<double>(y + half, x + half) = inside;
    }
  if (cv::sum(k)[0] <= 0.0) k.at<double>(half, half) = 1.0;  // a disc smaller than a sample
  return k / cv::sum(k)[0];
}

}  // namespace

void MarkerRenderOptions::Validate() const {
  const auto need = [](bool ok, const char* rule) {
    if (!ok) throw InputError(std::string("MarkerRenderOptions: ") + rule);
  };
  const auto unit = [](double v) { return v >= 0.0 && v <= 1.0; };
  need(supersampling >= 1 && supersampling <= 16, "supersampling must be in 1..16");
  need(unit(white_albedo) && unit(black_albedo) && unit(back_albedo) && unit(background_albedo) &&
           unit(background_texture),
       "albedos and background_texture must be in 0..1");
  need(gain > 0.0, "gain must be > 0");
  need(std::abs(light_gradient) < 2.0, "|light_gradient| must be < 2");
  need(blur_sigma_px >= 0.0, "blur_sigma_px must be >= 0");
  need(noise_sigma >= 0.0, "noise_sigma must be >= 0");
  need(motion_blur_px.allFinite() && motion_blur_px.norm() < 100.0, "|motion_blur_px| must be < 100");
  need(defocus_radius_px >= 0.0 && defocus_radius_px < 50.0, "defocus_radius_px must be in [0, 50)");
  need(vignetting >= 0.0 && vignetting <= 0.95, "vignetting must be in 0..0.95");
  need(electrons_per_gray >= 0.0, "electrons_per_gray must be >= 0");
  need(jpeg_quality >= 0 && jpeg_quality <= 100, "jpeg_quality must be in 0..100");
}

bool LensResidual::IsZero() const {
  return radial_r8 == 0.0 &&
         std::all_of(thin_prism.begin(), thin_prism.end(), [](double s) { return s == 0.0; });
}

Vec2 LensResidual::Offset(const Vec2& xn) const {
  const double r2 = xn.squaredNorm(), r4 = r2 * r2;
  return Vec2(thin_prism[0] * r2 + thin_prism[1] * r4, thin_prism[2] * r2 + thin_prism[3] * r4) +
         radial_r8 * r4 * r4 * xn;
}

std::optional<Vec2> ProjectThroughLens(const CameraModel& camera, const LensResidual& lens,
                                       const Vec3& p_cam) {
  if (p_cam.z() <= 0.0) return std::nullopt;
  const Vec2 xn = p_cam.head<2>() / p_cam.z();
  const Vec2 xd = camera.Distort(xn) + lens.Offset(xn);
  return Vec2(camera.fx * xd.x() + camera.cx, camera.fy * xd.y() + camera.cy);
}

PrintedTarget MakePrintedTarget(const io::TargetSpec& spec, int marker_id, double margin_m) {
  PrintedTarget out;
  out.dictionary = spec.type == io::TargetType::kAprilGrid ? "DICT_APRILTAG_36h11" : spec.dictionary;
  const calib::TargetPoints layout = calib::TargetLayout(spec, marker_id);
  Vec2 lo(1e9, 1e9), hi(-1e9, -1e9);
  const auto grow = [&](const Vec3& p) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  };
  double margin = margin_m;
  switch (spec.type) {
    case io::TargetType::kArucoMarkers:
    case io::TargetType::kArucoGrid: {
      for (size_t i = 0; i + 3 < layout.point_ids.size(); i += 4) {
        PrintedMarker m;
        m.id = layout.point_ids[i] / 4;
        for (int k = 0; k < 4; ++k) {
          m.corners_target_m[k] = layout.points_target_m[i + k];
          grow(m.corners_target_m[k]);
        }
        out.markers.push_back(m);
      }
      if (margin < 0)
        margin = spec.type == io::TargetType::kArucoMarkers ? 0.25 * spec.marker_length_m
                                                             : spec.marker_separation_m;
      break;
    }
    case io::TargetType::kAprilGrid: {
      const double size = spec.marker_length_m;
      const double pitch = size + spec.marker_separation_m;
      for (int i = 0; i < spec.rows * spec.cols; ++i) {
        const double x0 = (i % spec.cols) * pitch, y0 = (i / spec.cols) * pitch;
        PrintedMarker m;
        m.id = spec.first_id + i;
        m.corners_target_m = {Vec3(x0, y0 + size, 0), Vec3(x0 + size, y0 + size, 0),
                              Vec3(x0 + size, y0, 0), Vec3(x0, y0, 0)};
        for (const Vec3& c : m.corners_target_m) grow(c);
        out.markers.push_back(m);
      }
      if (margin < 0) margin = spec.marker_separation_m;
      break;
    }
    case io::TargetType::kCharuco: {
      // Markers from OpenCV's own board (ids, corners); black squares are the squares that
      // hold no marker, so the colouring follows OpenCV's convention whatever it is.
      const double s = spec.square_length_m;
      std::vector<std::vector<bool>> has_marker(spec.rows, std::vector<bool>(spec.cols, false));
      const cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
          spec.cols, spec.rows, static_cast<float>(s), static_cast<float>(spec.marker_length_m),
          cv::aruco::getPredefinedDictionary(calib::PredefinedDictionaryId(spec.dictionary)));
      for (size_t i = 0; i < board->ids.size(); ++i) {
        PrintedMarker m;
        m.id = board->ids[i] + spec.first_id;
        Vec2 centre(0, 0);
        for (int k = 0; k < 4; ++k) {
          const cv::Point3f& p = board->objPoints[i][k];
          m.corners_target_m[k] = Vec3(p.x, p.y, p.z);
          centre += 0.25 * Vec2(p.x, p.y);
        }
        const int cx = static_cast<int>(std::floor(centre.x() / s));
        const int cy = static_cast<int>(std::floor(centre.y() / s));
        if (cx >= 0 && cy >= 0 && cx < spec.cols && cy < spec.rows) has_marker[cy][cx] = true;
        out.markers.push_back(m);
      }
      for (int y = 0; y < spec.rows; ++y)
        for (int x = 0; x < spec.cols; ++x)
          if (!has_marker[y][x])
            out.black_squares_m.push_back({Vec2(x * s, y * s), Vec2((x + 1) * s, (y + 1) * s)});
      lo = Vec2(0, 0);
      hi = Vec2(spec.cols * s, spec.rows * s);
      if (margin < 0) margin = s;
      break;
    }
    case io::TargetType::kCheckerboard: {
      const double s = spec.square_length_m;
      // (rows+1) x (cols+1) squares around the inner corners (c*s, r*s); the square left-above
      // of inner corner 0 is black.
      for (int j = 0; j <= spec.rows; ++j)
        for (int i = 0; i <= spec.cols; ++i)
          if ((i + j) % 2 == 0)
            out.black_squares_m.push_back(
                {Vec2((i - 1) * s, (j - 1) * s), Vec2(i * s, j * s)});
      lo = Vec2(-s, -s);
      hi = Vec2(spec.cols * s, spec.rows * s);
      if (margin < 0) margin = s;
      break;
    }
  }
  out.sheet_min_m = lo - Vec2(margin, margin);
  out.sheet_max_m = hi + Vec2(margin, margin);
  // The printed face: right x up of the first marker (markers are printed upright); boards
  // without markers follow OpenCV's chessboard frame (y down the rows: face towards -z).
  if (!out.markers.empty()) {
    const auto& c = out.markers.front().corners_target_m;
    out.face_normal_target = (c[1] - c[0]).cross(c[0] - c[3]).normalized();
  } else {
    out.face_normal_target = -Vec3::UnitZ();
  }
  return out;
}

PixelCornerRays ComputePixelCornerRays(const CameraModel& camera) {
  return ComputePixelCornerRays(camera, LensResidual{});
}

PixelCornerRays ComputePixelCornerRays(const CameraModel& camera, const LensResidual& lens) {
  FUSION_CHECK(camera.width > 0 && camera.height > 0, "camera without size");
  const bool exact_model = lens.IsZero();
  PixelCornerRays out;
  out.camera = camera;
  const int W = camera.width + 1, H = camera.height + 1;
  out.corner_rays.assign(static_cast<size_t>(W) * H, Eigen::Vector2d(kNaN, kNaN));
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      for (int u = 0; u < W; ++u) {
        const Vec2 uv(u - 0.5, v - 0.5);
        const Vec2 xd((uv.x() - camera.cx) / camera.fx, (uv.y() - camera.cy) / camera.fy);
        auto xn = camera.Undistort(xd);
        // The residual terms are small: x_n = Undistort(x_d - Offset(x_n)) contracts.
        for (int it = 0; !exact_model && xn && it < 20; ++it) {
          const auto next = camera.Undistort(xd - lens.Offset(*xn));
          const bool done = next && (*next - *xn).norm() < 1e-12;
          xn = next;
          if (done) break;
        }
        if (!xn) continue;
        // Guard against a root of the distortion polynomial beyond its monotonic range.
        if ((camera.Distort(*xn) + lens.Offset(*xn) - xd).norm() > 1e-9) continue;
        out.corner_rays[static_cast<size_t>(v) * W + u] = *xn;
      }
  });
  return out;
}

cv::Mat RenderTargets(const PixelCornerRays& rays, const std::vector<TargetInView>& targets,
                      const MarkerRenderOptions& options) {
  options.Validate();
  const CameraModel& cam = rays.camera;
  const int w = cam.width, h = cam.height, W = w + 1;
  FUSION_CHECK(rays.corner_rays.size() == static_cast<size_t>(W) * (h + 1), "rays of another camera");

  std::vector<MarkerBits> bits(targets.size());
  std::vector<PreparedTarget> prepared(targets.size());
  for (size_t i = 0; i < targets.size(); ++i) {
    FUSION_CHECK(targets[i].target != nullptr, "TargetInView without target");
    bits[i] = BitsOf(*targets[i].target);
    PreparedTarget& pt = prepared[i];
    pt.target = targets[i].target;
    pt.R_cam_target = targets[i].T_cam_target.linear();
    pt.t_cam_target = targets[i].T_cam_target.translation();
    pt.normal_cam = pt.R_cam_target.col(2);
    pt.face_cam = pt.R_cam_target * pt.target->face_normal_target;
    pt.plane_d = pt.normal_cam.dot(pt.t_cam_target);
    pt.n_bits = bits[i].n;
    for (const PrintedMarker& m : pt.target->markers) {
      PreparedMarker pm;
      const Vec2 c0 = m.corners_target_m[0].head<2>();
      const Vec2 e1 = m.corners_target_m[1].head<2>() - c0;
      const Vec2 e3 = m.corners_target_m[3].head<2>() - c0;
      pm.origin = c0;
      pm.ex = e1 / e1.squaredNorm();
      pm.ey = e3 / e3.squaredNorm();
      pm.bits = bits[i].bits.at(m.id).data();
      pt.markers.push_back(pm);
    }
  }

  // Labels at pixel corners.
  std::vector<int> corner_label(static_cast<size_t>(W) * (h + 1));
  cv::parallel_for_(cv::Range(0, h + 1), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      for (int u = 0; u < W; ++u) {
        const auto& r = rays.corner_rays[static_cast<size_t>(v) * W + u];
        corner_label[static_cast<size_t>(v) * W + u] = Trace(prepared, r.x(), r.y());
      }
  });

  const double albedo[3] = {options.black_albedo, options.white_albedo, options.back_albedo};
  const auto background = [&](double u, double v) {
    return options.background_albedo +
           options.background_texture * std::sin(0.043 * u + 0.3) * std::cos(0.031 * v - 0.7);
  };
  const auto albedo_of = [&](int label, double u, double v) {
    return label < 0 ? background(u, v) : albedo[label % 3];
  };
  const int S = options.supersampling;
  cv::Mat radiance(h, w, CV_64F);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      double* out = radiance.ptr<double>(v);
      for (int u = 0; u < w; ++u) {
        // Uniform when the 4x4 pixel corners around this pixel (its own and its neighbours')
        // agree: a feature that enters the pixel without covering any of its corners then
        // still changes a neighbour's corner.
        const int l0 = corner_label[static_cast<size_t>(v) * W + u];
        bool uniform = true;
        for (int dv = -1; dv <= 2 && uniform; ++dv) {
          const int vv = std::clamp(v + dv, 0, h);
          for (int du = -1; du <= 2; ++du) {
            const int uu = std::clamp(u + du, 0, w);
            if (corner_label[static_cast<size_t>(vv) * W + uu] != l0) {
              uniform = false;
              break;
            }
          }
        }
        if (uniform && l0 < 0) {
          out[u] = background(u, v);
          continue;
        }
        if (uniform) {
          out[u] = albedo[l0 % 3];
          continue;
        }
        const auto& r00 = rays.corner_rays[static_cast<size_t>(v) * W + u];
        const auto& r10 = rays.corner_rays[static_cast<size_t>(v) * W + u + 1];
        const auto& r01 = rays.corner_rays[static_cast<size_t>(v + 1) * W + u];
        const auto& r11 = rays.corner_rays[static_cast<size_t>(v + 1) * W + u + 1];
        double sum = 0.0;
        for (int j = 0; j < S; ++j) {
          const double b = (j + 0.5) / S;
          for (int i = 0; i < S; ++i) {
            const double a = (i + 0.5) / S;
            const Eigen::Vector2d r = (1 - b) * ((1 - a) * r00 + a * r10) + b * ((1 - a) * r01 + a * r11);
            sum += albedo_of(Trace(prepared, r.x(), r.y()), u - 0.5 + a, v - 0.5 + b);
          }
        }
        out[u] = sum / (S * S);
      }
    }
  });

  // The target's motion over the exposure and the defocus disc blur the scene's radiance.
  if (options.motion_blur_px.norm() > 1e-3)
    cv::filter2D(radiance, radiance, -1, MotionKernel(options.motion_blur_px), cv::Point(-1, -1), 0.0,
                 cv::BORDER_REFLECT);
  if (options.defocus_radius_px > 0.0)
    cv::filter2D(radiance, radiance, -1, DiscKernel(options.defocus_radius_px), cv::Point(-1, -1), 0.0,
                 cv::BORDER_REFLECT);
  // Light: gain, a horizontal illumination gradient and vignetting, then the lens blur, then
  // sensor noise.
  const double r2_corner = std::max({Vec2(cam.cx + 0.5, cam.cy + 0.5).squaredNorm(),
                                     Vec2(w - 0.5 - cam.cx, cam.cy + 0.5).squaredNorm(),
                                     Vec2(cam.cx + 0.5, h - 0.5 - cam.cy).squaredNorm(),
                                     Vec2(w - 0.5 - cam.cx, h - 0.5 - cam.cy).squaredNorm()});
  for (int v = 0; v < h; ++v) {
    double* row = radiance.ptr<double>(v);
    for (int u = 0; u < w; ++u) {
      const double r2 = Vec2(u - cam.cx, v - cam.cy).squaredNorm();
      row[u] *= options.gain * (1.0 + options.light_gradient * ((u + 0.5) / w - 0.5)) *
                (1.0 - options.vignetting * r2 / r2_corner);
    }
  }
  if (options.blur_sigma_px > 0.0)
    cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), options.blur_sigma_px, options.blur_sigma_px,
                     cv::BORDER_REFLECT);
  if (options.noise_sigma > 0.0 || options.electrons_per_gray > 0.0) {
    cv::Mat noise(h, w, CV_64F);
    cv::RNG rng(options.seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
    // Read noise and shot noise (Poisson in electrons, Gaussian at these counts).
    for (int v = 0; v < h; ++v) {
      double* row = radiance.ptr<double>(v);
      const double* n = noise.ptr<double>(v);
      for (int u = 0; u < w; ++u) {
        const double shot_var =
            options.electrons_per_gray > 0.0 ? std::max(row[u], 0.0) / options.electrons_per_gray : 0.0;
        row[u] += n[u] * std::sqrt(options.noise_sigma * options.noise_sigma + shot_var);
      }
    }
  }
  cv::Mat out;
  radiance.convertTo(out, CV_8U);  // rounds and saturates
  if (options.jpeg_quality > 0) {
    std::vector<std::uint8_t> jpeg;
    FUSION_CHECK(cv::imencode(".jpg", out, jpeg, {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality}),
                 "JPEG encoding failed");
    out = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
    FUSION_CHECK(!out.empty(), "JPEG decoding failed");
  }
  return out;
}

}  // namespace fusion::sim
