// Depth and scan rendering against closed-form geometry.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"
#include "sim/sim_test_helpers.hpp"

namespace fusion::sim {
namespace {

using testing::CameraLooking;
using testing::LaserAt;

constexpr double kScale = 0.001;                // metres per depth unit
constexpr double kQuantTol = 0.5 * kScale + 1e-6;  // metres: half a quantum + float rays
constexpr double kGeomTol = 1e-9;                // metres: closed-form ray casting

// The exact ray (z = 1) of a pixel, computed here independently of CameraRays.
Vec3 PixelRay(const CameraModel& cam, int u, int v) { return {(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0}; }

World EmptyWorld() {
  World w;
  w.floor = false;
  return w;
}

// A thick wall whose front face is the vertical plane through `point` with unit normal `n` (facing the camera).
void AddWallFacing(World& w, const Vec2& point, const Vec2& n, double thickness = 0.5) {
  Box b;
  b.center_xy = point - n * (0.5 * thickness);
  b.size_xy = Vec2(thickness, 100.0);
  b.yaw_rad = std::atan2(n.y(), n.x());
  b.z_min_m = -50.0;
  b.z_max_m = 50.0;
  AddBox(w, b, "wall");
}

TEST(RenderDepth, FrontoParallelPlaneIsItsDistanceEverywhere) {
  World w = EmptyWorld();
  constexpr double kD = 2.3456;  // metres
  AddWallFacing(w, Vec2(kD, 0), Vec2(-1, 0));
  const CameraModel cam = D435DepthCamera();
  std::mt19937_64 rng(1);
  const DepthImage img = RenderDepth(w, 0, cam, CameraLooking(Vec3(0, 0, 1), 0.0), kScale, DepthNoiseOptions::Exact(), rng);
  ASSERT_EQ(img.width, 848);
  ASSERT_EQ(img.height, 480);
  const auto expected = static_cast<std::uint16_t>(std::lround(kD / kScale));
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u) ASSERT_EQ(img.at(u, v), expected) << u << "," << v;
}

TEST(RenderDepth, InclinedPlaneMatchesClosedForm) {
  World w = EmptyWorld();
  constexpr double kD = 3.0;                         // metres, plane through (kD, 0)
  const double alpha = DegToRad(35.0);               // plane normal yawed by alpha
  const Vec2 n(-std::cos(alpha), -std::sin(alpha));  // facing the camera
  AddWallFacing(w, Vec2(kD, 0), n, 1.0);
  const CameraModel cam = D435DepthCamera();
  const Isometry3 T_world_cam = CameraLooking(Vec3(0, 0, 1.0), 0.0);
  std::mt19937_64 rng(1);
  const DepthImage img = RenderDepth(w, 0, cam, T_world_cam, kScale, DepthNoiseOptions::Exact(), rng);
  const Vec3 n3(n.x(), n.y(), 0);
  const Vec3 p0(kD, 0, 0);
  int checked = 0;
  for (int v = 0; v < img.height; v += 3) {
    for (int u = 0; u < img.width; u += 3) {
      const Vec3 d = T_world_cam.linear() * PixelRay(cam, u, v);
      const double z = n3.dot(p0 - T_world_cam.translation()) / n3.dot(d);  // z-depth since ray z = 1
      ASSERT_GT(z, 0.0);
      if (z > 10.0) continue;
      ASSERT_NEAR(img.DepthAt(u, v), z, kQuantTol) << u << "," << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 40000);
}

TEST(RenderDepth, GrazingPixelsAreInvalid) {
  World w = EmptyWorld();
  const double alpha = DegToRad(60.0);
  const Vec2 n(-std::cos(alpha), -std::sin(alpha));
  AddWallFacing(w, Vec2(2.0, 0), n, 1.0);
  const CameraModel cam = D435DepthCamera();
  const Isometry3 T_world_cam = CameraLooking(Vec3(0, 0, 1.0), 0.0);
  DepthNoiseOptions opt = DepthNoiseOptions::Exact();
  opt.max_incidence_deg = 75.0;
  opt.max_depth_m = 1000.0;
  std::mt19937_64 rng(1);
  const DepthImage img = RenderDepth(w, 0, cam, T_world_cam, 0.01, opt, rng);
  const Vec3 n3(n.x(), n.y(), 0);
  int grazing = 0, seen = 0;
  for (int v = 0; v < img.height; v += 2) {
    for (int u = 0; u < img.width; u += 2) {
      const Vec3 d = T_world_cam.linear() * PixelRay(cam, u, v);
      const double cos_inc = std::abs(n3.dot(d)) / d.norm();
      const double inc_deg = RadToDeg(std::acos(cos_inc));
      if (std::abs(inc_deg - 75.0) < 0.01) continue;  // too close to the threshold to call
      const double z = n3.dot(Vec3(2.0, 0, 0) - T_world_cam.translation()) / n3.dot(d);
      if (z <= 0.0 || z > 600.0) continue;  // misses (ray parallel or away) or beyond 16 bits
      if (inc_deg > 75.0) {
        ASSERT_EQ(img.at(u, v), 0) << u << "," << v << " incidence " << inc_deg;
        ++grazing;
      } else {
        ASSERT_NEAR(img.DepthAt(u, v), z, 0.005 + 1e-6) << u << "," << v;
        ++seen;
      }
    }
  }
  EXPECT_GT(grazing, 1000);
  EXPECT_GT(seen, 1000);
}

TEST(RenderDepth, CylinderMatchesClosedForm) {
  World w = EmptyWorld();
  constexpr double kD = 2.0, kR = 0.3;  // metres: axis at (kD, 0.1), radius
  Cylinder c;
  c.center_xy = Vec2(kD, 0.1);
  c.radius_m = kR;
  c.z_min_m = 0.5;
  c.z_max_m = 1.3;
  AddCylinder(w, c, "pillar");
  const CameraModel cam = D435DepthCamera();
  const Isometry3 T_world_cam = CameraLooking(Vec3(0, 0, 1.0), 0.0);
  std::mt19937_64 rng(1);
  const DepthImage img = RenderDepth(w, 0, cam, T_world_cam, kScale, DepthNoiseOptions::Exact(), rng);
  int hits = 0, misses = 0;
  double min_depth = 1e9;
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const Vec3 d = T_world_cam.linear() * PixelRay(cam, u, v);
      const Vec3 o = T_world_cam.translation();
      // Side: |o_xy + s d_xy - c|^2 = r^2, smallest positive root.
      const double px = o.x() - c.center_xy.x(), py = o.y() - c.center_xy.y();
      const double a = d.x() * d.x() + d.y() * d.y(), b = 2 * (px * d.x() + py * d.y());
      const double cc = px * px + py * py - kR * kR;
      const double disc = b * b - 4 * a * cc;
      double expected = 0.0;
      if (disc >= 0) {
        const double s = (-b - std::sqrt(disc)) / (2 * a);
        const double z = o.z() + s * d.z();
        if (z >= c.z_min_m && z <= c.z_max_m) expected = s;
      }
      // The camera (z = 1) is between the caps: caps are never seen.
      if (expected == 0.0) {
        // Near the silhouette, the exact answer is too close to call.
        if (disc > -1e-4 && disc < 1e-4) continue;
        ASSERT_EQ(img.at(u, v), 0) << u << "," << v;
        ++misses;
      } else {
        const double z_hit = o.z() + expected * d.z();
        if (std::abs(z_hit - c.z_min_m) < 1e-3 || std::abs(z_hit - c.z_max_m) < 1e-3) continue;
        ASSERT_NEAR(img.DepthAt(u, v), expected, kQuantTol) << u << "," << v;
        min_depth = std::min(min_depth, img.DepthAt(u, v));
        ++hits;
      }
    }
  }
  EXPECT_GT(hits, 5000);
  EXPECT_GT(misses, 100000);
  // The smallest z-depth (= world x here) of the side is the circle's point of least x.
  EXPECT_NEAR(min_depth, kD - kR, 0.002);
}

TEST(RenderDepth, BoxCornerMatchesClosedForm) {
  World w = EmptyWorld();
  // A 2 m cube turned 45 degrees so that a vertical edge points at the camera, at x = kD.
  constexpr double kD = 2.5, kH = 1.0;  // metres: edge distance, half side
  Box b;
  b.center_xy = Vec2(kD + kH * std::sqrt(2.0), 0.0);
  b.size_xy = Vec2(2 * kH, 2 * kH);
  b.yaw_rad = DegToRad(45.0);
  b.z_min_m = 0.0;
  b.z_max_m = 2.0;
  AddBox(w, b);
  const CameraModel cam = D435DepthCamera();
  const Isometry3 T_world_cam = CameraLooking(Vec3(0, 0, 1.0), 0.0);
  std::mt19937_64 rng(1);
  const DepthImage img = RenderDepth(w, 0, cam, T_world_cam, kScale, DepthNoiseOptions::Exact(), rng);
  // The two faces meeting at the edge (kD, 0): outward normals (-1, +-1)/sqrt(2).
  const Vec3 corner(kD, 0, 0);
  const Vec3 n1 = Vec3(-1, 1, 0).normalized(), n2 = Vec3(-1, -1, 0).normalized();
  const Vec3 o = T_world_cam.translation();
  int checked = 0;
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const Vec3 d = T_world_cam.linear() * PixelRay(cam, u, v);
      // Entering the convex wedge: the larger of the two plane parameters.
      const double s = std::max(n1.dot(corner - o) / n1.dot(d), n2.dot(corner - o) / n2.dot(d));
      const Vec3 p = o + s * d;
      if (std::abs(p.y()) > 0.9 * kH * std::sqrt(2.0) || p.z() < 0.05 || p.z() > 1.95) continue;
      ASSERT_NEAR(img.DepthAt(u, v), s, kQuantTol) << u << "," << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 50000);
}

