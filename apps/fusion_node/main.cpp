// fusion_node: the toolkit live on the robot (ROS 1). The ROS glue only: callbacks convert
// messages (fusion/ros/convert.hpp) and feed fusion::pipeline::RobotPipeline, which projects the depth
// cameras onto the scan, keeps the multilayer costmap and runs the planner.
//
// Subscribes: <scan_topic> (sensor_msgs/LaserScan), each of <depth_topics> (sensor_msgs/Image,
// 16UC1 mm or 32FC1 m) with its <ns>/camera_info, <odom_topic> (nav_msgs/Odometry) or TF
// map_frame -> base_frame, <goal_topic> (geometry_msgs/PoseStamped), TF for the sensors' mounts,
// and with map_topic set a static map (nav_msgs/OccupancyGrid, latched, e.g. map_server's /map);
// map_file loads a map_server YAML at start instead. With a map the costmap covers the map.
// Publishes: cmd_vel (geometry_msgs/Twist), cmd_vel_stamped (geometry_msgs/TwistStamped; its
// stamp is that of the scan that caused it, so latency can be measured from message stamps),
// camera_scan and fused_scan (sensor_msgs/LaserScan, the laser's frame and stamp), costmap
// (nav_msgs/OccupancyGrid of the fused layer: 100 occupied, 0 free, -1 unknown, latched),
// tracks (sensor_msgs/PointCloud2 in the pose frame, one point per confirmed track with its
// velocity, radius, covariance, id and moving flag: fusion/ros/convert.hpp TracksToMsg; the
// log contract's tracks stream; every scan, with track_people on).
// Stale sensors stop the robot (zero cmd_vel at 20 Hz) and are reported once, with the reason.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>

#include "fusion/core/error.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/map.hpp"
#include "fusion/ros/convert.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"
#include "fusion/ros/node_params.hpp"
#include "fusion/track/records.hpp"

namespace fr = fusion::ros;

namespace {

struct DepthInput {
  std::string topic, info_topic;
  sensor_msgs::CameraInfo::ConstPtr info;
  std::optional<std::size_t> index;  // in the pipeline, once set up
  ros::Subscriber image_sub, info_sub;
};

class FusionNode {
 public:
  FusionNode(ros::NodeHandle& nh, const fr::NodeOptions& options)
      : options_(options),
        pipeline_(options.live),
        tf_listener_(tf_buffer_),
        watchdog_(options.stale, DepthNames(options), fr::FromRosTime(ros::Time::now())) {
    cmd_pub_ = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
    cmd_stamped_pub_ = nh.advertise<geometry_msgs::TwistStamped>("cmd_vel_stamped", 10);
    camera_scan_pub_ = nh.advertise<sensor_msgs::LaserScan>("camera_scan", 10);
    fused_scan_pub_ = nh.advertise<sensor_msgs::LaserScan>("fused_scan", 10);
    costmap_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("costmap", 1, true);
    if (options.live.track_people) tracks_pub_ = nh.advertise<sensor_msgs::PointCloud2>("tracks", 10);
    scan_sub_ = nh.subscribe(options.scan_topic, 10, &FusionNode::OnScan, this, ros::TransportHints().tcpNoDelay());
    if (options.pose_source == "odom")
      odom_sub_ = nh.subscribe(options.odom_topic, 20, &FusionNode::OnOdom, this, ros::TransportHints().tcpNoDelay());
    goal_sub_ = nh.subscribe(options.goal_topic, 1, &FusionNode::OnGoal, this);
    if (!options.map_file.empty()) {
      pipeline_.SetStaticMap(fusion::io::ReadMap(options.map_file));  // InputError naming the file: exit 2
      ROS_INFO("fusion_node: static map %s", options.map_file.c_str());
    }
    if (!options.map_topic.empty()) map_sub_ = nh.subscribe(options.map_topic, 1, &FusionNode::OnMap, this);
    depth_.resize(options.depth_topics.size());
    for (std::size_t i = 0; i < depth_.size(); ++i) {
      DepthInput& d = depth_[i];
      d.topic = options.depth_topics[i];
      d.info_topic = fr::CameraInfoTopic(d.topic);
      // Depth images have their own callback thread: their projection and costmap insertion
      // (about a millisecond each) never hold up a scan and the command it causes.
      ros::SubscribeOptions so = ros::SubscribeOptions::create<sensor_msgs::Image>(
          d.topic, 2, [this, i](const sensor_msgs::Image::ConstPtr& m) { OnDepth(i, m); }, ros::VoidConstPtr(),
          &depth_queue_);
      so.transport_hints = ros::TransportHints().tcpNoDelay();
      d.image_sub = nh.subscribe(so);
      d.info_sub = nh.subscribe<sensor_msgs::CameraInfo>(
          d.info_topic, 1, [this, i](const sensor_msgs::CameraInfo::ConstPtr& m) {
            if (!depth_[i].info) depth_[i].info = m;
          });
    }
    depth_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &depth_queue_);
    depth_spinner_->start();
    watch_timer_ = nh.createTimer(ros::Duration(0.05), [this](const ros::TimerEvent&) { Watch(); });
    costmap_timer_ = nh.createTimer(ros::Duration(options.costmap_period_s), [this](const ros::TimerEvent&) { PublishCostmap(); });
    ROS_INFO("fusion_node: scan %s, %zu depth cameras, poses from %s; waiting for a goal on %s",
             scan_sub_.getTopic().c_str(), depth_.size(), options.pose_source.c_str(), goal_sub_.getTopic().c_str());
  }

