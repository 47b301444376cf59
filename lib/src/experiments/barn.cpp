#include "fusion/experiments/barn.hpp"

#include <algorithm>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"

namespace fusion::sim {

std::map<int, std::vector<Vec3>> ReadBarnCylinders(const std::filesystem::path& csv_path) {
  std::istringstream in(io::ReadTextFile(csv_path));
  std::map<int, std::vector<Vec3>> worlds;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    if (line_no == 1) {
      if (line.rfind("world_idx,x_m,y_m,radius_m", 0) != 0)
        throw InputError(csv_path.string() + ":1: expected the header world_idx,x_m,y_m,radius_m,kind");
      continue;
    }
    std::istringstream row(line);
    std::string f[5];
    for (auto& s : f) std::getline(row, s, ',');
    try {
      size_t used = 0;
      const int idx = std::stoi(f[0], &used);
      const Vec3 c(std::stod(f[1]), std::stod(f[2]), std::stod(f[3]));
      if (used != f[0].size() || !(c.z() > 0.0) || (f[4] != "grid" && f[4] != "containment_wall"))
        throw std::invalid_argument("field");
      worlds[idx].push_back(c);
    } catch (const std::exception&) {
      throw InputError(csv_path.string() + ":" + std::to_string(line_no) + ": expected world_idx,x_m,y_m,radius_m (> 0),kind (grid|containment_wall)");
    }
  }
  if (worlds.empty()) throw InputError(csv_path.string() + ": no cylinders");
  return worlds;
}

World BarnWorld(const std::vector<Vec3>& cylinders_xyr, const BarnTask& task, const io::Rig& rig) {
  World world;
  world.rig = rig;
  world.start = task.start;
  world.goal = task.goal;
  for (const Vec3& c : cylinders_xyr) {
    Cylinder cyl;
    cyl.center_xy = c.head<2>();
    cyl.radius_m = c.z();
    cyl.z_min_m = 0.0;
    cyl.z_max_m = task.cylinder_height_m;
    AddCylinder(world, cyl);
  }
  return world;
}

double BarnScore(bool success, double traversal_time_s, double optimal_time_s, double a) {
  FUSION_CHECK(optimal_time_s > 0.0 && a > 0.0, "BarnScore: optimal time and a must be > 0");
  if (!success) return 0.0;
  return optimal_time_s / std::clamp(traversal_time_s, a * optimal_time_s, 8.0 * optimal_time_s);
}

}  // namespace fusion::sim