TEST(RenderDepth, FloorSeenFromTiltedCamera) {
  World w;  // floor only
  const CameraModel cam = D435DepthCamera();
  constexpr double kHeight = 0.8;
  const double pitch = DegToRad(40.0);
  const Isometry3 T_world_cam = CameraLooking(Vec3(0, 0, kHeight), 0.3, pitch);
  std::mt19937_64 rng(1);
  const DepthImage img = RenderDepth(w, 0, cam, T_world_cam, kScale, DepthNoiseOptions::Exact(), rng);
  for (int v = 0; v < img.height; v += 7) {
    for (int u = 0; u < img.width; u += 7) {
      const Vec3 d = T_world_cam.linear() * PixelRay(cam, u, v);
      const double s = d.z() < 0 ? -kHeight / d.z() : 0.0;
      if (s <= 0.0 || s > 10.0) {
        if (s > 10.0 && s < 10.01) continue;
        ASSERT_EQ(img.at(u, v), 0);
      } else {
        ASSERT_NEAR(img.DepthAt(u, v), s, kQuantTol);
      }
    }
  }
}

TEST(RenderDepth, QuantisedToDepthScale) {
  World w = EmptyWorld();
  constexpr double kD = 1.23456;
  AddWallFacing(w, Vec2(kD, 0), Vec2(-1, 0));
  const CameraModel cam = D435DepthCamera(212, 120);
  const Isometry3 T = CameraLooking(Vec3(0, 0, 1), 0.0);
  std::mt19937_64 rng(1);
  for (const double scale : {0.001, 0.0001, 0.004, 0.01}) {
    const DepthImage img = RenderDepth(w, 0, cam, T, scale, DepthNoiseOptions::Exact(), rng);
    EXPECT_EQ(img.depth_scale, scale);
    EXPECT_EQ(img.at(100, 60), static_cast<std::uint16_t>(std::lround(kD / scale))) << scale;
  }
  // 7 m at 0.1 mm per unit does not fit 16 bits: no measurement rather than a wrapped value.
  World far = EmptyWorld();
  AddWallFacing(far, Vec2(7.0, 0), Vec2(-1, 0));
  const DepthImage img = RenderDepth(far, 0, cam, T, 0.0001, DepthNoiseOptions::Exact(), rng);
  for (std::uint16_t v : img.data) ASSERT_EQ(v, 0);
}

