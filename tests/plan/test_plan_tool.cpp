// fusion-plan end to end: a synthetic log (a robot driving down a corridor towards a box, a 2D
// LiDAR ray-cast against the walls, SLAM poses, a logged cmd_vel) replayed open-loop.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "fusion/core/types.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/streams.hpp"

namespace fs = std::filesystem;

namespace fusion {
namespace {

const fs::path kTool = fs::path(FUSION_BINARY_DIR) / "bin" / "fusion-plan";
constexpr TimeNs kMs = 1000000;

struct Box {
  Vec2 lo, hi;
};

// Range of the ray from p along angle a to the nearest box (slab method), or inf.
double RayCast(const std::vector<Box>& boxes, const Vec2& p, double a) {
  const Vec2 d(std::cos(a), std::sin(a));
  double best = INFINITY;
  for (const Box& b : boxes) {
    double t0 = 0.0, t1 = INFINITY;
    for (int k = 0; k < 2; ++k) {
      if (std::abs(d[k]) < 1e-12) {
        if (p[k] < b.lo[k] || p[k] > b.hi[k]) t0 = INFINITY;
        continue;
      }
      double ta = (b.lo[k] - p[k]) / d[k], tb = (b.hi[k] - p[k]) / d[k];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 <= t1 && t0 < best) best = t0;
  }
  return best;
}

// Runs fusion-plan with `args` (or, prefix false, the shell command `args`).
int RunPlan(const std::string& args, const fs::path& dir, std::string* err = nullptr, bool prefix = true) {
  const fs::path err_file = dir / "stderr.txt";
  const std::string command = (prefix ? kTool.string() + " " : std::string()) + args;
  const int status = std::system(("(" + command + ") >/dev/null 2>" + err_file.string()).c_str());
  if (err) *err = io::ReadTextFile(err_file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class PlanToolTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("fusion_plan_tool_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    const fs::path log = root_ / "log";
    fs::create_directories(log);
    io::WriteTextFile(log / "rig.yaml",
                      "sensors:\n  laser: {type: scan}\n  pose: {type: pose}\n  cmd_vel: {type: cmd_vel}\n"
                      "transforms:\n  - parent: base_link\n    child: laser\n    xyz: [0.1, 0.0, 0.3]\n"
                      "    rpy: [0.0, 0.0, 0.0]\n");
    // Corridor y in [-1, 1] along x, a 0.5 x 0.6 m box at x = 4, the robot driving at 0.4 m/s
    // along y = 0 from x = 0 for 7 s (10 Hz scans and poses), up to 1.2 m before the box.
    const std::vector<Box> boxes = {{{-2.0, -1.2}, {12.0, -1.0}}, {{-2.0, 1.0}, {12.0, 1.2}},
                                    {{4.0, -0.3}, {4.5, 0.3}}, {{-2.2, -1.2}, {-2.0, 1.2}}};
    std::vector<io::ScanRecord> scans;
    std::vector<io::PoseRecord> poses;
    std::vector<io::CmdVelRecord> cmds;
    for (int i = 0; i <= 70; ++i) {
      const TimeNs t = 1000 * kMs + i * 100 * kMs;
      const Pose2 pose{0.04 * i, 0.0, 0.0};
      poses.push_back({t, pose});
      cmds.push_back({t, 0.4, 0.0});
      io::ScanRecord s;
      s.t_ns = t + 2 * kMs;
      s.angle_min_rad = -DegToRad(120.0);
      s.angle_increment_rad = DegToRad(0.5);
      s.range_min_m = 0.05;
      s.range_max_m = 10.0;
      const Vec2 p_laser = pose.transform(Vec2(0.1, 0.0));
      for (int k = 0; k <= 480; ++k) {
        const double r = RayCast(boxes, p_laser, pose.theta + s.Angle(static_cast<size_t>(k)));
        s.ranges_m.push_back(r <= s.range_max_m ? static_cast<float>(r) : INFINITY);
      }
      scans.push_back(std::move(s));
    }
    io::WriteScanStream(log / "laser", scans);
    io::WritePoseStream(log / "pose", poses);
    io::WriteCmdVelStream(log / "cmd_vel", cmds);
  }
  static void TearDownTestSuite() {
    if (!std::getenv("FUSION_KEEP_TEST_OUTPUT")) fs::remove_all(root_);
  }
  static fs::path root_;
};
fs::path PlanToolTest::root_;

TEST_F(PlanToolTest, WritesCommandsTermsFigureAndSummary) {
  const fs::path out = root_ / "out";
  std::string err;
  ASSERT_EQ(RunPlan("--log " + (root_ / "log").string() + " --goal 8,0 --out " + out.string() + " --quiet", root_, &err), 0)
      << err;
  const auto cmd = io::ReadCmdVelStream(out / "cmd_vel");
  ASSERT_GE(cmd.size(), 70u);  // 7 s at 10 Hz
  const auto logged = io::ReadCmdVelStream(root_ / "log" / "cmd_vel");
  for (const auto& c : cmd) {
    EXPECT_GE(c.v_mps, 0.0);
    EXPECT_LE(c.v_mps, 0.5 + 1e-9);
    EXPECT_LE(std::abs(c.omega_radps), 1.5 + 1e-9);
  }
  // The box straight ahead makes the planner steer round it: it turns before the box.
  double max_turn = 0.0;
  for (const auto& c : cmd) max_turn = std::max(max_turn, std::abs(c.omega_radps));
  EXPECT_GT(max_turn, 0.1);
  const std::string csv = io::ReadTextFile(out / "plan.csv");
  EXPECT_EQ(csv.rfind("#timestamp [ns],x [m],y [m],theta [rad],", 0), 0u);
  EXPECT_NE(csv.find(",heading,dist,vel,G,d_o [m],dis [m],admissible,samples,"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "plan.png"));
  EXPECT_TRUE(fs::exists(out / "plan.yaml"));
  EXPECT_TRUE(fs::exists(out / "commands.png"));
  const std::string summary = io::ReadTextFile(out / "summary.json");
  // The logged robot ends at x = 2.8 (1.2 m before the box), 5.2 m short of the goal at x = 8.
  EXPECT_NE(summary.find("\"ended\": \"the log ended 5.20 m from the goal\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"ticks_without_admissible_velocity\": 0"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"smallest_predicted_clearance_m\": "), std::string::npos);
  EXPECT_NE(summary.find("\"ticks_compared\": " + std::to_string(cmd.size())), std::string::npos) << summary;
  // Our commands differ from the logged straight drive (it would run into the box).
  EXPECT_EQ(summary.find("\"ticks_differing\": 0,"), std::string::npos) << summary;
  // The LiDAR-only map is the same here (no cameras): the same commands.
  const fs::path out_lidar = root_ / "out_lidar";
  ASSERT_EQ(RunPlan("--log " + (root_ / "log").string() + " --goal 8,0 --out " + out_lidar.string() +
                    " --layers lidar --quiet",
                root_, &err),
            0)
      << err;
  const auto cmd_lidar = io::ReadCmdVelStream(out_lidar / "cmd_vel");
  ASSERT_EQ(cmd_lidar.size(), cmd.size());
  for (size_t i = 0; i < cmd.size(); ++i) EXPECT_EQ(cmd_lidar[i].omega_radps, cmd[i].omega_radps);
}

// Issue 18: a THETA in degrees (a third number beyond 2 pi) is refused with its value in radians;
// a goal inside a block of the static map (farther from free space than the goal tolerance) is
// exit 3 naming the global planner's reason, with the replay's outputs beside it; in radians the goal is
// planned.
TEST_F(PlanToolTest, GoalInDegreesIsRefusedAndAGoalInsideABlockIsExitThreeWithTheReason) {
  std::string err;
  const fs::path deg = root_ / "out_deg";
  EXPECT_EQ(RunPlan("--log " + (root_ / "log").string() + " --goal 8,0,90 --out " + deg.string() + " --quiet",
                    root_, &err),
            2);
  EXPECT_NE(
      err.find("fusion-plan: --goal: '8,0,90': THETA 90 is beyond 2 pi: THETA is in radians (90 degrees "
               "is 1.5708)"),
      std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(deg));
  EXPECT_EQ(
      RunPlan("--log " + (root_ / "log").string() + " --goal 8,0,1.5708 --out " + deg.string() + " --quiet",
              root_, &err),
      0)
      << err;

  // The log with a static map holding a 1.2 m block at x = 6 (the laser sees only the faces of its
  // obstacles: a goal behind one is unknown space, planned through). No recoveries: the 7 s log
  // would end before three of them (the demo room's replay fails at 17.5 s).
  const fs::path log = root_ / "log_block";
  fs::remove_all(log);
  fs::copy(root_ / "log", log, fs::copy_options::recursive);
  fs::create_directories(log / "map");
  const int w = 360, h = 120;  // 18 x 6 m at 0.05 m from (-3, -3)
  std::string pgm = "P5\n" + std::to_string(w) + " " + std::to_string(h) + "\n255\n";
  for (int row = 0; row < h; ++row)  // the PGM's first row is the map's top (y = 3)
    for (int col = 0; col < w; ++col) {
      const double x = -3.0 + (col + 0.5) * 0.05, y = 3.0 - (row + 0.5) * 0.05;
      pgm += static_cast<char>(std::abs(x - 6.0) < 0.6 && std::abs(y) < 0.6 ? 0 : 254);
    }
  io::WriteTextFile(log / "map" / "map.pgm", pgm);
  io::WriteTextFile(log / "map" / "map.yaml",
                    "image: map.pgm\nresolution: 0.05\norigin: [-3.0, -3.0, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  const fs::path box = root_ / "out_box";
  io::WriteTextFile(root_ / "no_recoveries.yaml", "navigator: {max_recovery_attempts: 0}\n");
  EXPECT_EQ(RunPlan("--log " + log.string() + " --goal 6,0 --out " + box.string() + " --config " +
                        (root_ / "no_recoveries.yaml").string() + " --quiet",
                    root_, &err),
            3);
  EXPECT_NE(err.find("fusion-plan: --goal 6,0: cannot be reached: goal lies on an obstacle or closer to one "
                     "than the robot's radius (the navigator failed at t = "),
            std::string::npos)
      << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  const std::string summary = io::ReadTextFile(box / "summary.json");
  EXPECT_NE(summary.find("\"final_state\": \"failed\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"ended\": \"goal lies on an obstacle"), std::string::npos) << summary;
}

TEST_F(PlanToolTest, BadInputsExitTwoAndWriteNothing) {
  const std::string log = " --log " + (root_ / "log").string();
  const fs::path out = root_ / "out_bad";
  std::string err;
  EXPECT_EQ(RunPlan(log + " --goal eight,0 --out " + out.string(), root_, &err), 2);
  EXPECT_NE(err.find("--goal"), std::string::npos) << err;
  EXPECT_EQ(RunPlan(log + " --goal 8,0 --layers camera --out " + out.string(), root_, &err), 2);
  EXPECT_NE(err.find("--layers"), std::string::npos) << err;
  EXPECT_EQ(RunPlan(log + " --goal 8,0 --out " + out.string() + " --no-such-flag", root_), 2);
  EXPECT_EQ(RunPlan(" --log " + (root_ / "missing").string() + " --goal 8,0 --out " + out.string(), root_), 2);
  io::WriteTextFile(root_ / "bad.yaml", "dwa: {v_max: 1.0}\n");
  EXPECT_EQ(RunPlan(log + " --goal 8,0 --config " + (root_ / "bad.yaml").string() + " --out " + out.string(), root_, &err), 2);
  EXPECT_NE(err.find("v_max"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
}

// Issue 20: `--rate 1e10` rounded the control period to 0 ns and died of SIGFPE; a rate is bad
// input outside [0.1, 1000] Hz (the range of dwa.control_period_s), named by its flag. And
// `--config /dev/zero` read the endless "file" into memory.
TEST_F(PlanToolTest, AbsurdRateAndEndlessConfigExitTwoNamingThem) {
  const std::string log = " --log " + (root_ / "log").string();
  const fs::path out = root_ / "out_absurd";
  std::string err;
  for (const char* rate : {"1e10", "3e9", "1e-10", "0", "-5"}) {
    EXPECT_EQ(RunPlan(log + " --goal 8,0 --rate " + rate + " --out " + out.string(), root_, &err), 2) << rate;
    EXPECT_NE(err.find("--rate must be in [0.1, 1000] Hz"), std::string::npos) << rate << ": " << err;
  }
  EXPECT_EQ(RunPlan("ulimit -v 2000000 && " + kTool.string() + log + " --goal 8,0 --config /dev/zero --out " +
                        out.string(),
                    root_, &err, /*prefix=*/false),
            2)
      << err;
  EXPECT_NE(err.find("/dev/zero: larger than 16 MiB"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace fusion