  // The depth thread stops before the members its callbacks use go.
  ~FusionNode() {
    if (depth_spinner_) depth_spinner_->stop();
    for (DepthInput& d : depth_) d.image_sub.shutdown();
    if (!tick_ms_.empty()) {  // what a control tick cost, for tuning (transport not included)
      std::sort(tick_ms_.begin(), tick_ms_.end());  // the last kTicksKept ticks (all of a short run)
      // (rosconsole is shut down by now)
      std::cout << "fusion_node: " << ticks_ << " control ticks, scan callback to cmd_vel sent: median "
                << tick_ms_[tick_ms_.size() / 2] << " ms (last " << tick_ms_.size() << "), max " << max_tick_ms_
                << " ms" << std::endl;
    }
  }
  FusionNode(const FusionNode&) = delete;
  FusionNode& operator=(const FusionNode&) = delete;

 private:
  static std::vector<std::string> DepthNames(const fr::NodeOptions& o) { return o.depth_topics; }

  std::string PoseFrame() const { return options_.pose_source == "tf" ? options_.map_frame : odom_frame_; }

  std::optional<fusion::Isometry3> Lookup(const std::string& target, const std::string& source, const ros::Time& t) {
    try {
      return fr::IsometryFromMsg(tf_buffer_.lookupTransform(target, source, t).transform);
    } catch (const tf2::TransformException& e) {
      ROS_WARN_THROTTLE(2.0, "fusion_node: no transform %s <- %s yet: %s", target.c_str(), source.c_str(), e.what());
      return std::nullopt;
    }
  }

  // Checks the sensors; says once when they go stale (and stops the robot every time).
  bool Watch() {
    fusion::pipeline::SensorWatchdog::Status s;
    {
      const std::lock_guard<std::mutex> lock(shared_mutex_);
      s = watchdog_.Check(fr::FromRosTime(ros::Time::now()));
    }
    if (s.changed && s.stale) ROS_WARN("fusion_node: stopping the robot: %s", s.reason.c_str());
    if (s.changed && !s.stale) ROS_INFO("fusion_node: sensors are back; resuming");
    if (s.stale) PublishCommand(fusion::plan::Velocity{}, ros::Time::now());
    return !s.stale;
  }

  void PublishCommand(const fusion::plan::Velocity& v, const ros::Time& stamp) {
    geometry_msgs::TwistStamped cmd;
    cmd.header.stamp = stamp;
    cmd.header.frame_id = options_.base_frame;
    cmd.twist.linear.x = v.v_mps;
    cmd.twist.angular.z = v.omega_radps;
    cmd_pub_.publish(cmd.twist);
    cmd_stamped_pub_.publish(cmd);
    last_command_ = v;
  }

