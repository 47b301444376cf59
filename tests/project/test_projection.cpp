// The projection against rendered scenes of known geometry (analytic ray casting of boxes, the
// floor and a ceiling): every beam whose obstacle a camera sees is within 1 cm of the planar
// truth, no beam ever reports anything nearer than the truth (floor and ceiling never become
// obstacles), an empty room gives an empty scan, for both cameras' yaw, several tilts, and a
// distorted camera (the precomputed-table path).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <random>

#include "analytic_scene.hpp"
#include "fusion/core/error.hpp"
#include "fusion/project/prefetch.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/project/rig_cameras.hpp"
#include "scalar_reference.hpp"

namespace fusion {
namespace {

constexpr double kBeamTolM = 0.01;      // issue 5: each beam within 1 cm of the truth
constexpr double kVisMarginPx = 3.0;    // a truth point this far inside the image counts as seen
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMinHeightM = 0.05, kMaxHeightM = 1.2;

project::ScanGrid LaserGrid() { return {DegToRad(-120.0), DegToRad(0.25), 961}; }

struct Checked {
  int seen = 0;        // beams with a visible obstacle (asserted within tolerance)
  int empty = 0;       // beams without any obstacle in the band (asserted inf)
  int boxes_seen[8] = {0, 0, 0, 0, 0, 0, 0, 0};
};

// Projects the frames of `cams` (rendered from `scene`) and checks every beam against the truth.
Checked ProjectAndCheck(const test::AnalyticScene& scene, const io::Rig& rig, const std::vector<std::string>& cams,
                        const project::ProjectionOptions& options = {}) {
  const TransformTree tree = rig.Tree();
  const Isometry3 T_base_laser = tree.T("base_link", "laser");
  const project::ScanGrid grid = LaserGrid();
  project::ScanAccumulator acc(grid, options.min_support_px);
  project::ProjectionScratch scratch;
  std::vector<project::DepthCamera> dcs;
  for (const auto& name : cams) {
    dcs.push_back(project::MakeDepthCamera(rig, name, "laser", "test rig"));
    const auto img = test::RenderDepth(scene, dcs.back().camera, tree.T("base_link", name), 0.001);
    const DepthImageView view{img.data(), dcs.back().camera.width, dcs.back().camera.height,
                              dcs.back().camera.width, 0.001};
    project::AccumulateDepthFrame(dcs.back().rays, view, options, &acc, &scratch);
  }
  const std::vector<float> r = acc.Ranges();
  Checked c;
  for (int i = 0; i < grid.count; ++i) {
    const double a = grid.Angle(i);
    int box = -1, box_prev = -1, box_next = -1;
    const double truth = test::PlanarTruth(scene, T_base_laser, a, kMinHeightM, kMaxHeightM, &box);
    test::PlanarTruth(scene, T_base_laser, a - grid.angle_increment_rad, kMinHeightM, kMaxHeightM, &box_prev);
    test::PlanarTruth(scene, T_base_laser, a + grid.angle_increment_rad, kMinHeightM, kMaxHeightM, &box_next);
    SCOPED_TRACE("beam " + std::to_string(i) + " at " + std::to_string(RadToDeg(a)) + " deg");
    // Never nearer than the nearest obstacle of the band anywhere within the beam's width: no
    // floor, no ceiling, no phantom.
    double truth_in_beam = truth;
    for (int s = -5; s <= 5; ++s)
      truth_in_beam = std::min(truth_in_beam, test::PlanarTruth(scene, T_base_laser, a + grid.angle_increment_rad * s / 10.0,
                                                                kMinHeightM, kMaxHeightM));
    if (std::isfinite(r[i])) {
      EXPECT_GT(r[i], truth_in_beam - kBeamTolM);
    }
    if (box < 0) {
      if (box_prev < 0 && box_next < 0) {
        EXPECT_TRUE(std::isinf(r[i])) << "range " << r[i] << " where the band is empty";
        ++c.empty;
      }
      continue;
    }
    if (box_prev != box || box_next != box) continue;  // at an obstacle's edge: parallax, partial cover
    const Vec2 p(truth * std::cos(a), truth * std::sin(a));
    bool visible = false;
    for (size_t k = 0; k < cams.size(); ++k)
      visible = visible || test::VisibleFromCamera(scene, scene.boxes[box], p, T_base_laser, dcs[k].camera,
                                                   tree.T("base_link", cams[k]), kMinHeightM, kMaxHeightM,
                                                   kVisMarginPx);
    if (!visible) continue;
    EXPECT_NEAR(r[i], truth, kBeamTolM) << "box " << box;
    ++c.seen;
    ++c.boxes_seen[box];
  }
  return c;
}

struct RigCase {
  double yaw_deg, tilt_deg;
};

class RoomTest : public ::testing::TestWithParam<RigCase> {};

TEST_P(RoomTest, EveryVisibleBeamWithinOneCentimetreOfTruth) {
  const io::Rig rig = test::PaperRig(GetParam().yaw_deg, GetParam().tilt_deg);
  const auto scene = test::TestRoom();
  const Checked both = ProjectAndCheck(scene, rig, {"cam_left", "cam_right"});
  // Both cameras together cover ~167 deg of the 240 of the grid: most beams must be checked.
  EXPECT_GT(both.seen, 500);
  EXPECT_GT(both.boxes_seen[0], 100);  // front wall
  EXPECT_GT(both.boxes_seen[3], 20);   // table top above the LiDAR plane
  EXPECT_GT(both.boxes_seen[4], 20);   // low box below it
  // Each camera alone: its yaw puts its obstacles on its own side.
  const Checked left = ProjectAndCheck(scene, rig, {"cam_left"});
  const Checked right = ProjectAndCheck(scene, rig, {"cam_right"});
  EXPECT_GT(left.boxes_seen[3], 20);
  EXPECT_EQ(left.boxes_seen[4], 0);
  EXPECT_GT(right.boxes_seen[4], 20);
  EXPECT_EQ(right.boxes_seen[3], 0);
  EXPECT_GT(left.boxes_seen[1], 50);   // left wall
  EXPECT_GT(right.boxes_seen[2], 50);  // right wall
}

INSTANTIATE_TEST_SUITE_P(Rigs, RoomTest,
                         ::testing::Values(RigCase{40.0, 15.0}, RigCase{40.0, 0.0}, RigCase{30.0, 15.0},
                                           RigCase{40.0, -5.0}));

TEST(Projection, FloorAndCeilingAloneGiveAnEmptyScan) {
  test::AnalyticScene scene;
  scene.floor = true;
  scene.ceiling_z_m = 2.0;
  const io::Rig rig = test::PaperRig(40.0, 15.0);
  const Checked c = ProjectAndCheck(scene, rig, {"cam_left", "cam_right"});
  EXPECT_EQ(c.empty, 961);
  // ... while the band's limits are what keeps them out: a band reaching the ceiling sees it.
  project::ProjectionOptions wide;
  wide.max_height_m = 2.5;
  const auto dc = project::MakeDepthCamera(rig, "cam_left", "laser", "test rig");
  const auto img = test::RenderDepth(scene, dc.camera, rig.Tree().T("base_link", "cam_left"), 0.001);
  const DepthImageView view{img.data(), dc.camera.width, dc.camera.height, dc.camera.width, 0.001};
  const auto res = project::ProjectDepthFrame(dc.rays, view, LaserGrid(), wide);
  ASSERT_TRUE(res.ok);
  EXPECT_GT(res.beams_with_return, 200);
}

TEST(Projection, DistortedCameraUsesPerPixelRays) {
  io::Rig rig = test::PaperRig(40.0, 15.0);
  for (const char* name : {"cam_left", "cam_right"}) {
    CameraModel& cam = *rig.sensors[name].camera;
    cam.distortion = DistortionModel::kRadTan;
    cam.coeffs = {-0.05, 0.01, 0.001, -0.0005, 0.0};
  }
  const auto dc = project::MakeDepthCamera(rig, "cam_left", "laser", "test rig");
  EXPECT_FALSE(dc.rays.affine());
  const Checked c = ProjectAndCheck(test::TestRoom(), rig, {"cam_left", "cam_right"});
  EXPECT_GT(c.seen, 500);
}

TEST(Projection, FlyingPixelsAndSpeckleAreFiltered) {
  const io::Rig rig = test::PaperRig(40.0, 15.0);
  const auto scene = test::TestRoom();
  const TransformTree tree = rig.Tree();
  const Isometry3 T_base_laser = tree.T("base_link", "laser");
  const auto dc = project::MakeDepthCamera(rig, "cam_left", "laser", "test rig");
  auto img = test::RenderDepth(scene, dc.camera, tree.T("base_link", "cam_left"), 0.001);
  const int w = dc.camera.width, h = dc.camera.height;
  // D435 artefacts: at every horizontal depth edge of more than 0.3 m, the pixel on the far side
  // takes the average of both (a flying pixel); plus isolated speckle at 0.5 m on 0.2% of pixels.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto noisy = img;
  int flying = 0;
  for (int v = 0; v < h; ++v)
    for (int u = 1; u + 1 < w; ++u) {
      const size_t i = static_cast<size_t>(v) * w + u;
      const int a = img[i - 1], b = img[i];
      if (a > 0 && b > 0 && std::abs(a - b) > 300) {
        noisy[b > a ? i : i - 1] = static_cast<std::uint16_t>((a + b) / 2);
        ++flying;
      }
      if (uni(rng) < 0.002) noisy[i] = 500;
    }
  ASSERT_GT(flying, 50);
  const DepthImageView view{noisy.data(), w, h, w, 0.001};
  const project::ScanGrid grid = LaserGrid();
  const auto filtered = project::ProjectDepthFrame(dc.rays, view, grid, project::ProjectionOptions{});
  project::ProjectionOptions off;
  off.min_support_px = 1;
  off.edge_jump_ratio = 0.0;
  const auto raw = project::ProjectDepthFrame(dc.rays, view, grid, off);
  EXPECT_GT(filtered.stats.rejected_edge, flying / 2);
  int wrong_filtered = 0, wrong_raw = 0;
  for (int i = 0; i < grid.count; ++i) {
    double truth = kInf;
    for (int s = -5; s <= 5; ++s)
      truth = std::min(truth, test::PlanarTruth(scene, T_base_laser, grid.Angle(i) + grid.angle_increment_rad * s / 10.0,
                                                kMinHeightM, kMaxHeightM));
    if (std::isfinite(filtered.ranges_m[i]) && filtered.ranges_m[i] < truth - kBeamTolM) ++wrong_filtered;
    if (std::isfinite(raw.ranges_m[i]) && raw.ranges_m[i] < truth - kBeamTolM) ++wrong_raw;
  }
  EXPECT_EQ(wrong_filtered, 0);
  EXPECT_GT(wrong_raw, 50);  // without the filters, speckle makes phantom obstacles
}

// fusion-project projects each camera frame once and merges it into every scan that uses it:
// the merge must give exactly (bit for bit) what accumulating both frames into one accumulator gives.
TEST(Projection, MergingPerFrameAccumulatorsEqualsAccumulatingTogether) {
  const io::Rig rig = test::PaperRig(40.0, 15.0, 212, 120);
  const TransformTree tree = rig.Tree();
  for (int support : {1, 3, 7}) {
    project::ProjectionOptions options;
    options.min_support_px = support;
    project::ScanAccumulator together(LaserGrid(), support), merged(LaserGrid(), support);
    project::ProjectionScratch scratch;
    int beams = 0;
    for (const char* name : {"cam_left", "cam_right", "cam_left"}) {  // a frame used twice as well
      const project::DepthCamera cam = project::MakeDepthCamera(rig, name, "laser", "test rig");
      const auto img = test::RenderDepth(test::TestRoom(), cam.camera, tree.T("base_link", name), 0.001);
      const DepthImageView view{img.data(), cam.camera.width, cam.camera.height, cam.camera.width, 0.001};
      project::AccumulateDepthFrame(cam.rays, view, options, &together, &scratch);
      project::ScanAccumulator one(LaserGrid(), support);
      project::AccumulateDepthFrame(cam.rays, view, options, &one, &scratch);
      merged.Merge(one);
    }
    const std::vector<float> a = together.Ranges(), b = merged.Ranges();
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i], b[i]) << "beam " << i << " support " << support;
      beams += std::isfinite(a[i]);
    }
    EXPECT_GT(beams, 100) << "the frames must hit something for the test to mean anything";
  }
  project::ScanAccumulator other({0.0, 0.01, 10}, 1), mine(LaserGrid(), 1);
  EXPECT_THROW(mine.Merge(other), InternalError);
}