TEST(RenderDepth, RangeLimitsGiveZeroAndNearSurfacesStillOcclude) {
  const CameraModel cam = D435DepthCamera(212, 120);
  const Isometry3 T = CameraLooking(Vec3(0, 0, 1), 0.0);
  DepthNoiseOptions opt = DepthNoiseOptions::Exact();
  opt.min_depth_m = 0.3;
  opt.max_depth_m = 3.0;
  std::mt19937_64 rng(1);
  World far = EmptyWorld();
  AddWallFacing(far, Vec2(3.5, 0), Vec2(-1, 0));
  for (std::uint16_t v : RenderDepth(far, 0, cam, T, kScale, opt, rng).data) ASSERT_EQ(v, 0);
  // A panel at 0.2 m in front of a wall at 1 m: the panel is too near to measure, and hides the wall.
  World near = EmptyWorld();
  AddWallFacing(near, Vec2(1.0, 0), Vec2(-1, 0));
  Box panel;
  panel.center_xy = Vec2(0.21, 0.0);
  panel.size_xy = Vec2(0.02, 10.0);
  panel.z_min_m = -10;
  panel.z_max_m = 10;
  AddBox(near, panel);
  for (std::uint16_t v : RenderDepth(near, 0, cam, T, kScale, opt, rng).data) ASSERT_EQ(v, 0);
}