  void OnOdom(const nav_msgs::Odometry::ConstPtr& m) {
    {
      const std::lock_guard<std::mutex> lock(shared_mutex_);
      odom_ = m;
    }
    if (odom_frame_.empty()) odom_frame_ = m->header.frame_id.empty() ? "odom" : m->header.frame_id;
    if (pending_goal_) {
      const geometry_msgs::PoseStamped::ConstPtr goal = pending_goal_;  // OnGoal resets pending_goal_
      OnGoal(goal);
    }
  }

  void OnGoal(const geometry_msgs::PoseStamped::ConstPtr& m) {
    fusion::Isometry3 T_goal = fusion::Isometry3::Identity();
    T_goal.linear() = Eigen::Quaterniond(m->pose.orientation.w, m->pose.orientation.x, m->pose.orientation.y,
                                         m->pose.orientation.z).normalized().toRotationMatrix();
    T_goal.translation() = fusion::Vec3(m->pose.position.x, m->pose.position.y, m->pose.position.z);
    const std::string frame = PoseFrame();
    if (frame.empty()) {
      ROS_INFO("fusion_node: goal kept until the first odometry gives the pose frame");
      pending_goal_ = m;
      return;
    }
    pending_goal_.reset();
    if (!m->header.frame_id.empty() && m->header.frame_id != frame) {
      const auto T = Lookup(frame, m->header.frame_id, ros::Time(0));
      if (!T) {
        ROS_WARN("fusion_node: goal ignored: frame %s is not connected to %s", m->header.frame_id.c_str(), frame.c_str());
        return;
      }
      T_goal = *T * T_goal;
    }
    const fusion::Pose2 goal = fr::PlanarPose(T_goal);
    pipeline_.SetGoal(goal);
    ROS_INFO("fusion_node: goal (%.3f, %.3f, %.3f rad) in %s", goal.x, goal.y, goal.theta, frame.c_str());
  }

  void OnMap(const nav_msgs::OccupancyGrid::ConstPtr& m) {
    try {
      const std::string frame = PoseFrame();
      if (!m->header.frame_id.empty() && !frame.empty() && m->header.frame_id != frame)
        ROS_WARN("fusion_node: static map is in frame %s, poses are in %s; using it as if it were in %s",
                 m->header.frame_id.c_str(), frame.c_str(), frame.c_str());
      pipeline_.SetStaticMap(fr::GridFromMsg(*m, map_sub_.getTopic()));
      ROS_INFO("fusion_node: static map %ux%u at %.3f m from %s; the costmap now covers it", m->info.width,
               m->info.height, m->info.resolution, map_sub_.getTopic().c_str());
    } catch (const fusion::Error& e) {
      ROS_ERROR("fusion_node: static map ignored: %s", e.what());
    }
  }

  // On the depth thread.
  void OnDepth(std::size_t i, const sensor_msgs::Image::ConstPtr& m) {
    std::optional<std::size_t> index;
    fusion::CameraModel cam;
    nav_msgs::Odometry::ConstPtr odom;
    {
      const std::lock_guard<std::mutex> lock(shared_mutex_);
      watchdog_.SeenDepth(i, fr::FromRosTime(ros::Time::now()));
      index = depth_[i].index;
      if (index) cam = pipeline_model_[*index];
      odom = odom_;
    }
    if (!index) return;  // not set up yet (needs camera_info and TF)
    const std::string& topic = depth_[i].topic;  // constant after construction
    try {
      fr::DepthConversion c = fr::DepthImageFromMsg(*m, fr::kRosDepthScale16U, topic);
      if (c.depth.cols != cam.width || c.depth.rows != cam.height) {
        ROS_WARN_THROTTLE(2.0, "fusion_node: %s: %dx%d image, camera_info says %dx%d; dropped", topic.c_str(),
                          c.depth.cols, c.depth.rows, cam.width, cam.height);
        return;
      }
      // The robot's pose now (the frame has just arrived), so the frame goes into the costmap at once.
      std::optional<fusion::Pose2> pose;
      if (options_.pose_source == "odom") {
        if (odom) pose = fr::OdometryFromMsg(*odom).pose;
      } else if (const auto T = Lookup(options_.map_frame, options_.base_frame, ros::Time(0))) {
        pose = fr::PlanarPose(*T);
      }
      pipeline_.AddDepth(*index, fr::FromRosTime(m->header.stamp), c.depth, pose);
    } catch (const fusion::Error& e) {
      ROS_WARN_THROTTLE(2.0, "fusion_node: %s", e.what());
    }
  }