// The kernels (portable, AVX2, AVX-512: each that this CPU has) against a plain scalar
// implementation of the contract, bit for bit (beams, counts, points): noisy frames (speckle at
// random ranges: many insertions into the k nearest), a width that is not a multiple of 8 or 16
// (the vectors' last, partial one), a distorted camera (rays from the per-pixel table), a stride
// wider than the image, both cameras into one accumulator, a grid that cuts the field of view
// and one that goes round through +-180 deg to the cameras' right, the filters on and off,
// several supports.
TEST(Projection, KernelsAgreeBitForBitWithAScalarReference) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> noise(-30, 30), speckle(200, 6000);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto add_noise = [&](std::vector<std::uint16_t>* img) {
    for (auto& d : *img) {
      if (d > 0) d = static_cast<std::uint16_t>(std::max(1, d + noise(rng)));
      if (uni(rng) < 0.01) d = static_cast<std::uint16_t>(speckle(rng));
    }
  };
  struct Case {
    int width, height;
    bool distorted;
    int stride_extra;
  };
  for (const Case& c : {Case{848, 480, false, 0}, Case{212, 120, false, 5}, Case{212, 120, true, 0}}) {
    SCOPED_TRACE(std::to_string(c.width) + "x" + std::to_string(c.height) +
                 (c.distorted ? " distorted" : ""));
    const io::Rig rig = test::PaperRig(40.0, 15.0, c.width, c.height);
    const TransformTree tree = rig.Tree();
    std::vector<project::DepthCamera> cams;
    std::vector<project::CameraRays> rays;
    std::vector<std::vector<std::uint16_t>> images;
    for (const char* name : {"cam_left", "cam_right"}) {
      cams.push_back(project::MakeDepthCamera(rig, name, "laser", "test rig"));
      CameraModel camera = cams.back().camera;
      if (c.distorted) {
        camera.distortion = DistortionModel::kRadTan;
        camera.coeffs = {-0.05, 0.01, 0.001, -0.0005, 0.0};
      }
      rays.emplace_back(camera, cams.back().rays.T_laser_cam(), tree.T("base_link", "laser"));
      const auto img = test::RenderDepth(test::TestRoom(), camera, tree.T("base_link", name), 0.001);
      images.emplace_back();
      for (int v = 0; v < c.height; ++v) {  // rows of width + stride_extra pixels
        images.back().insert(images.back().end(), img.begin() + v * c.width, img.begin() + (v + 1) * c.width);
        images.back().insert(images.back().end(), c.stride_extra, std::uint16_t{1234});
      }
      add_noise(&images.back());
    }
    std::vector<test::ReferenceFrame> frames;
    for (size_t i = 0; i < images.size(); ++i)
      frames.push_back({&rays[i], {images[i].data(), c.width, c.height, c.width + c.stride_extra, 0.001}});
    const project::ScanGrid cut{DegToRad(20.0), DegToRad(0.25), 161};   // 20-60 deg: half the left camera
    const project::ScanGrid wraps{DegToRad(30.0), DegToRad(0.5), 700};  // 30 deg round to 20 deg
    for (const auto& grid : {LaserGrid(), cut, wraps}) {
      for (int support : {1, 3, 7}) {
        for (double ratio : {0.0, 0.1}) {
          SCOPED_TRACE("grid from " + std::to_string(RadToDeg(grid.angle_min_rad)) + " deg, support " +
                       std::to_string(support) + ", edge ratio " + std::to_string(ratio));
          project::ProjectionOptions options;
          options.min_support_px = support;
          options.edge_jump_ratio = ratio;
          const test::ReferenceScan ref = test::ExpectEveryKernelMatchesReference(frames, grid, options);
          EXPECT_GT(ref.stats.accepted, c.width * c.height / 20) << "the frames must hit something";
          EXPECT_GT(std::count_if(ref.ranges_m.begin(), ref.ranges_m.end(),
                                  [](float r) { return std::isfinite(r); }),
                    grid == cut ? 20 : 100);
          if (grid == cut) {
            EXPECT_GT(ref.stats.outside_grid, c.width * c.height / 20);
          }
        }
      }
    }
  }
}