TEST(RenderDepth, DropoutRateAndNoiseGrowWithSquareOfDistance) {
  const CameraModel cam = D435DepthCamera();
  const Isometry3 T = CameraLooking(Vec3(0, 0, 1), 0.0);
  DepthNoiseOptions opt;  // the D435 defaults
  opt.max_incidence_deg = 90.0;
  opt.dropout_rate = 0.05;
  std::mt19937_64 rng(7);
  double sigma_measured[2];
  const double distances[2] = {1.0, 3.0};
  for (int k = 0; k < 2; ++k) {
    World w = EmptyWorld();
    AddWallFacing(w, Vec2(distances[k], 0), Vec2(-1, 0));
    const DepthImage img = RenderDepth(w, 0, cam, T, kScale, opt, rng);
    size_t zeros = 0;
    double sum = 0, sum2 = 0;
    size_t n = 0;
    for (std::uint16_t v : img.data) {
      if (v == 0) {
        ++zeros;
        continue;
      }
      const double e = v * kScale - distances[k];
      sum += e;
      sum2 += e * e;
      ++n;
    }
    const double rate = static_cast<double>(zeros) / img.data.size();
    const double rate_sigma = std::sqrt(0.05 * 0.95 / img.data.size());
    EXPECT_NEAR(rate, 0.05, 5 * rate_sigma) << distances[k];
    const double mean = sum / n;
    sigma_measured[k] = std::sqrt(sum2 / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 5 * sigma_measured[k] / std::sqrt(static_cast<double>(n)) + 1e-4);
    // Intel's model plus the rounding to 1 mm (uniform, variance q^2 / 12).
    const double sigma_model = opt.subpixel_rms_px * distances[k] * distances[k] / (cam.fx * opt.baseline_m);
    const double expected = std::sqrt(sigma_model * sigma_model + kScale * kScale / 12.0);
    EXPECT_NEAR(sigma_measured[k], expected, 0.03 * expected) << distances[k];
  }
  EXPECT_GT(sigma_measured[1] / sigma_measured[0], 8.0);  // ~9 for z^2, diluted by the rounding at 1 m
}

TEST(RenderDepth, NoiseIsGaussianWithTheModelsSigmaAndNoBias) {
  // A fronto-parallel plane at 4 m: every pixel has the same z, so its errors are samples of one
  // distribution; at 4 m the model's sigma (57 mm) dwarfs the 1 mm rounding. Five frames
  // (2 M samples): sigma within 1 %, mean within 5 standard errors of 0, the fractions within
  // 1, 2 and 3 sigma those of a normal distribution, and neighbouring pixels uncorrelated.
  World w = EmptyWorld();
  constexpr double kD = 4.0;  // metres
  AddWallFacing(w, Vec2(kD, 0), Vec2(-1, 0));
  const CameraModel cam = D435DepthCamera();
  const CameraRays rays(cam);
  DepthNoiseOptions opt;
  opt.dropout_rate = 0.0;
  opt.max_incidence_deg = 90.0;
  const double sigma_model = opt.subpixel_rms_px * kD * kD / (cam.fx * opt.baseline_m);
  std::mt19937_64 rng(3);
  double sum = 0, sum2 = 0, lag_sum = 0;
  size_t n = 0, n_lag = 0, within[3] = {0, 0, 0};
  for (int frame = 0; frame < 5; ++frame) {
    const DepthImage img = RenderDepth(w, 0, rays, CameraLooking(Vec3(0, 0, 1), 0.0), kScale, opt, rng);
    for (int v = 0; v < img.height; ++v) {
      double previous = std::numeric_limits<double>::quiet_NaN();
      for (int u = 0; u < img.width; ++u) {
        ASSERT_NE(img.at(u, v), 0) << u << "," << v;  // no dropout, in range
        const double e = img.DepthAt(u, v) - kD;
        sum += e;
        sum2 += e * e;
        ++n;
        for (int k = 0; k < 3; ++k) within[k] += std::abs(e) <= (k + 1) * sigma_model;
        if (u > 0) {
          lag_sum += e * previous;
          ++n_lag;
        }
        previous = e;
      }
    }
  }
  const double mean = sum / n;
  const double sigma = std::sqrt(sum2 / n - mean * mean);
  const double expected = std::sqrt(sigma_model * sigma_model + kScale * kScale / 12.0);
  EXPECT_NEAR(sigma, expected, 0.01 * expected);
  EXPECT_NEAR(mean, 0.0, 5.0 * sigma / std::sqrt(static_cast<double>(n)));
  for (int k = 0; k < 3; ++k) {
    // |e| <= (k + 1) sigma for the rounded e: |e| below the next half quantum, for the normal.
    const double bound = (std::floor((k + 1) * sigma_model / kScale) + 0.5) * kScale;
    const double p = std::erf(bound / (sigma_model * std::sqrt(2.0)));
    EXPECT_NEAR(static_cast<double>(within[k]) / n, p, 5.0 * std::sqrt(p * (1 - p) / n)) << k + 1 << " sigma";
  }
  const double lag_correlation = lag_sum / n_lag / (sigma * sigma);
  EXPECT_LT(std::abs(lag_correlation), 0.005);
}

