// The projection on depth frames rendered by the sim module (fusion::sim::RenderDepth, exact
// ray casting, and its D400 noise model) from the sim's paper robot (sim::PaperRobotRig: cameras
// yawed +-40 deg, tilted 15 deg up, 0.2 m high; laser at 0.3 m): a wall, a floating table top
// above the LiDAR plane, a low box below it, the floor and a ceiling. Truth from the same
// geometry in closed form (analytic_scene: PlanarTruth, VisibleFromCamera).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "analytic_scene.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/project/rig_cameras.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion {
namespace {

constexpr double kBeamTolM = 0.01;          // issue 5: each beam within 1 cm of the truth
// Noisy frames: the nearest-of-k estimate of a noisy surface lies up to ~3 sigma_z before it
// (sigma_z = 0.08 px * z^2 / (fx * 50 mm), the sim's D400 model); allow 4 sigma, at least 5 cm.
constexpr double kNoisySigmas = 4.0;
constexpr double kNoisyMinTolM = 0.05;
double NoisyTolM(double range_m) { return std::max(kNoisyMinTolM, kNoisySigmas * 0.08 * range_m * range_m / (446.8 * 0.05)); }
constexpr double kMinHeightM = 0.05, kMaxHeightM = 1.2;

// The boxes of the test room, as sim primitives, plus the same geometry for the truth.
struct SimRoom {
  sim::World world;
  test::AnalyticScene scene = test::TestRoom();
  SimRoom() {
    world.floor = scene.floor;
    world.ceiling_z_m = scene.ceiling_z_m;
    for (const auto& b : scene.boxes) {
      sim::Box box;
      box.center_xy = 0.5 * (b.min_m + b.max_m).head<2>();
      box.size_xy = (b.max_m - b.min_m).head<2>();
      box.z_min_m = b.min_m.z();
      box.z_max_m = b.max_m.z();
      sim::AddBox(world, box);
    }
    world.rig = sim::PaperRobotRig();
  }
};

struct Result {
  std::vector<float> ranges;
  int seen_table = 0, seen_box = 0, seen = 0, off = 0, phantom = 0;
};

Result ProjectRoom(const SimRoom& room, const sim::DepthNoiseOptions& noise, bool noisy) {
  const io::Rig& rig = room.world.rig;
  const TransformTree tree = rig.Tree();
  const Isometry3 T_base_laser = tree.T("base_link", "laser");
  const project::ScanGrid grid{DegToRad(-120.0), DegToRad(0.25), 961};
  const project::ProjectionOptions options;
  project::ScanAccumulator acc(grid, options.min_support_px);
  project::ProjectionScratch scratch;
  std::mt19937_64 rng(42);
  std::vector<project::DepthCamera> cams;
  for (const char* name : {"cam_left", "cam_right"}) {
    cams.push_back(project::MakeDepthCamera(rig, name, "laser", "sim rig"));
    const sim::DepthImage img = sim::RenderDepth(room.world, 0, cams.back().camera, tree.T("base_link", name),
                                                 cams.back().depth_scale, noise, rng);
    project::AccumulateDepthFrame(cams.back().rays, img.view(), options, &acc, &scratch);
  }
  Result res;
  res.ranges = acc.Ranges();
  for (int i = 0; i < grid.count; ++i) {
    const double a = grid.Angle(i);
    double truth_in_beam = INFINITY;
    for (int s = -5; s <= 5; ++s)
      truth_in_beam = std::min(truth_in_beam, test::PlanarTruth(room.scene, T_base_laser,
                                                                a + grid.angle_increment_rad * s / 10.0,
                                                                kMinHeightM, kMaxHeightM));
    const float r = res.ranges[i];
    const double tol_m = noisy ? NoisyTolM(truth_in_beam) : kBeamTolM;
    if (std::isfinite(r) && r < truth_in_beam - tol_m) ++res.phantom;  // floor, ceiling, speckle
    int box = -1, prev = -1, next = -1;
    const double truth = test::PlanarTruth(room.scene, T_base_laser, a, kMinHeightM, kMaxHeightM, &box);
    test::PlanarTruth(room.scene, T_base_laser, a - grid.angle_increment_rad, kMinHeightM, kMaxHeightM, &prev);
    test::PlanarTruth(room.scene, T_base_laser, a + grid.angle_increment_rad, kMinHeightM, kMaxHeightM, &next);
    if (box < 0 || prev != box || next != box) continue;
    bool visible = false;
    const Vec2 p(truth * std::cos(a), truth * std::sin(a));
    for (size_t k = 0; k < cams.size(); ++k)
      visible = visible || test::VisibleFromCamera(room.scene, room.scene.boxes[box], p, T_base_laser,
                                                   cams[k].camera, tree.T("base_link", cams[k].name), kMinHeightM,
                                                   kMaxHeightM, 3.0);
    if (!visible) continue;
    ++res.seen;
    if (std::abs(r - truth) < (noisy ? NoisyTolM(truth) : kBeamTolM)) {
      res.seen_table += box == 3;
      res.seen_box += box == 4;
    } else {
      ++res.off;
    }
  }
  return res;
}

TEST(SimRender, ExactFramesEveryBeamWithinOneCentimetre) {
  const SimRoom room;
  const Result r = ProjectRoom(room, sim::DepthNoiseOptions::Exact(), false);
  EXPECT_EQ(r.off, 0);
  EXPECT_EQ(r.phantom, 0);
  EXPECT_GT(r.seen, 500);
  EXPECT_GT(r.seen_table, 20);  // the table top above the LiDAR plane
  EXPECT_GT(r.seen_box, 20);    // the low box below it
}

TEST(SimRender, NoisyFramesHaveNoFloorOrCeilingBeams) {
  // The D400 noise model (sigma_z 0.36 % at 1 m, 2.2 cm at 2.5 m), random and grazing dropout:
  // the speckle and flying-pixel filters keep floor, ceiling and speckle out; the nearest-of-k
  // estimate of a noisy surface stays within NoisyTolM of it.
  const SimRoom room;
  const Result r = ProjectRoom(room, sim::DepthNoiseOptions{}, true);
  EXPECT_EQ(r.phantom, 0);
  EXPECT_LT(r.off, 0.05 * r.seen);
  EXPECT_GT(r.seen, 500);
  EXPECT_GT(r.seen_table, 15);
  EXPECT_GT(r.seen_box, 15);
}

}  // namespace
}  // namespace fusion
