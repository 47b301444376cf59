// DistanceField against an independent brute-force reference, and costmap_2d's inflation formula.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "fusion/core/error.hpp"
#include "fusion/costmap/distance_field.hpp"

namespace fusion::costmap {
namespace {

constexpr double kDistanceTolM = 1e-4;  // distanceTransform's precise mask is exact up to float rounding

Grid<CellState> RandomFused(int w, int h, double obstacle_fraction, std::uint64_t seed) {
  GridGeometry g;
  g.width = w;
  g.height = h;
  g.resolution_m = 0.05;
  g.origin_m = {-1.3, 2.2};
  Grid<CellState> f(g, CellState::kFree);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (auto& c : f.cells) {
    const double x = u(rng);
    c = x < obstacle_fraction ? CellState::kOccupied : (x < 2 * obstacle_fraction ? CellState::kUnknown : CellState::kFree);
  }
  return f;
}

double BruteForce(const Grid<CellState>& f, int col, int row, bool unknown_blocks) {
  double best = std::numeric_limits<double>::infinity();
  const GridGeometry& g = f.geometry;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const CellState s = f.at(c, r);
      if (s == CellState::kOccupied || (unknown_blocks && s == CellState::kUnknown))
        best = std::min(best, std::hypot(c - col, r - row) * g.resolution_m);
    }
  return best;
}

TEST(DistanceField, MatchesBruteForceEuclideanDistance) {
  for (bool unknown_blocks : {false, true}) {
    const Grid<CellState> f = RandomFused(61, 47, 0.01, 7);
    DistanceFieldOptions o;
    o.unknown_is_obstacle = unknown_blocks;
    o.max_distance_m = 100.0;
    const DistanceField d = ComputeDistanceField(f, o);
    ASSERT_EQ(d.geometry(), f.geometry);
    double worst = 0.0;
    for (int r = 0; r < 47; ++r)
      for (int c = 0; c < 61; ++c) worst = std::max(worst, std::abs(d.at(c, r) - BruteForce(f, c, r, unknown_blocks)));
    EXPECT_LT(worst, kDistanceTolM) << "unknown_is_obstacle " << unknown_blocks;
  }
}

TEST(DistanceField, WorldLookupsCapAndOutside) {
  GridGeometry g;
  g.width = 100;
  g.height = 80;
  g.resolution_m = 0.05;
  g.origin_m = {-2.0, -2.0};
  Grid<CellState> f(g, CellState::kFree);
  // No obstacle at all: every distance is the cap.
  DistanceFieldOptions o;
  o.max_distance_m = 1.5;
  const DistanceField empty = ComputeDistanceField(f, o);
  for (float v : empty.grid().cells) ASSERT_FLOAT_EQ(v, 1.5f);

  const Eigen::Vector2i obstacle = g.CellOf({0.0, 0.0});
  f.at(obstacle.x(), obstacle.y()) = CellState::kOccupied;
  const DistanceField d = ComputeDistanceField(f, o);
  const Vec2 c0 = g.CellCenter(obstacle.x(), obstacle.y());
  EXPECT_DOUBLE_EQ(d.DistanceAt(c0), 0.0);
  EXPECT_NEAR(d.DistanceAt(c0 + Vec2(0.5, 0.0)), 0.5, kDistanceTolM);
  EXPECT_NEAR(d.DistanceAt(c0 + Vec2(0.3, 0.4)), 0.5, kDistanceTolM);
  EXPECT_NEAR(d.DistanceAt(c0 + Vec2(-1.95, 1.95)), 1.5, kDistanceTolM);  // capped (true 2.76 m)
  EXPECT_DOUBLE_EQ(d.DistanceAt({10.0, 0.0}), 0.0);                       // outside: not safe
  EXPECT_TRUE(d.Collides(c0 + Vec2(0.2, 0.0), 0.25));
  EXPECT_FALSE(d.Collides(c0 + Vec2(0.3, 0.0), 0.25));
  // Interpolation: half way between two cell centres on a line away from the obstacle.
  EXPECT_NEAR(d.InterpolatedDistanceAt(c0 + Vec2(0.525, 0.0)), 0.525, kDistanceTolM);
  EXPECT_NEAR(d.InterpolatedDistanceAt(c0), 0.0, kDistanceTolM);
  EXPECT_THROW(ComputeDistanceField(f, DistanceFieldOptions{false, 0.0}), Error);
}

TEST(DistanceField, InflationFollowsCostmap2dFormula) {
  const Grid<CellState> f = RandomFused(50, 40, 0.01, 3);
  const DistanceField d = ComputeDistanceField(f);
  InflationOptions o;
  const Grid<std::uint8_t> inflated = InflateCosts(d, o);
  int lethal = 0, inscribed = 0, decayed = 0;
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 50; ++c) {
      const double dist = d.at(c, r);
      std::uint8_t expected = 0;
      if (f.at(c, r) == CellState::kOccupied) expected = kInflatedLethal;
      else if (dist <= o.robot_radius_m) expected = kInflatedInscribed;
      else if (dist <= o.inflation_radius_m)
        expected = static_cast<std::uint8_t>(252.0 * std::exp(-o.cost_scaling_factor * (dist - o.robot_radius_m)));
      ASSERT_EQ(inflated.at(c, r), expected) << c << "," << r;
      lethal += expected == kInflatedLethal;
      inscribed += expected == kInflatedInscribed;
      decayed += expected > 0 && expected < kInflatedInscribed;
    }
  EXPECT_GT(lethal, 0);
  EXPECT_GT(inscribed, 0);
  EXPECT_GT(decayed, 0);
}

}  // namespace
}  // namespace fusion::costmap