TEST(RenderDepth, DeterministicForASeedWhateverTheThreads) {
  World w = LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  const CameraModel cam = D435DepthCamera();
  const Isometry3 T = CameraLooking(Vec3(1.0, 1.0, 0.3), 0.5, -0.2);
  const DepthNoiseOptions opt;
  std::mt19937_64 a(42), b(42), c(43);
  const DepthImage ia = RenderDepth(w, SecondsToNs(1.5), cam, T, kScale, opt, a);
  DepthImage ib;
  {
    tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    ib = RenderDepth(w, SecondsToNs(1.5), cam, T, kScale, opt, b);
  }
  const DepthImage ic = RenderDepth(w, SecondsToNs(1.5), cam, T, kScale, opt, c);
  EXPECT_EQ(ia.data, ib.data);
  EXPECT_NE(ia.data, ic.data);
  EXPECT_EQ(a(), b());  // both generators advanced alike
}

// Pixels of an exact render of `w` that Raycast (the brute-force single-ray API, along each
// pixel's ray) sees within 10 m, and how many of them disagree beyond the quantisation.
struct RaycastAgreement {
  int valid = 0, disagree = 0;
};
RaycastAgreement CompareWithRaycast(const World& w, const CameraRays& rays, const Isometry3& T) {
  std::mt19937_64 rng(1);
  const TimeNs t = SecondsToNs(3.2);
  const DepthImage img = RenderDepth(w, t, rays, T, kScale, DepthNoiseOptions::Exact(), rng);
  RaycastAgreement a;
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      EXPECT_TRUE(rays.valid(u, v)) << u << "," << v;
      const Vec3 d = T.linear() * rays.ray(u, v).cast<double>();
      const RayHit hit = Raycast(w, t, T.translation(), d, 100.0);
      EXPECT_TRUE(hit.hit()) << u << "," << v;  // closed room with a ceiling
      if (!hit.hit()) continue;
      const double z = hit.range_m / d.norm();
      if (z > 10.0) continue;
      ++a.valid;
      if (std::abs(img.DepthAt(u, v) - z) > kQuantTol) ++a.disagree;
    }
  }
  return a;
}

// Silhouette pixels may flip between two surfaces when the renderer's ray (z = 1) and
// Raycast's normalised copy of it round differently exactly at an edge.
constexpr int kMaxEdgeTies = 2;

TEST(RenderDepth, AgreesWithRaycastInAFurnishedRoom) {
  // The culled renderer against the brute-force single-ray API, over a whole frame.
  const World w = LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  const CameraRays rays(D435DepthCamera(424, 240));
  for (const Isometry3& T : {CameraLooking(Vec3(1.0, 1.0, 0.25), 0.6, -0.26), CameraLooking(Vec3(6.0, 5.0, 1.2), -2.4, 0.3)}) {
    const RaycastAgreement a = CompareWithRaycast(w, rays, T);
    EXPECT_GT(a.valid, 90000);
    EXPECT_LE(a.disagree, kMaxEdgeTies);
  }
}