TEST(Projection, GridBeamOfFollowsRosConvention) {
  const project::ScanGrid g{DegToRad(-120.0), DegToRad(0.25), 961};
  EXPECT_EQ(g.BeamOf(DegToRad(-120.0)), 0);
  EXPECT_EQ(g.BeamOf(DegToRad(-120.0 + 0.124)), 0);
  EXPECT_EQ(g.BeamOf(DegToRad(-120.0 + 0.126)), 1);
  EXPECT_EQ(g.BeamOf(0.0), 480);
  EXPECT_EQ(g.BeamOf(DegToRad(120.0)), 960);
  EXPECT_EQ(g.BeamOf(DegToRad(121.0)), -1);
  EXPECT_EQ(g.BeamOf(DegToRad(180.0)), -1);
  const project::ScanGrid full{-kPi, DegToRad(1.0), 360};
  EXPECT_EQ(full.BeamOf(kPi - 1e-9), 0);  // wraps: +180 deg is -180 deg
  EXPECT_EQ(full.BeamOf(DegToRad(179.0)), 359);
  EXPECT_THROW((project::ScanGrid{0.0, 0.0, 10}.Validate()), Error);
  EXPECT_THROW((project::ScanGrid{0.0, 0.1, 0}.Validate()), Error);
}

TEST(Projection, FastAtan2IsAccurateEverywhere) {
  double worst = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double a = -kPi + 2.0 * kPi * (i + 0.5) / 100000.0;
    for (double r : {0.01, 1.0, 100.0}) {
      const float x = static_cast<float>(r * std::cos(a)), y = static_cast<float>(r * std::sin(a));
      worst = std::max(worst, std::abs(WrapAngle(project::FastAtan2(y, x) - std::atan2(double{y}, double{x}))));
    }
  }
  EXPECT_LT(worst, 5e-7);
}

