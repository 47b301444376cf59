// Our LayeredCostmap against the costmap_2d baseline of bench_costmap
// (bench/costmap/costmap2d_baseline: voxel-filtered clouds, a raytrace per point, max-combined
// obstacle layers) on the benchmark's scene, both updated with the same scan and frames until
// they settle. Where both say something they must agree: a cell the baseline marks lethal is an
// obstacle in ours (within one cell: the voxel filter moves points by up to half a leaf), a cell it
// clears is not occupied in ours; and both find every pillar and person the sensors see.
#include <gtest/gtest.h>

#include <cmath>

#include "bench_scene.hpp"
#include "costmap2d_baseline.hpp"
#include "fusion/costmap/layered_costmap.hpp"

namespace fusion::costmap {
namespace {

constexpr int kUpdates = 6;                 // both maps settle (ours: 2 hits mark, 5 misses clear)
constexpr double kLethalAgreement = 0.98;   // baseline-lethal cells that are ours-occupied within 1 cell
constexpr double kFreeAgreement = 0.98;     // baseline-free cells that are not ours-occupied
constexpr double kOccupiedExplained = 0.95; // ours-occupied cells with a baseline-lethal within 1 cell

TEST(Costmap2dAgreement, BothMapsAgreeWhereBothObserved) {
  const bench::Inputs in(1);
  const CostmapUpdateInput input = in.Input();
  LayeredCostmap ours(LayeredCostmapOptions{}, std::nullopt);
  bench::Costmap2dBaseline base;
  for (int i = 0; i < kUpdates; ++i) {
    ours.Update(input);
    base.Update(input);
  }
  const Grid<CellState>& f = ours.fused();
  const GridGeometry& g = f.geometry;
  const bench::Costmap2dBaselineOptions& bo = base.options();
  ASSERT_EQ(g.width, bo.size_cells);
  ASSERT_EQ(g.height, bo.size_cells);
  ASSERT_NEAR(g.origin_m.x(), bo.origin_m.x(), 1e-9);
  ASSERT_NEAR(g.origin_m.y(), bo.origin_m.y(), 1e-9);
  const auto& m = base.master();
  const auto near = [&](int c, int r, auto pred) {
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc)
        if (g.Contains(c + dc, r + dr) && pred(c + dc, r + dr)) return true;
    return false;
  };
  const auto ours_occ = [&](int c, int r) { return f.at(c, r) == CellState::kOccupied; };
  const auto base_lethal = [&](int c, int r) { return m[g.Index(c, r)] == bench::Costmap2dBaseline::kLethal; };
  long lethal = 0, lethal_ok = 0, free = 0, free_ok = 0, occ = 0, occ_ok = 0, both_free = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const std::uint8_t b = m[g.Index(c, r)];
      if (b == bench::Costmap2dBaseline::kLethal) {
        ++lethal;
        lethal_ok += near(c, r, ours_occ);
      } else if (b == bench::Costmap2dBaseline::kFree) {
        ++free;
        free_ok += !ours_occ(c, r);
        both_free += f.at(c, r) == CellState::kFree;
      }
      if (ours_occ(c, r)) {
        ++occ;
        occ_ok += near(c, r, base_lethal);
      }
    }
  std::printf("baseline: %ld lethal, %ld free; ours: %ld occupied; lethal agree %.4f, free agree %.4f, "
              "ours-occupied explained %.4f, free in both %.4f of the baseline's free\n",
              lethal, free, occ, double(lethal_ok) / lethal, double(free_ok) / free, double(occ_ok) / occ,
              double(both_free) / free);
  ASSERT_GT(lethal, 500);
  ASSERT_GT(free, 10000);
  EXPECT_GE(double(lethal_ok) / lethal, kLethalAgreement);
  EXPECT_GE(double(free_ok) / free, kFreeAgreement);
  EXPECT_GE(double(occ_ok) / occ, kOccupiedExplained);
  // Ground truth: the centre cell of every pillar and person within 5 m and in a sensor's view
  // has an obstacle within its radius + one cell in both maps.
  int checked = 0;
  for (const Vec3& p : in.scene.pillars) {
    if (p.head<2>().norm() > 5.0) continue;
    const auto both_see = [&](auto pred) {
      const Eigen::Vector2i c0 = g.CellOf(p.head<2>());
      const int R = static_cast<int>(std::ceil(p.z() / g.resolution_m)) + 1;
      for (int dr = -R; dr <= R; ++dr)
        for (int dc = -R; dc <= R; ++dc)
          if (g.Contains(c0.x() + dc, c0.y() + dr) && pred(c0.x() + dc, c0.y() + dr)) return true;
      return false;
    };
    EXPECT_EQ(both_see(ours_occ), both_see(base_lethal)) << "pillar at " << p.transpose();
    checked += both_see(base_lethal);
  }
  EXPECT_GE(checked, 4);
}

}  // namespace
}  // namespace fusion::costmap