TEST(RenderDepth, DistortedCameraAgreesWithRaycastInAFurnishedRoom) {
  // A radtan-distorted camera takes the per-pixel path for every solid (no polygons, no row
  // spans): each pixel's depth is that of Raycast along the ray of its undistorted coordinates.
  const World w = LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  CameraModel cam = D435DepthCamera(212, 120);
  cam.distortion = DistortionModel::kRadTan;
  cam.coeffs = {-0.12, 0.03, 0.001, -0.0005, 0.0};
  const CameraRays rays(cam);
  for (const Isometry3& T : {CameraLooking(Vec3(1.0, 1.0, 0.25), 0.6, -0.26), CameraLooking(Vec3(6.0, 5.0, 1.2), -2.4, 0.3)}) {
    const RaycastAgreement a = CompareWithRaycast(w, rays, T);
    EXPECT_GT(a.valid, 20000);
    EXPECT_LE(a.disagree, kMaxEdgeTies);
  }
}

TEST(RenderDepth, ConcavePrismMatchesRaycastBetweenAndAboveItsCaps) {
  // An L-shaped prism seen into its notch, clockwise and counter-clockwise, from between its
  // caps (its sides are drawn as polygons) and from above (per-pixel ray tests), against Raycast.
  const CameraModel cam = D435DepthCamera(424, 240);
  const CameraRays rays(cam);
  for (const bool clockwise : {false, true}) {
    World w;
    w.floor = false;
    Prism p;
    p.polygon_xy = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
    if (clockwise) std::reverse(p.polygon_xy.begin(), p.polygon_xy.end());
    p.z_min_m = 0.0;
    p.z_max_m = 1.0;
    AddPrism(w, p);
    for (const Isometry3& T : {CameraLooking(Vec3(3.5, 3.0, 0.4), -2.4, 0.05), CameraLooking(Vec3(3.5, 3.0, 1.8), -2.4, 0.5)}) {
      std::mt19937_64 rng(1);
      const DepthImage img = RenderDepth(w, 0, rays, T, kScale, DepthNoiseOptions::Exact(), rng);
      int disagree = 0, valid = 0;
      for (int v = 0; v < img.height; ++v)
        for (int u = 0; u < img.width; ++u) {
          const Vec3 d = T.linear() * rays.ray(u, v).cast<double>();
          const RayHit hit = Raycast(w, 0, T.translation(), d, 100.0);
          const double z = hit.hit() ? hit.range_m / d.norm() : 0.0;
          valid += z > 0.0;
          if (std::abs(img.DepthAt(u, v) - z) > kQuantTol) ++disagree;
        }
      EXPECT_GT(valid, 5000) << T.translation().transpose();
      EXPECT_LE(disagree, 2) << T.translation().transpose();  // silhouette ties, as in the room test
    }
  }
}

TEST(Raycast, FloorCeilingAndWhichObject) {
  World w;
  w.ceiling_z_m = 2.5;
  ChairSpec chair;
  chair.pose = Pose2{2.0, 0.0, 0.0};
  const int chair_id = AddChair(w, chair, "chair");
  const RayHit down = Raycast(w, 0, Vec3(0, 0, 1.0), Vec3(1, 0, -1), 100.0);
  EXPECT_EQ(down.surface, HitSurface::kFloor);
  EXPECT_NEAR(down.range_m, std::sqrt(2.0), kGeomTol);
  EXPECT_TRUE(down.normal_world.isApprox(Vec3::UnitZ()));
  const RayHit up = Raycast(w, 0, Vec3(0, 0, 1.0), Vec3(0, 0, 1), 100.0);
  EXPECT_EQ(up.surface, HitSurface::kCeiling);
  EXPECT_NEAR(up.range_m, 1.5, kGeomTol);
  const RayHit none = Raycast(w, 0, Vec3(0, 0, 1.0), Vec3(0, 0, 1), 1.0);
  EXPECT_FALSE(none.hit());
  // Straight down onto the seat (top at 0.45 m).
  const RayHit seat = Raycast(w, 0, Vec3(2.0, 0.0, 1.0), Vec3(0, 0, -1), 100.0);
  EXPECT_EQ(seat.surface, HitSurface::kObject);
  EXPECT_EQ(seat.object, chair_id);
  EXPECT_NEAR(seat.range_m, 1.0 - chair.seat_height_m, kGeomTol);
  // Horizontally at 0.3 m onto a front leg's face (front legs at local x = +0.2075).
  const double leg_face = 2.0 + 0.5 * (chair.seat_depth_m - chair.leg_width_m) + 0.5 * chair.leg_width_m;
  const double leg_y = 0.5 * (chair.seat_width_m - chair.leg_width_m);
  const RayHit leg = Raycast(w, 0, Vec3(5.0, leg_y, 0.3), Vec3(-1, 0, 0), 100.0);
  EXPECT_EQ(leg.object, chair_id);
  EXPECT_NEAR(leg.range_m, 5.0 - leg_face, kGeomTol);
  EXPECT_TRUE(leg.normal_world.isApprox(Vec3::UnitX()));
}

