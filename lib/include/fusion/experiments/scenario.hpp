#pragma once
// Scenarios: a world plus what varies with the seed (obstacle placement, the people's timing) and
// the run's settings (timeout, robot size, what the robot knows in advance). The paper's
// experiments (datasets/worlds/paper_*.yaml) are scenarios.
//
// File format (YAML, read strictly: an unknown key is an Error naming the file and key):
//
//   scenario: paper_corridor_10m      # name (required: it marks the file as a scenario)
//   description: "..."                # optional, free text
//   timeout_s: 60                     # optional (default 100), seconds
//   robot: {radius: 0.25, height: 1.0}   # optional, metres
//   static_map: walls                 # none | walls | all: what the robot's static layer holds
//   world: { ... }                    # a world (the sim's world format: rig, start, goal, walls,
//                                     #   boxes, cylinders, polygons, chairs, tables, people, ...)
//   random:                           # entries added to the world's lists, perturbed per seed
//     chairs: [{pose: [x, y, yaw_deg], jitter: [dx, dy, dyaw_deg], ...chair keys}]
//     tables: [{pose: [...], jitter: [dx, dy, dyaw_deg], ...table keys}]
//     boxes:  [{center: [x, y], jitter: [dx, dy, dyaw_deg], ...box keys}]
//     cylinders: [{center: [x, y], jitter: [dx, dy], ...cylinder keys}]
//     people: [{waypoints: [...], jitter: [dx, dy], start_time: [lo, hi], speed: [lo, hi],
//               set_off_within: [lo, hi], ...}]
//
// Jitter values are half-widths of uniform draws (each entry's pose or centre moves by
// U(-dx, dx), U(-dy, dy), its yaw by U(-dyaw, dyaw)); a person's waypoints all move by the same
// draw, and `start_time` / `speed` / `set_off_within` given as [lo, hi] are drawn uniformly (a
// single number is kept). `set_off_within` (metres, sim::Person::set_off_within_m): the person
// waits until the robot comes that close, then walks their way whatever the robot does.
// Draws happen in file order from one generator seeded by the seed, so a (file, seed) pair is
// one world. A plain world file (no `scenario` key) is a scenario without random entries whose
// static map holds its walls.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "fusion/sim/world.hpp"

namespace fusion::sim {

/// What the robot's static layer is made of.
enum class StaticMapPolicy {
  kNone,   ///< no prior map: every obstacle must be sensed
  kWalls,  ///< the walls (a building map): furniture and people must be sensed
  kAll,    ///< every static obstacle of the world (a map made with the furniture in place)
};
/// "none" | "walls" | "all"; InputError naming `where` otherwise.
StaticMapPolicy ParseStaticMapPolicy(const std::string& text, const std::string& where);
std::string ToString(StaticMapPolicy policy);

struct Scenario {
  std::string name;                  ///< the scenario key, or the world file's stem
  std::string description;
  World world;                       ///< the world of this seed
  double timeout_s = 100.0;          ///< seconds
  std::optional<double> robot_radius_m;  ///< when the file sets it, metres
  std::optional<double> robot_height_m;  ///< when the file sets it, metres
  StaticMapPolicy static_map = StaticMapPolicy::kWalls;
  std::uint64_t seed = 0;
  bool randomized = false;           ///< the file has random entries (the seed changes the world)
};

/// Reads a scenario (or a plain world file) for one seed. Errors (kInvalidInput) name the file and key.
Scenario LoadScenario(const std::filesystem::path& path, std::uint64_t seed);
/// The same from text; `origin` names it in messages, `base_dir` resolves relative paths.
Scenario ParseScenario(const std::string& yaml_text, const std::string& origin, const std::filesystem::path& base_dir,
                       std::uint64_t seed);

}  // namespace fusion::sim
