#include "fusion/plan/grid_view.hpp"

#include <opencv2/imgproc.hpp>

#include "fusion/core/error.hpp"

namespace fusion::plan {

void GridView::Validate() const {
  FUSION_CHECK(width > 0 && height > 0, "GridView: width and height must be > 0");
  FUSION_CHECK(resolution_m > 0.0 && std::isfinite(resolution_m), "GridView: resolution_m must be > 0");
  FUSION_CHECK(distance_m != nullptr, "GridView: distance_m must point to width*height floats");
  FUSION_CHECK(origin_m.allFinite(), "GridView: origin_m must be finite");
}

GridView PlanningGrid::View() const {
  FUSION_CHECK(obstacle.size() == static_cast<size_t>(width) * static_cast<size_t>(height) &&
                   distance_m.size() == obstacle.size(),
               "PlanningGrid: buffers must hold width*height cells (call UpdateDistance)");
  GridView v;
  v.width = width;
  v.height = height;
  v.resolution_m = resolution_m;
  v.origin_m = origin_m;
  v.distance_m = distance_m.data();
  return v;
}

void PlanningGrid::AddBox(const Vec2& lo_m, const Vec2& hi_m) {
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const Vec2 c(origin_m.x() + (col + 0.5) * resolution_m, origin_m.y() + (row + 0.5) * resolution_m);
      if (c.x() >= lo_m.x() && c.x() <= hi_m.x() && c.y() >= lo_m.y() && c.y() <= hi_m.y()) {
        obstacle[static_cast<size_t>(row) * width + col] = 1;
      }
    }
  }
}

void PlanningGrid::AddDisc(const Vec2& centre_m, double radius_m) {
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const Vec2 c(origin_m.x() + (col + 0.5) * resolution_m, origin_m.y() + (row + 0.5) * resolution_m);
      if ((c - centre_m).norm() <= radius_m) obstacle[static_cast<size_t>(row) * width + col] = 1;
    }
  }
}

void PlanningGrid::UpdateDistance() {
  FUSION_CHECK(width > 0 && height > 0 && obstacle.size() == static_cast<size_t>(width) * height,
               "PlanningGrid: obstacle must hold width*height cells");
  // distanceTransform measures, for every non-zero pixel, the distance to the nearest zero pixel:
  // free cells are non-zero, obstacle cells zero. Row order does not matter to it.
  cv::Mat free_mask(height, width, CV_8UC1);
  bool any_obstacle = false;
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const bool occ = obstacle[static_cast<size_t>(row) * width + col] != 0;
      any_obstacle = any_obstacle || occ;
      free_mask.at<std::uint8_t>(row, col) = occ ? 0 : 255;
    }
  }
  distance_m.assign(obstacle.size(), 0.0f);
  if (!any_obstacle) {
    // No obstacle at all: every cell is as far as the grid is large.
    const float far_m = static_cast<float>((width + height) * resolution_m);
    distance_m.assign(obstacle.size(), far_m);
    return;
  }
  cv::Mat dist_px;
  cv::distanceTransform(free_mask, dist_px, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  for (int row = 0; row < height; ++row) {
    const float* src = dist_px.ptr<float>(row);
    for (int col = 0; col < width; ++col) {
      distance_m[static_cast<size_t>(row) * width + col] = src[col] * static_cast<float>(resolution_m);
    }
  }
}

PlanningGrid MakeEmptyGrid(double width_m, double height_m, double resolution_m, const Vec2& origin_m) {
  FUSION_CHECK(width_m > 0 && height_m > 0 && resolution_m > 0, "MakeEmptyGrid: sizes must be > 0");
  PlanningGrid g;
  g.width = static_cast<int>(std::lround(width_m / resolution_m));
  g.height = static_cast<int>(std::lround(height_m / resolution_m));
  g.resolution_m = resolution_m;
  g.origin_m = origin_m;
  g.obstacle.assign(static_cast<size_t>(g.width) * g.height, 0);
  g.UpdateDistance();
  return g;
}

}  // namespace fusion::plan