TEST(Raycast, PrismSidesAndCaps) {
  World w;
  w.floor = false;
  Prism p;  // an L shape
  p.polygon_xy = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  p.z_min_m = 0.0;
  p.z_max_m = 1.0;
  AddPrism(w, p);
  // Into the notch of the L: passes the missing quadrant, then hits the inner face x = 1.
  const RayHit inner = Raycast(w, 0, Vec3(3.0, 1.5, 0.5), Vec3(-1, 0, 0), 100.0);
  EXPECT_NEAR(inner.range_m, 2.0, kGeomTol);
  EXPECT_TRUE(inner.normal_world.isApprox(Vec3::UnitX()));
  // Down onto the top of the L, then down through the notch (misses).
  EXPECT_NEAR(Raycast(w, 0, Vec3(0.5, 1.5, 3.0), Vec3(0, 0, -1), 100.0).range_m, 2.0, kGeomTol);
  EXPECT_FALSE(Raycast(w, 0, Vec3(1.5, 1.5, 3.0), Vec3(0, 0, -1), 100.0).hit());
  // From inside: the first surface is the exit face.
  EXPECT_NEAR(Raycast(w, 0, Vec3(0.5, 0.5, 0.5), Vec3(0, -1, 0), 100.0).range_m, 0.5, kGeomTol);
}

TEST(RenderScan, SeesOnlyChairLegsWhileDepthCameraSeesSeat) {
  World w;
  ChairSpec chair;
  chair.pose = Pose2{2.0, 0.3, DegToRad(200.0)};  // backrest away from the camera below
  const int chair_id = AddChair(w, chair, "chair");
  const Isometry3 T_world_laser = LaserAt(Vec3(0, 0, 0.30), 0.0);
  std::mt19937_64 rng(1);
  const io::ScanRecord scan = RenderScan(w, 0, T_world_laser, ScanOptions::Exact(), rng);
  ASSERT_EQ(scan.ranges_m.size(), 961u);
  EXPECT_NEAR(scan.angle_min_rad, -DegToRad(120), 1e-12);
  EXPECT_NEAR(scan.Angle(960), DegToRad(120), 1e-9);
  // Every return lies on the boundary of one of the four leg squares (in the chair frame).
  const double lx = 0.5 * (chair.seat_depth_m - chair.leg_width_m), ly = 0.5 * (chair.seat_width_m - chair.leg_width_m);
  const double hw = 0.5 * chair.leg_width_m;
  int returns = 0;
  for (size_t i = 0; i < scan.ranges_m.size(); ++i) {
    if (!scan.IsReturn(i)) {
      EXPECT_TRUE(std::isinf(scan.ranges_m[i]));
      continue;
    }
    ++returns;
    const Vec2 p_world = scan.ranges_m[i] * Vec2(std::cos(scan.Angle(i)), std::sin(scan.Angle(i)));
    const Vec2 p = chair.pose.inverse().transform(p_world);
    double best = 1e9;
    for (double sx : {-1.0, 1.0})
      for (double sy : {-1.0, 1.0}) {
        const Vec2 q = (p - Vec2(sx * lx, sy * ly)).cwiseAbs();
        best = std::min(best, std::max(q.x(), q.y()) - hw);  // 0 on the square's boundary
      }
    EXPECT_NEAR(best, 0.0, 1e-5) << "beam " << i;  // float ranges
  }
  EXPECT_GE(returns, 8);  // at least two legs, each a few beams wide
  // The depth camera above and behind sees the seat's top at 0.45 m.
  const CameraModel cam = D435DepthCamera();
  const Isometry3 T_world_cam = CameraLooking(Vec3(0.5, 0.3, 1.2), 0.0, DegToRad(30));
  const DepthImage img = RenderDepth(w, 0, cam, T_world_cam, kScale, DepthNoiseOptions::Exact(), rng);
  int seat_pixels = 0;
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u) {
      if (img.at(u, v) == 0) continue;
      const Vec3 p = T_world_cam * (PixelRay(cam, u, v) * img.DepthAt(u, v));
      const RayHit hit = Raycast(w, 0, T_world_cam.translation(), p - T_world_cam.translation(), 20.0);
      if (hit.object == chair_id && std::abs(p.z() - chair.seat_height_m) < 2e-3) ++seat_pixels;
    }
  EXPECT_GT(seat_pixels, 2000);
}