  // Registers the cameras whose camera_info and mount (TF) are known.
  void SetUpCameras() {
    for (DepthInput& d : depth_) {
      if (d.index || !d.info) continue;
      const auto T_base_cam = Lookup(options_.base_frame, d.info->header.frame_id, ros::Time(0));
      if (!T_base_cam) continue;
      try {
        const fusion::CameraModel cam = fr::CameraModelFromMsg(*d.info, d.info_topic);
        const std::size_t index = pipeline_.AddCamera(d.topic, cam, fr::kRosDepthScale16U, *T_base_cam, *T_base_laser_);
        const std::lock_guard<std::mutex> lock(shared_mutex_);
        d.index = index;
        pipeline_model_.push_back(cam);
        ROS_INFO("fusion_node: depth camera %s (%dx%d, frame %s) set up", d.topic.c_str(), cam.width, cam.height,
                 d.info->header.frame_id.c_str());
      } catch (const fusion::Error& e) {
        ROS_ERROR_THROTTLE(5.0, "fusion_node: %s", e.what());
      }
    }
  }

  void OnScan(const sensor_msgs::LaserScan::ConstPtr& m) {
    const auto start = std::chrono::steady_clock::now();
    {
      const std::lock_guard<std::mutex> lock(shared_mutex_);
      watchdog_.SeenScan(fr::FromRosTime(ros::Time::now()));
    }
    if (!T_base_laser_) {
      T_base_laser_ = Lookup(options_.base_frame, m->header.frame_id, ros::Time(0));
      if (!T_base_laser_) return;
      laser_frame_ = m->header.frame_id;
    }
    SetUpCameras();
    fusion::Pose2 pose;
    fusion::plan::Velocity velocity = last_command_;
    if (options_.pose_source == "odom") {
      if (!odom_) {
        ROS_WARN_THROTTLE(2.0, "fusion_node: no odometry on %s yet", odom_sub_.getTopic().c_str());
        return;
      }
      const fusion::io::OdometryRecord o = fr::OdometryFromMsg(*odom_);
      pose = o.pose;
      velocity = {o.v_mps, o.omega_radps};
    } else {
      const auto T = Lookup(options_.map_frame, options_.base_frame, ros::Time(0));
      if (!T) return;
      pose = fr::PlanarPose(*T);
      if (odom_) velocity = {odom_->twist.twist.linear.x, odom_->twist.twist.angular.z};
    }
    if (!Watch()) return;
    const fusion::io::ScanRecord scan = fr::ScanFromMsg(*m);
    const double period_s = options_.live.navigator.dwa.control_period_s;
    // A control tick when a control period has passed (with a tenth of slack for jitter).
    const bool plan_now = pipeline_.has_goal() &&
                          (!last_plan_ns_ || fusion::NsToSeconds(scan.t_ns - *last_plan_ns_) >= 0.9 * period_s);
    fusion::pipeline::ScanTick tick;
    try {
      tick = pipeline_.OnScan(scan, *T_base_laser_, pose, velocity, plan_now);
    } catch (const fusion::Error& e) {
      ROS_ERROR_THROTTLE(2.0, "fusion_node: %s", e.what());
      PublishCommand(fusion::plan::Velocity{}, m->header.stamp);
      return;
    }
    if (tick.planned) {  // the command first: it is what the robot waits for
      last_plan_ns_ = scan.t_ns;
      PublishCommand(tick.plan.command, m->header.stamp);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      if (tick_ms_.size() < kTicksKept) tick_ms_.push_back(ms);
      else tick_ms_[ticks_ % kTicksKept] = ms;  // a ring: a node that runs for days keeps bounded memory
      max_tick_ms_ = std::max(max_tick_ms_, ms);
      ++ticks_;
    }
    camera_scan_pub_.publish(fr::ScanToMsg(tick.camera_scan, m->header.frame_id, "camera_scan"));
    fused_scan_pub_.publish(fr::ScanToMsg(tick.fused_scan, m->header.frame_id, "fused_scan"));
    if (tracks_pub_) {
      std::vector<fusion::io::TrackRecord> confirmed;
      for (const fusion::track::Track& t : tick.tracks)
        if (t.confirmed()) confirmed.push_back(fusion::track::ToRecord(t));
      try {
        tracks_pub_.publish(fr::TracksToMsg(confirmed, m->header.stamp, PoseFrame(), "tracks"));
      } catch (const fusion::Error& e) {
        ROS_ERROR_THROTTLE(5.0, "fusion_node: %s", e.what());
      }
    }
    if (tick.planned && !tick.plan.event.empty())
      ROS_INFO("fusion_node: %s: %s", fusion::plan::ToString(tick.plan.state), tick.plan.event.c_str());
  }

