// fusion_node end to end: a real rosmaster on a free loopback port, the real fusion_node, and a
// simulated log (fusion::sim: the paper's robot before a box) played as ROS messages in real
// time, with a static map on a latched /map (as map_server publishes it) and a goal beyond the
// rolling window that only the map makes reachable. Checks the published topics, their rates,
// the costmap's extent (the map's), the first cmd_vel and the stale-sensor stop, and the scan ->
// cmd_vel latency measured from message stamps: its median is asserted below a bound that holds
// on the shared, loaded 2-core machine (kLatencyMedianBoundMs); the compute figure the README
// cites is bench_ros_live's BM_LiveScanTick.
// Everything started here is shut down by RAII guards, also when an assertion fails.
#include <arpa/inet.h>
#include <fcntl.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <netinet/in.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/PointCloud2.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/plan/dwa.hpp"
#include "fusion/ros/convert.hpp"
#include "fusion/sim/log_writer.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fs = std::filesystem;
namespace fros = fusion::ros;
using fusion::TimeNs;

namespace {

constexpr double kPlaySeconds = 2.0;        // s of the log played with every sensor
constexpr double kStaleSeconds = 1.2;       // s played afterwards without depth
constexpr double kScanRateHz = 40.0;        // the Hokuyo's rate
constexpr double kDepthRateHz = 30.0;       // the D435's rate
constexpr double kRateTolerance = 0.25;     // relative: loaded CI machines jitter
constexpr double kVelocityTol = 1e-9;       // m/s, rad/s: bounds of the dynamic window
constexpr double kBinX = 1.2, kBinY = -0.9;     // m, the bin's centre (odom = world frame)
constexpr double kLatencyMedianBoundMs =
    50.0;  // ms, median scan -> cmd_vel: half the control period (20 ms failed at load 5 and 12)

// A loopback TCP port nobody listens on now.
int FreePort() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  ::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(s);
  return ntohs(addr.sin_port);
}

// A child process with its output in a file; SIGINT, then SIGKILL, when destroyed.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const fs::path& output) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::setpgid(0, 0);
      const int fd = ::open(output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      ::_exit(127);
    }
  }
  ~Child() { Stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  bool Running() {
    if (pid_ <= 0) return false;
    int status;
    return ::waitpid(pid_, &status, WNOHANG) == 0;
  }
  // SIGINT, up to 5 s to exit, then SIGKILL. Returns the exit status (or -1).
  int Stop() {
    if (pid_ <= 0) return -1;
    ::kill(-pid_, SIGINT);
    int status = 0;
    for (int i = 0; i < 50; ++i) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return status;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ::kill(-pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return -1;
  }

 private:
  pid_t pid_ = -1;
};

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

// Receipt times and messages of one topic.
template <typename Msg>
struct Recorder {
  std::mutex mutex;
  std::vector<std::pair<double, Msg>> received;  // (wall s, message)
  void Add(const Msg& m) {
    std::lock_guard<std::mutex> lock(mutex);
    received.push_back({ros::WallTime::now().toSec(), m});
  }
  std::vector<std::pair<double, Msg>> Copy() {
    std::lock_guard<std::mutex> lock(mutex);
    return received;
  }
};

template <typename Msg>
double RateHz(const std::vector<std::pair<double, Msg>>& r, double from_s, double to_s) {
  std::size_t n = 0;
  for (const auto& [t, m] : r)
    if (t >= from_s && t <= to_s) ++n;
  return n / (to_s - from_s);
}

// The log: the paper's robot standing before a box 2 m ahead (the goal lies behind it), a
// waste bin (a round body, what the tracker takes for a person part) to its front right.
fs::path MakeLog(const fs::path& dir) {
  const fs::path log = dir / "log";
  if (fs::exists(log / "rig.yaml") && fs::exists(dir / "log-with-bin")) return log;
  fs::remove_all(log);
  fusion::sim::World world;
  world.rig = fusion::sim::PaperRobotRig();
  fusion::sim::Box box;
  box.center_xy = {2.0, 0.0};
  box.size_xy = {0.4, 0.4};
  box.z_max_m = 0.8;
  fusion::sim::AddBox(world, box, "box");
  fusion::sim::Cylinder bin;
  bin.center_xy = {kBinX, kBinY};
  bin.radius_m = 0.15;
  bin.z_max_m = 0.7;
  fusion::sim::AddCylinder(world, bin, "bin");
  world.goal = {4.0, 0.0, 0.0};
  std::vector<fusion::io::PoseRecord> trajectory(2);
  trajectory[0].t_ns = fusion::kNsPerSecond;
  trajectory[1].t_ns = fusion::kNsPerSecond + fusion::SecondsToNs(kPlaySeconds + kStaleSeconds);
  fusion::sim::SimLogOptions options;
  options.depth_rate_hz = kDepthRateHz;
  options.scan_rate_hz = kScanRateHz;
  options.odometry_rate_hz = kScanRateHz;
  options.pose_rate_hz = 10.0;
  options.write_map = false;
  fusion::sim::WriteSimulatedLog(log, world, trajectory, options);
  std::ofstream(dir / "log-with-bin") << "the log holds the bin (a newer MakeLog)\n";
  return log;
}

// The static map: 12 m x 6 m of free floor in the odom frame, walled round, origin (-2, -3).
constexpr int kMapWidth = 240, kMapHeight = 120;
fusion::io::OccupancyGrid StaticMap() {
  fusion::io::OccupancyGrid map;
  map.width = kMapWidth;
  map.height = kMapHeight;
  map.resolution_m = 0.05;
  map.origin = {-2.0, -3.0, 0.0};
  map.data.assign(static_cast<std::size_t>(kMapWidth) * kMapHeight, 0);
  for (int row = 0; row < kMapHeight; ++row)
    for (int col = 0; col < kMapWidth; ++col)
      if (row == 0 || col == 0 || row == kMapHeight - 1 || col == kMapWidth - 1)
        map.data[static_cast<std::size_t>(row) * kMapWidth + col] = 100;
  return map;
}

}  // namespace