TEST(RenderScan, RangeLimitsNoiseAndAWalkingPerson) {
  World w;
  Person p;
  p.waypoints_xy = {{3.0, -2.0}, {3.0, 2.0}};
  p.speed_mps = 1.0;
  p.mode = WalkMode::kOnce;
  p.radius_m = 0.25;
  AddPerson(w, p, "walker");
  const Isometry3 T = LaserAt(Vec3(0, 0, 0.3), 0.0);
  std::mt19937_64 rng(3);
  // At t = 2 s the person is at (3, 0): the beam straight ahead (index 480) meets it at 2.75 m.
  const io::ScanRecord exact = RenderScan(w, SecondsToNs(2.0), T, ScanOptions::Exact(), rng);
  EXPECT_NEAR(exact.ranges_m[480], 2.75, 1e-6);
  // At t = 0 it is at (3, -2): straight ahead is free.
  EXPECT_TRUE(std::isinf(RenderScan(w, 0, T, ScanOptions::Exact(), rng).ranges_m[480]));
  // Beyond range_max: no return.
  ScanOptions short_range = ScanOptions::Exact();
  short_range.range_max_m = 2.5;
  EXPECT_TRUE(std::isinf(RenderScan(w, SecondsToNs(2.0), T, short_range, rng).ranges_m[480]));
  // Noise: the default 1 cm sigma, measured over repeated scans of the same beam.
  double sum = 0, sum2 = 0;
  constexpr int kScans = 400;
  for (int k = 0; k < kScans; ++k) {
    const double e = RenderScan(w, SecondsToNs(2.0), T, ScanOptions{}, rng).ranges_m[480] - 2.75;
    sum += e;
    sum2 += e * e;
  }
  const double sigma = std::sqrt(sum2 / kScans - (sum / kScans) * (sum / kScans));
  EXPECT_NEAR(sigma, 0.01, 0.0015);
}

TEST(PaperRig, CamerasYawedOutwardsAndTiltedUp) {
  const io::Rig rig = PaperRobotRig();
  const TransformTree tree = rig.Tree();
  const std::vector<std::pair<std::string, double>> cameras = {{"cam_left", 1.0}, {"cam_right", -1.0}};
  for (const auto& [name, side] : cameras) {
    const io::SensorSpec& s = rig.Sensor(name);
    EXPECT_EQ(s.type, io::StreamType::kDepth);
    ASSERT_TRUE(s.camera.has_value());
    EXPECT_EQ(s.camera->width, 848);
    EXPECT_EQ(s.camera->height, 480);
    EXPECT_NEAR(2 * std::atan(s.camera->width / 2.0 / s.camera->fx), DegToRad(87.0), 1e-12);
    const Isometry3 T = tree.T("base_link", name);
    const Vec3 axis = T.linear().col(2);  // optical z in base_link
    EXPECT_NEAR(std::asin(axis.z()), DegToRad(15.0), 1e-12);
    EXPECT_NEAR(std::atan2(axis.y(), axis.x()), side * DegToRad(40.0), 1e-12);
    EXPECT_NEAR(T.linear().col(0).z(), 0.0, 1e-12);  // no roll: image rows stay level
  }
  const Isometry3 T_laser = tree.T("base_link", "laser");
  EXPECT_NEAR(T_laser.translation().z(), 0.30, 1e-12);
  EXPECT_EQ(rig.Sensor("pose").type, io::StreamType::kPose);
  EXPECT_EQ(rig.Sensor("odom").type, io::StreamType::kOdometry);
  // The rig survives the contract's YAML.
  const io::Rig back = io::ParseRig(io::RigToYaml(rig), "paper rig");
  EXPECT_TRUE(back.Tree().T("cam_left", "cam_right").isApprox(tree.T("cam_left", "cam_right"), 1e-9));
}

}  // namespace
}  // namespace fusion::sim
