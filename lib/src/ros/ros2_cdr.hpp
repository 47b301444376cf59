#pragma once
// ROS 2 CDR <-> the ROS 1 message structs the conversions of convert.hpp take. The fields of
// these types are the same in ROS 1 and ROS 2 except std_msgs/Header (ROS 2 has no seq) and
// the time type (ROS 2: int32 sec, uint32 nanosec); CameraInfo's D/K/R/P are ROS 2's d/k/r/p.
// One field list per type (Visit) serves both directions.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>

#include <string>
#include <string_view>
#include <type_traits>

#include "fusion/rosbag2/cdr.hpp"
#include "fusion/rosbag2/ros2msg.hpp"

namespace fusion::ros::internal {

// Every element of a sequence of messages takes at least 4 bytes of CDR in the types here, so a
// count is checked against the bytes left / 4 before the vector is sized.
constexpr std::size_t kMinCdrStructBytes = 4;

class CdrIn {
 public:
  CdrIn(std::string_view data, const std::string& where)
      : r_(reinterpret_cast<const std::uint8_t*>(data.data()), data.size(), where) {}
  template <typename T>
  std::enable_if_t<std::is_arithmetic_v<T>> operator()(T& v) { v = r_.Read<T>(); }
  void operator()(std::string& s) { s = r_.ReadString(); }
  template <typename T, std::size_t N>
  void operator()(boost::array<T, N>& a) { r_.ReadArray(a.data(), N); }
  template <typename T>
  void operator()(std::vector<T>& v) {
    if constexpr (std::is_arithmetic_v<T>) {
      v.resize(r_.ReadCount(sizeof(T)));
      r_.ReadArray(v.data(), v.size());
    } else {
      v.resize(r_.ReadCount(kMinCdrStructBytes));
      for (auto& e : v) Visit(*this, e);
    }
  }
  void Time(::ros::Time& t) {
    const auto sec = r_.Read<std::int32_t>();
    const auto nsec = r_.Read<std::uint32_t>();
    if (sec < 0 || nsec >= 1000000000u)
      throw InputError(r_.where() + ": time " + std::to_string(sec) + " s " + std::to_string(nsec) +
                       " ns is before 1970 or not normalised");
    t.sec = static_cast<std::uint32_t>(sec);
    t.nsec = nsec;
  }

 private:
  rosbag2::CdrReader r_;
};

// Takes the message by non-const reference only to share Visit with CdrIn; it reads it only.
class CdrOut {
 public:
  template <typename T>
  std::enable_if_t<std::is_arithmetic_v<T>> operator()(T& v) { w_.Write<T>(v); }
  void operator()(std::string& s) { w_.WriteString(s); }
  template <typename T, std::size_t N>
  void operator()(boost::array<T, N>& a) { w_.WriteArray(a.data(), N); }
  template <typename T>
  void operator()(std::vector<T>& v) {
    w_.WriteCount(v.size());
    if constexpr (std::is_arithmetic_v<T>) w_.WriteArray(v.data(), v.size());
    else
      for (auto& e : v) Visit(*this, e);
  }
  void Time(::ros::Time& t) {
    w_.Write<std::int32_t>(static_cast<std::int32_t>(t.sec));
    w_.Write<std::uint32_t>(t.nsec);
  }
  std::string Take() { return w_.Take(); }

 private:
  rosbag2::CdrWriter w_;
};

template <class A> void Visit(A& a, std_msgs::Header& m) { a.Time(m.stamp); a(m.frame_id); }
template <class A> void Visit(A& a, geometry_msgs::Point& m) { a(m.x); a(m.y); a(m.z); }
template <class A> void Visit(A& a, geometry_msgs::Vector3& m) { a(m.x); a(m.y); a(m.z); }
template <class A> void Visit(A& a, geometry_msgs::Quaternion& m) { a(m.x); a(m.y); a(m.z); a(m.w); }
template <class A> void Visit(A& a, geometry_msgs::Pose& m) { Visit(a, m.position); Visit(a, m.orientation); }
template <class A> void Visit(A& a, geometry_msgs::PoseWithCovariance& m) { Visit(a, m.pose); a(m.covariance); }
template <class A> void Visit(A& a, geometry_msgs::PoseStamped& m) { Visit(a, m.header); Visit(a, m.pose); }
template <class A> void Visit(A& a, geometry_msgs::Twist& m) { Visit(a, m.linear); Visit(a, m.angular); }
template <class A> void Visit(A& a, geometry_msgs::TwistWithCovariance& m) { Visit(a, m.twist); a(m.covariance); }
template <class A> void Visit(A& a, geometry_msgs::TwistStamped& m) { Visit(a, m.header); Visit(a, m.twist); }
template <class A> void Visit(A& a, geometry_msgs::Transform& m) { Visit(a, m.translation); Visit(a, m.rotation); }
template <class A> void Visit(A& a, geometry_msgs::TransformStamped& m) {
  Visit(a, m.header); a(m.child_frame_id); Visit(a, m.transform);
}
template <class A> void Visit(A& a, tf2_msgs::TFMessage& m) { a(m.transforms); }
template <class A> void Visit(A& a, sensor_msgs::Image& m) {
  Visit(a, m.header); a(m.height); a(m.width); a(m.encoding); a(m.is_bigendian); a(m.step); a(m.data);
}
template <class A> void Visit(A& a, sensor_msgs::CompressedImage& m) { Visit(a, m.header); a(m.format); a(m.data); }
template <class A> void Visit(A& a, sensor_msgs::RegionOfInterest& m) {
  a(m.x_offset); a(m.y_offset); a(m.height); a(m.width); a(m.do_rectify);
}
template <class A> void Visit(A& a, sensor_msgs::CameraInfo& m) {
  Visit(a, m.header); a(m.height); a(m.width); a(m.distortion_model); a(m.D); a(m.K); a(m.R); a(m.P);
  a(m.binning_x); a(m.binning_y); Visit(a, m.roi);
}
template <class A> void Visit(A& a, sensor_msgs::LaserScan& m) {
  Visit(a, m.header); a(m.angle_min); a(m.angle_max); a(m.angle_increment); a(m.time_increment); a(m.scan_time);
  a(m.range_min); a(m.range_max); a(m.ranges); a(m.intensities);
}
template <class A> void Visit(A& a, nav_msgs::Odometry& m) {
  Visit(a, m.header); a(m.child_frame_id); Visit(a, m.pose); Visit(a, m.twist);
}
template <class A> void Visit(A& a, nav_msgs::MapMetaData& m) {
  a.Time(m.map_load_time); a(m.resolution); a(m.width); a(m.height); Visit(a, m.origin);
}
template <class A> void Visit(A& a, nav_msgs::OccupancyGrid& m) { Visit(a, m.header); Visit(a, m.info); a(m.data); }

/// The ROS 2 name of a ROS 1 message type: sensor_msgs::Image -> "sensor_msgs/msg/Image".
template <class M>
std::string Ros2TypeOf() {
  return rosbag2::Ros2TypeName(::ros::message_traits::datatype<M>());
}

/// Decodes CDR into `msg`; Error (kInvalidInput) naming `where` when the data does not hold the
/// type.
template <class M>
void DecodeCdr(std::string_view data, const std::string& where, M* msg) {
  CdrIn in(data, where);
  Visit(in, *msg);
}

template <class M>
std::string EncodeCdr(const M& msg) {
  CdrOut out;
  Visit(out, const_cast<M&>(msg));  // CdrOut only reads
  return out.Take();
}

}  // namespace fusion::ros::internal