TEST(FusionNodeEndToEnd, PublishesScansCostmapAndCommandsAndStopsOnStaleDepth) {
  const fs::path dir = fs::path(FUSION_BINARY_DIR) / "test_ros" / "node";
  fs::create_directories(dir);
  const fusion::io::LogDir log = fusion::io::LogDir::Open(MakeLog(dir));

  // ---- the ROS graph, on loopback only ----
  const int port = FreePort();
  const std::string master_uri = "http://127.0.0.1:" + std::to_string(port);
  ::setenv("ROS_MASTER_URI", master_uri.c_str(), 1);
  ::setenv("ROS_IP", "127.0.0.1", 1);
  ::unsetenv("ROS_HOSTNAME");
  ::setenv("ROS_HOME", dir.c_str(), 1);
  ::setenv("ROS_LOG_DIR", (dir / "ros_log").c_str(), 1);
  Child master({"rosmaster", "--core", "-p", std::to_string(port)}, dir / "rosmaster.txt");
  ros::M_string remappings{{"__master", master_uri}, {"__ip", "127.0.0.1"}};
  ros::init(remappings, "fusion_e2e_player", ros::init_options::NoSigintHandler | ros::init_options::NoRosout);
  bool up = false;
  for (int i = 0; i < 100 && !up; ++i) {
    up = ros::master::check();
    if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(up) << "rosmaster did not come up on " << master_uri << ": " << ReadAll(dir / "rosmaster.txt");

  const std::vector<std::string> depth_names = log.Streams(fusion::io::StreamType::kDepth);
  ASSERT_EQ(depth_names.size(), 2u);
  std::vector<std::string> depth_topics;
  for (const auto& n : depth_names) depth_topics.push_back("/" + n + "/image");
  ros::param::set("/fusion_node/depth_topics", depth_topics);
  ros::param::set("/fusion_node/scan_topic", std::string("/laser"));
  ros::param::set("/fusion_node/odom_topic", std::string("/odom"));
  ros::param::set("/fusion_node/scan_timeout", 0.5);
  ros::param::set("/fusion_node/depth_timeout", 0.5);
  ros::param::set("/fusion_node/window", 8.0);  // metres: what the node would use without the map
  ros::param::set("/fusion_node/map_topic", std::string("/map"));
  Child node({(fs::path(FUSION_BINARY_DIR) / "bin" / "fusion_node").string()}, dir / "fusion_node.txt");

  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  Recorder<geometry_msgs::Twist> cmd;
  Recorder<geometry_msgs::TwistStamped> cmd_stamped;
  Recorder<sensor_msgs::LaserScan> camera_scan, fused_scan;
  Recorder<nav_msgs::OccupancyGrid> costmap;
  Recorder<sensor_msgs::PointCloud2> tracks;
  auto s1 = nh.subscribe<geometry_msgs::Twist>("/cmd_vel", 100, [&](const geometry_msgs::Twist::ConstPtr& m) { cmd.Add(*m); });
  auto s2 = nh.subscribe<geometry_msgs::TwistStamped>("/cmd_vel_stamped", 100,
                                                      [&](const geometry_msgs::TwistStamped::ConstPtr& m) { cmd_stamped.Add(*m); },
                                                      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  auto s3 = nh.subscribe<sensor_msgs::LaserScan>("/camera_scan", 100, [&](const sensor_msgs::LaserScan::ConstPtr& m) { camera_scan.Add(*m); });
  auto s4 = nh.subscribe<sensor_msgs::LaserScan>("/fused_scan", 100, [&](const sensor_msgs::LaserScan::ConstPtr& m) { fused_scan.Add(*m); });
  auto s5 = nh.subscribe<nav_msgs::OccupancyGrid>("/costmap", 5, [&](const nav_msgs::OccupancyGrid::ConstPtr& m) { costmap.Add(*m); });
  auto s6 = nh.subscribe<sensor_msgs::PointCloud2>(
      "/tracks", 100, [&](const sensor_msgs::PointCloud2::ConstPtr& m) { tracks.Add(*m); });

  ros::Publisher tf_pub = nh.advertise<tf2_msgs::TFMessage>("/tf_static", 1, true);
  ros::Publisher goal_pub = nh.advertise<geometry_msgs::PoseStamped>("/move_base_simple/goal", 1, true);
  ros::Publisher map_pub = nh.advertise<nav_msgs::OccupancyGrid>("/map", 1, true);
  map_pub.publish(fros::GridToMsg(StaticMap(), ros::Time::now(), "odom"));
  ros::Publisher scan_pub = nh.advertise<sensor_msgs::LaserScan>("/laser", 10);
  ros::Publisher odom_pub = nh.advertise<nav_msgs::Odometry>("/odom", 10);
  std::vector<ros::Publisher> image_pubs, info_pubs;
  for (const auto& n : depth_names) {
    image_pubs.push_back(nh.advertise<sensor_msgs::Image>("/" + n + "/image", 2));
    info_pubs.push_back(nh.advertise<sensor_msgs::CameraInfo>("/" + n + "/camera_info", 2, true));
  }
  // The rig's mounts, latched, as robot_state_publisher would.
  tf2_msgs::TFMessage tf;
  for (const auto& e : log.rig.transforms) {
    geometry_msgs::TransformStamped t;
    t.header.stamp = ros::Time::now();
    t.header.frame_id = e.parent;
    t.child_frame_id = e.child;
    t.transform = fros::IsometryToMsg(e.T_parent_child);
    tf.transforms.push_back(t);
  }
  tf_pub.publish(tf);
  for (std::size_t i = 0; i < depth_names.size(); ++i)
    info_pubs[i].publish(fros::CameraInfoToMsg(*log.rig.Sensor(depth_names[i]).camera, ros::Time::now(), depth_names[i]));

  // Wait until fusion_node has subscribed to everything.
  bool connected = false;
  for (int i = 0; i < 150 && !connected; ++i) {
    connected = node.Running() && scan_pub.getNumSubscribers() > 0 && odom_pub.getNumSubscribers() > 0 &&
                goal_pub.getNumSubscribers() > 0 && map_pub.getNumSubscribers() > 0 &&
                std::all_of(image_pubs.begin(), image_pubs.end(), [](const ros::Publisher& p) { return p.getNumSubscribers() > 0; });
    if (!connected) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(connected) << "fusion_node did not subscribe: " << ReadAll(dir / "fusion_node.txt");
  geometry_msgs::PoseStamped goal;
  goal.header.stamp = ros::Time::now();
  goal.header.frame_id = "odom";
  goal.pose.position.x = 6.0;  // behind the box, beyond the 8 m rolling window: only the map holds it
  goal.pose.orientation.w = 1.0;
  goal_pub.publish(goal);

  // ---- play the log in real time, stamps on the current ROS clock ----
  const auto scans = fusion::io::ReadScanStream(log.StreamDir("laser"));
  const auto odom = fusion::io::ReadOdometryStream(log.StreamDir("odom"));
  std::vector<std::vector<fusion::io::ImageRecord>> frames;
  std::vector<std::vector<sensor_msgs::Image>> images;
  for (const auto& n : depth_names) {
    frames.push_back(fusion::io::ReadImageStream(log.StreamDir(n)));
    images.emplace_back();
    for (const auto& f : frames.back())
      images.back().push_back(fros::DepthImageToMsg(fusion::io::ReadDepthImage(log.ImagePath(n, f.filename)),
                                                    log.rig.Sensor(n).depth_scale, ros::Time(), n));
  }
  struct Event {
    TimeNs t;
    int kind;  // 0 scan, 1 odom, 2.. depth camera kind - 2
    std::size_t index;
  };
  std::vector<Event> events;
  for (std::size_t i = 0; i < scans.size(); ++i) events.push_back({scans[i].t_ns, 0, i});
  for (std::size_t i = 0; i < odom.size(); ++i) events.push_back({odom[i].t_ns, 1, i});
  for (std::size_t c = 0; c < frames.size(); ++c)
    for (std::size_t i = 0; i < frames[c].size(); ++i) events.push_back({frames[c][i].t_ns, 2 + static_cast<int>(c), i});
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
  const TimeNs t0 = events.front().t;
  const TimeNs depth_end = t0 + fusion::SecondsToNs(kPlaySeconds);
  const ros::WallTime wall0 = ros::WallTime::now();
  const ros::Time ros0 = ros::Time::now();
  std::vector<std::pair<ros::Time, std::size_t>> scan_stamps;  // stamp of each scan sent
  double depth_stopped_wall = 0.0;
  for (const Event& e : events) {
    const ros::WallTime due = wall0 + ros::WallDuration(fusion::NsToSeconds(e.t - t0));
    const ros::WallDuration wait = due - ros::WallTime::now();
    if (wait > ros::WallDuration(0)) wait.sleep();
    const ros::Time stamp = ros0 + ros::Duration(fusion::NsToSeconds(e.t - t0));
    if (e.kind == 0) {
      sensor_msgs::LaserScan m = fros::ScanToMsg(scans[e.index], "laser", "scan");
      m.header.stamp = ros::Time::now();  // the scan's arrival: latency is measured from it
      scan_pub.publish(m);
      scan_stamps.push_back({m.header.stamp, e.index});
    } else if (e.kind == 1) {
      nav_msgs::Odometry m = fros::OdometryToMsg(odom[e.index], "odom", "base_link", "odom");
      m.header.stamp = stamp;
      odom_pub.publish(m);
    } else if (e.t < depth_end) {
      const std::size_t c = static_cast<std::size_t>(e.kind - 2);
      sensor_msgs::Image m = images[c][e.index];
      m.header.stamp = stamp;
      image_pubs[c].publish(m);
    } else if (depth_stopped_wall == 0.0) {
      depth_stopped_wall = ros::WallTime::now().toSec();
    }
  }
  const double play_end_wall = ros::WallTime::now().toSec();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(node.Running()) << ReadAll(dir / "fusion_node.txt");
  const int node_status = node.Stop();
  spinner.stop();
  const std::string node_output = ReadAll(dir / "fusion_node.txt");
  EXPECT_TRUE(WIFEXITED(node_status) && WEXITSTATUS(node_status) == 0) << node_output;

  // ---- what was published ----
  const auto cs = camera_scan.Copy(), fs_ = fused_scan.Copy();
  const auto all_cmds = cmd_stamped.Copy();
  // The planner's commands carry the stamp of the scan that caused them; the watchdog's stops
  // carry the time they were sent.
  std::set<ros::Time> sent;
  for (const auto& [stamp, i] : scan_stamps) sent.insert(stamp);
  std::vector<std::pair<double, geometry_msgs::TwistStamped>> cmds;
  for (const auto& c : all_cmds)
    if (sent.count(c.second.header.stamp)) cmds.push_back(c);
  const auto twists = cmd.Copy();
  const auto grids = costmap.Copy();
  const double w0 = wall0.toSec();
  ASSERT_FALSE(cs.empty()) << node_output;
  // Rates over the played span with every sensor (after the first second: start-up).
  const double from = w0 + 0.5, to = depth_stopped_wall > 0 ? depth_stopped_wall : play_end_wall;
  EXPECT_NEAR(RateHz(cs, from, to), kScanRateHz, kRateTolerance * kScanRateHz);
  EXPECT_NEAR(RateHz(fs_, from, to), kScanRateHz, kRateTolerance * kScanRateHz);
  // The cameras see the box: camera_scan has returns near 1.8 m (box face 2 m - 0.2 m ahead of
  // base_link, the laser 0.12 m ahead of it) straight ahead.
  bool box_seen = false;
  for (const auto& [t, m] : cs) {
    const int mid = static_cast<int>(std::lround(-m.angle_min / m.angle_increment));
    if (mid >= 0 && mid < static_cast<int>(m.ranges.size()) && std::abs(m.ranges[mid] - 1.68f) < 0.1f) box_seen = true;
  }
  EXPECT_TRUE(box_seen);
  // The tracks topic: one cloud per scan (the stamp the scan's), read back by the contract's
  // reader; the bin becomes a confirmed track (its centre seen from its front half: within 0.15 m
  // of the truth), not moving; the box's flat face is structure, no track.
  const auto tr = tracks.Copy();
  EXPECT_NEAR(RateHz(tr, from, to), kScanRateHz, kRateTolerance * kScanRateHz);
  bool bin_tracked = false, anything_moving = false;
  for (const auto& [t, m] : tr) {
    EXPECT_EQ(m.header.frame_id, "odom");
    for (const fusion::io::TrackRecord& r : fros::TracksFromMsg(m, "/tracks")) {
      EXPECT_TRUE(r.confirmed);
      EXPECT_EQ(r.t_ns, fros::FromRosTime(m.header.stamp));
      anything_moving = anything_moving || r.moving;
      if (std::hypot(r.x_m - kBinX, r.y_m - kBinY) < 0.15) bin_tracked = true;
      EXPECT_GT(std::hypot(r.x_m - 1.8, r.y_m), 0.3) << "a track on the box's face";
    }
  }
  EXPECT_TRUE(bin_tracked) << tr.size() << " tracks messages";
  EXPECT_FALSE(anything_moving);
  ASSERT_FALSE(grids.empty()) << node_output;
  // The costmap covers the static map (not the 8 m window), with the map's walls and the box.
  const nav_msgs::OccupancyGrid& last_grid = grids.back().second;
  EXPECT_EQ(last_grid.info.width, static_cast<unsigned>(kMapWidth));
  EXPECT_EQ(last_grid.info.height, static_cast<unsigned>(kMapHeight));
  EXPECT_NEAR(last_grid.info.origin.position.x, -2.0, 1e-9);
  EXPECT_EQ(last_grid.data[static_cast<std::size_t>(kMapHeight / 2) * kMapWidth + kMapWidth - 1], 100);  // far wall
  bool box_marked = false;  // the box's face (x = 1.8 m, |y| <= 0.2 m), seen by the sensors
  for (int row = (3 - 0.2) / 0.05; row <= (3 + 0.2) / 0.05; ++row)
    for (int col = (2 + 1.7) / 0.05; col <= (2 + 1.9) / 0.05; ++col)
      if (last_grid.data[static_cast<std::size_t>(row) * kMapWidth + col] == 100) box_marked = true;
  if (!box_marked) {
    for (int row = 40; row <= 80; ++row)
      for (int col = 40; col <= 120; ++col)
        if (last_grid.data[static_cast<std::size_t>(row) * kMapWidth + col] == 100)
          std::cout << "occupied cell x " << -2.0 + 0.05 * col << " y " << -3.0 + 0.05 * row << "\n";
  }
  EXPECT_TRUE(box_marked);
  EXPECT_NE(node_output.find("static map 240x120"), std::string::npos) << node_output;

  // The first command: from rest, inside the paper's dynamic window (Vd: one control period of
  // acceleration) and moving off towards the goal.
  ASSERT_FALSE(cmds.empty()) << node_output;
  const fusion::plan::DwaOptions dwa;
  const geometry_msgs::TwistStamped& first = cmds.front().second;
  EXPECT_GE(first.twist.linear.x, -kVelocityTol);
  EXPECT_LE(first.twist.linear.x, dwa.accel_v_mps2 * dwa.control_period_s + kVelocityTol);
  EXPECT_LE(std::abs(first.twist.angular.z), dwa.accel_omega_radps2 * dwa.control_period_s + kVelocityTol);
  // The planner acts: some command of the played span moves the robot (drives or turns).
  bool acts = false;
  for (const auto& [t, m] : cmds) {
    if (t < to && (m.twist.linear.x != 0.0 || m.twist.angular.z != 0.0)) acts = true;
  }
  EXPECT_TRUE(acts) << node_output;
  std::cout << "first commands (v m/s, omega rad/s):";
  for (std::size_t i = 0; i < std::min<std::size_t>(cmds.size(), 5); ++i)
    std::cout << " (" << cmds[i].second.twist.linear.x << ", " << cmds[i].second.twist.angular.z << ")";
  std::cout << "\n";
  // Commands at the control rate while all sensors are fresh.
  EXPECT_NEAR(RateHz(cmds, from, to), 1.0 / dwa.control_period_s, 0.35 / dwa.control_period_s);
  EXPECT_EQ(twists.size(), all_cmds.size());

  // Stale depth: stopped (zero commands) within depth_timeout + a margin, said once.
  ASSERT_GT(depth_stopped_wall, 0.0);
  bool stopped = false;
  for (const auto& [t, m] : all_cmds)
    if (t > depth_stopped_wall + 0.5 && t < depth_stopped_wall + 1.0 && m.twist.linear.x == 0.0 && m.twist.angular.z == 0.0)
      stopped = true;
  EXPECT_TRUE(stopped) << node_output;
  for (const auto& [t, m] : all_cmds) {
    if (t > depth_stopped_wall + 0.7) {
      EXPECT_EQ(m.twist.linear.x, 0.0) << "moving " << t - depth_stopped_wall << " s after depth stopped";
    }
  }
  EXPECT_EQ(Count(node_output, "stopping the robot: no depth from"), 1u) << node_output;

  // Latency: scan stamp (= its publication) -> receipt of the cmd_vel it caused.
  std::vector<double> latency_ms;
  for (const auto& [t, m] : cmds)
    if (t < to) latency_ms.push_back((t - m.header.stamp.toSec()) * 1e3);
  ASSERT_FALSE(latency_ms.empty());
  std::sort(latency_ms.begin(), latency_ms.end());
  const double median = latency_ms[latency_ms.size() / 2], worst = latency_ms.back();
  const double p90 = latency_ms[std::min(latency_ms.size() - 1, latency_ms.size() * 9 / 10)];
  std::cout << "scan -> cmd_vel latency over " << latency_ms.size() << " commands (ms, stamps): min "
            << latency_ms.front() << ", median " << median << ", 90 % " << p90 << ", max " << worst << "\n";
  // The node's own account of its ticks (the compute part of the latency, without transport).
  const std::size_t ticks_at = node_output.find("control ticks");
  if (ticks_at != std::string::npos)
    std::cout << node_output.substr(ticks_at, node_output.find('\n', ticks_at) - ticks_at) << "\n";
  RecordProperty("latency_median_ms", std::to_string(median));
  RecordProperty("latency_max_ms", std::to_string(worst));

  // The bound: the command must reach its subscriber well within one control period (0.1 s), also
  // with the machine's two cores shared (idle medians 1.4-2.7 ms; see kLatencyMedianBoundMs).
  EXPECT_LT(median, kLatencyMedianBoundMs) << "scan -> cmd_vel median latency";
  EXPECT_LT(median, 1e3 * dwa.control_period_s);

  ros::shutdown();
  EXPECT_NE(master.Stop(), -1) << "rosmaster did not exit within 5 s of SIGINT";
}