TEST(Projection, OptionsValidateNameTheRule) {
  project::ProjectionOptions o;
  o.min_height_m = 1.0;
  o.max_height_m = 0.5;
  try {
    o.Validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("min_height_m"), std::string::npos);
  }
  o = {};
  o.min_support_px = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.range_min_m = 7.0;
  EXPECT_THROW(o.Validate(), Error);
}

// OrderedPrefetch (fusion-project's decode-ahead): results in the consumer's order whatever the
// threads do, never more than `window` jobs started beyond the highest one asked for, and a job's
// exception reaches the consumer when it asks for that job, not before.
TEST(OrderedPrefetch, InOrderBoundedAndErrorsWhereAsked) {
  constexpr std::size_t kJobs = 40, kWindow = 3;
  std::atomic<std::size_t> started{0}, highest_asked{0}, overrun{0};
  project::OrderedPrefetch<std::size_t> jobs(kJobs, kWindow, 2, [&](std::size_t j, std::size_t thread) {
    ++started;
    if (j >= highest_asked.load() + kWindow + 1) ++overrun;
    EXPECT_LT(thread, 2u);
    if (j == 25) throw InputError("frame 25 is broken");
    return j * j;
  });
  for (std::size_t j = 0; j < 25; ++j) {
    highest_asked = j;
    EXPECT_EQ(jobs.Get(j), j * j);
    jobs.Release(j);
  }
  EXPECT_EQ(overrun.load(), 0u);
  EXPECT_LE(started.load(), 25 + kWindow);  // job 24 asked: at most jobs 0..27 started
  highest_asked = 25;
  try {
    jobs.Get(25);
    ADD_FAILURE() << "job 25's error did not reach the consumer";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 25"), std::string::npos);
  }
  highest_asked = 26;
  EXPECT_EQ(jobs.Get(26), 26u * 26u);  // the others are unaffected
}

}  // namespace
}  // namespace fusion