  void PublishCostmap() {
    if (!pipeline_.costmap()) return;
    costmap_pub_.publish(fr::GridToMsg(pipeline_.FusedGrid(), ros::Time::now(), PoseFrame()));
  }

  fr::NodeOptions options_;
  fusion::pipeline::RobotPipeline pipeline_;
  std::vector<fusion::CameraModel> pipeline_model_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  ros::CallbackQueue depth_queue_;  // depth images, served by depth_spinner_
  std::unique_ptr<ros::AsyncSpinner> depth_spinner_;
  // Guards what the depth thread shares with the main one: watchdog_, depth_[i].index,
  // pipeline_model_, odom_.
  std::mutex shared_mutex_;
  fusion::pipeline::SensorWatchdog watchdog_;
  std::vector<DepthInput> depth_;
  ros::Publisher cmd_pub_, cmd_stamped_pub_, camera_scan_pub_, fused_scan_pub_, costmap_pub_, tracks_pub_;
  ros::Subscriber scan_sub_, odom_sub_, goal_sub_, map_sub_;
  ros::Timer watch_timer_, costmap_timer_;
  nav_msgs::Odometry::ConstPtr odom_;
  geometry_msgs::PoseStamped::ConstPtr pending_goal_;  // a goal that came before the first pose
  std::string odom_frame_, laser_frame_;
  std::optional<fusion::Isometry3> T_base_laser_;
  std::optional<fusion::TimeNs> last_plan_ns_;
  fusion::plan::Velocity last_command_;
  static constexpr std::size_t kTicksKept = 36000;  // an hour at 10 Hz
  std::vector<double> tick_ms_;  // per control tick: the scan callback's time until cmd_vel went out
  std::size_t ticks_ = 0;
  double max_tick_ms_ = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "fusion_node");
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << "fusion_node: the fusion toolkit live on a ROS 1 robot.\n"
                   "Parameters (private, ~name; defaults as the CLI tools): scan_topic, depth_topics, odom_topic,\n"
                   "goal_topic, pose_source (odom|tf), map_frame, base_frame, map_topic (static map,\n"
                   "nav_msgs/OccupancyGrid), map_file (map_server YAML), scan_timeout, depth_timeout,\n"
                   "min_height, max_height, max_age, range_min, range_max, min_support, edge_jump, resolution,\n"
                   "window, local_window, background_replan, costmap_period, unknown_is_obstacle, and fusion-plan's plan.yaml sections dwa/,\n"
                   "global/, oscillation/, navigator/.\n"
                   "Example:\n"
                   "  fusion_node _depth_topics:='[cam_left/depth/image_rect_raw, cam_right/depth/image_rect_raw]' \\\n"
                   "      _dwa/v_max_mps:=0.4 _scan_timeout:=0.5 _map_topic:=map\n"
                   "Publishes cmd_vel, cmd_vel_stamped, camera_scan, fused_scan, costmap, tracks.\n"
                   "Exit codes: 0 shut down, 2 invalid parameters, 1 internal error.\n";
      return 0;
    }
  }
  return fusion::io::RunTool("fusion_node", [&] {
    ros::NodeHandle nh, pnh("~");
    XmlRpc::XmlRpcValue params;
    YAML::Node yaml;
    if (ros::param::get(pnh.getNamespace(), params)) yaml = fr::YamlFromXmlRpc(params);
    const fr::NodeOptions options = fr::ReadNodeOptions(yaml, "parameter server " + pnh.getNamespace());
    FusionNode node(nh, options);
    ros::spin();
    return 0;
  });
}
