// Writes the whole-log throughput input of fusion-project with the sim module's log writer: a
// 60 s drive down a furnished 16 m x 4 m corridor (walls, ceiling, tables, chairs, low boxes, two
// walking people) by the paper's robot, two D435 depth streams at 30 Hz (848x480, D400 noise
// model) and the Hokuyo at 40 Hz.
//   make_sim_log OUT_LOG [duration_s]
#include <cstdlib>
#include <iostream>

#include "fusion/io/cli.hpp"
#include "fusion/sim/log_writer.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

using namespace fusion;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: make_sim_log OUT_LOG [duration_s] [png_level: 0 stored (default), -1 OpenCV's level 1, .. 9]\n";
    return 2;
  }
  const double duration_s = argc > 2 ? std::atof(argv[2]) : 60.0;
  const int png_level = argc > 3 ? std::atoi(argv[3]) : 0;
  return io::RunTool("make_sim_log", [&] {
    sim::World world;
    world.ceiling_z_m = 2.4;
    sim::AddWall(world, Vec2(-1.0, 2.0), Vec2(16.0, 2.0), 0.1, 2.4, "left_wall");
    sim::AddWall(world, Vec2(-1.0, -2.0), Vec2(16.0, -2.0), 0.1, 2.4, "right_wall");
    sim::AddWall(world, Vec2(16.0, -2.0), Vec2(16.0, 2.0), 0.1, 2.4, "end_wall");
    for (int i = 0; i < 5; ++i) {
      sim::TableSpec table;
      table.pose = Pose2{2.5 + 3.0 * i, (i % 2 ? 1.2 : -1.2), 0.0};
      sim::AddTable(world, table);
      sim::ChairSpec chair;
      chair.pose = Pose2{4.0 + 3.0 * i, (i % 2 ? -1.4 : 1.4), kPi / 2};
      sim::AddChair(world, chair);
      sim::Box low;
      low.center_xy = Vec2(3.5 + 3.0 * i, (i % 2 ? 0.9 : -0.9));
      low.size_xy = Vec2(0.3, 0.3);
      low.z_min_m = 0.0;
      low.z_max_m = 0.15;
      sim::AddBox(world, low);
    }
    sim::Person a;
    a.waypoints_xy = {Vec2(12.0, 0.5), Vec2(2.0, 0.5)};
    a.speed_mps = 0.6;
    a.mode = sim::WalkMode::kPingPong;
    sim::AddPerson(world, a);
    sim::Person b;
    b.waypoints_xy = {Vec2(6.0, -1.6), Vec2(6.0, 1.6)};
    b.speed_mps = 0.4;
    b.mode = sim::WalkMode::kPingPong;
    sim::AddPerson(world, b);
    world.rig = sim::PaperRobotRig();

    std::vector<io::PoseRecord> trajectory;
    const TimeNs t0 = 1000 * kNsPerSecond;
    for (int i = 0; i <= static_cast<int>(duration_s * 10); ++i) {
      const double t = i * 0.1;
      trajectory.push_back({t0 + SecondsToNs(t), Pose2{0.2 * t, 0.3 * std::sin(0.2 * t), 0.06 * std::cos(0.2 * t)}});
    }
    sim::SimLogOptions options;
    options.depth_rate_hz = 30.0;
    options.scan_rate_hz = 40.0;
    options.write_map = false;
    options.png_compression_level = png_level;
    const sim::SimLogSummary s = sim::WriteSimulatedLog(argv[1], world, trajectory, options);
    std::cout << "make_sim_log: " << s.depth_frames << " depth frames per camera, " << s.scans << " scans\n";
    return 0;
  });
}
