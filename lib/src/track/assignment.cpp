#include "track/assignment.hpp"

#include <algorithm>
#include <limits>

#include "fusion/core/error.hpp"

namespace fusion::track::internal {

std::vector<int> MinCostAssignment(const std::vector<double>& cost, int rows, int cols, double forbidden) {
  FUSION_CHECK(rows >= 0 && cols >= 0 && cost.size() == static_cast<size_t>(rows) * static_cast<size_t>(cols),
               "cost matrix size");
  std::vector<int> result(static_cast<size_t>(rows), -1);
  if (rows == 0 || cols == 0) return result;
  // Square it: forbidden entries and dummy rows/columns cost `big` (more than any sum of allowed
  // costs), so the optimum uses as few of them as possible and, among those, the least allowed cost.
  const int n = std::max(rows, cols);
  double allowed_sum = 0.0;
  for (double c : cost)
    if (c < forbidden) allowed_sum += std::abs(c);
  const double big = 2.0 * allowed_sum + 1.0;
  const auto at = [&](int r, int c) {
    if (r >= rows || c >= cols) return big;
    const double v = cost[static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(c)];
    return v >= forbidden ? big : v;
  };
  // e-maxx's Hungarian with potentials u (rows), v (columns); 1-based, p[j] = row of column j.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(static_cast<size_t>(n) + 1, 0.0), v(static_cast<size_t>(n) + 1, 0.0);
  std::vector<int> p(static_cast<size_t>(n) + 1, 0), way(static_cast<size_t>(n) + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(static_cast<size_t>(n) + 1, inf);
    std::vector<char> used(static_cast<size_t>(n) + 1, 0);
    do {
      used[static_cast<size_t>(j0)] = 1;
      const int i0 = p[static_cast<size_t>(j0)];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        if (used[static_cast<size_t>(j)]) continue;
        const double cur = at(i0 - 1, j - 1) - u[static_cast<size_t>(i0)] - v[static_cast<size_t>(j)];
        if (cur < minv[static_cast<size_t>(j)]) {
          minv[static_cast<size_t>(j)] = cur;
          way[static_cast<size_t>(j)] = j0;
        }
        if (minv[static_cast<size_t>(j)] < delta) {
          delta = minv[static_cast<size_t>(j)];
          j1 = j;
        }
      }
      for (int j = 0; j <= n; ++j) {
        if (used[static_cast<size_t>(j)]) {
          u[static_cast<size_t>(p[static_cast<size_t>(j)])] += delta;
          v[static_cast<size_t>(j)] -= delta;
        } else {
          minv[static_cast<size_t>(j)] -= delta;
        }
      }
      j0 = j1;
    } while (p[static_cast<size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<size_t>(j0)];
      p[static_cast<size_t>(j0)] = p[static_cast<size_t>(j1)];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= n; ++j) {
    const int r = p[static_cast<size_t>(j)] - 1, c = j - 1;
    if (r < rows && c < cols && cost[static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(c)] < forbidden)
      result[static_cast<size_t>(r)] = c;
  }
  return result;
}

}  // namespace fusion::track::internal
