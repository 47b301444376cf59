#pragma once
// The minimum-cost one-to-one assignment of rows to columns (Hungarian method, Kuhn-Munkres with
// potentials, O(n^2 m) for n <= m). Private to the track module.
#include <vector>

namespace fusion::track::internal {

/// cost: rows x cols, row-major; entries >= `forbidden` may not be chosen. Returns per row the
/// assigned column or -1 (a row left unassigned, or whose only choices were forbidden). The
/// total cost of the pairs returned is minimal among assignments that avoid forbidden entries
/// and assign as many rows as possible.
std::vector<int> MinCostAssignment(const std::vector<double>& cost, int rows, int cols, double forbidden);

}  // namespace fusion::track::internal
