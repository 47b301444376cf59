#pragma once
// Conversions between ROS 1 messages and the records of the log-directory contract
// (fusion/io/streams.hpp, rig.hpp, map.hpp). This is the one adapter file where ROS types meet
// ours; everything else of the toolkit speaks Eigen and io records.
//
// Conventions (REP 103 / REP 105 / REP 118, and the log contract):
//  * time: integer nanoseconds <-> ros::Time (unsigned: a negative log time cannot be a ROS
//    time and is an Error naming `where`);
//  * depth: 16UC1 is millimetres (REP 118), 32FC1 metres; both become 16-bit values of the
//    stream's depth_scale (metres per unit), 0 = no measurement;
//  * frames: a camera's optical frame (z forward, x right, y down) and a laser frame (x along
//    angle 0) are the same in ROS and in the rig contract, so sensor frames map one to one.
//
// Every function that reads a message takes `where` ("bag.bag: /topic #12") for its one-line
// Error (kInvalidInput) on a message the contract cannot hold.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Transform.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/PointCloud2.h>

#include <opencv2/core/mat.hpp>
#include <string>

#include "fusion/core/camera.hpp"
#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::ros {

/// The depth scale of REP 118's 16UC1 depth images: millimetres.
constexpr double kRosDepthScale16U = 0.001;

// ---- time ----------------------------------------------------------------------------------
/// The latest time a ros::Time holds (uint32 seconds + nanoseconds: early 2106), nanoseconds.
constexpr TimeNs kMaxRosTimeNs = TimeNs{4294967295} * 1000000000 + 999999999;
/// Log nanoseconds -> ros::Time; Error naming `where` when t_ns is negative or after kMaxRosTimeNs
/// (a valid int64 timestamp such as INT64_MAX made ros::Time throw, an internal error).
::ros::Time ToRosTime(TimeNs t_ns, const std::string& where);
TimeNs FromRosTime(const ::ros::Time& t);

// ---- images ----------------------------------------------------------------------------------
/// mono8 -> CV_8UC1; bgr8 -> CV_8UC3; rgb8 -> CV_8UC3 in BGR order. Other encodings, a step
/// smaller than a row or a data size that does not match are Errors naming `where`.
cv::Mat CameraImageFromMsg(const sensor_msgs::Image& msg, const std::string& where);

struct DepthConversion {
  cv::Mat depth;                 ///< CV_16UC1, value x depth_scale = metres, 0 = none
  std::size_t out_of_range = 0;  ///< pixels whose depth did not fit in 16 bits (set to 0)
};
/// 16UC1 (millimetres) or 32FC1 (metres; nan/inf/<=0 = none) -> 16-bit at `depth_scale_m`
/// (metres per unit, > 0). Big-endian payloads are swapped. Errors as CameraImageFromMsg.
DepthConversion DepthImageFromMsg(const sensor_msgs::Image& msg, double depth_scale_m,
                                  const std::string& where);

/// image_transport's compressedDepth (compressed_depth_image_transport, PNG): `data` is a
/// 12-byte ConfigHeader (int32 format, float depthParam[2], host order) followed by a PNG.
///  * "16UC1; compressedDepth[ png]": the PNG holds the 16-bit millimetres as they were;
///  * "32FC1; compressedDepth[ png]": the PNG holds quantised inverse depth q (0 = none), and
///    depth = depthParam[0] / (q - depthParam[1]) metres, exactly as the plugin decodes it.
/// Either becomes 16-bit at `depth_scale_m`, as DepthImageFromMsg. The PNG's size is checked
/// before it is decoded (at most kMaxCompressedDepthPixels). "compressedDepth rvl", another
/// encoding, a short or corrupt payload are Errors naming `where`.
DepthConversion DepthImageFromCompressedMsg(const sensor_msgs::CompressedImage& msg, double depth_scale_m,
                                            const std::string& where);
/// The largest compressedDepth image decoded (a PNG header claiming more is an Error, not an
/// allocation): 4096 x 4096 pixels, 32 MiB at 16 bits.
constexpr std::size_t kMaxCompressedDepthPixels = 4096u * 4096u;
/// The size of compressed_depth_image_transport's ConfigHeader before the PNG.
constexpr std::size_t kCompressedDepthHeaderBytes = 12;

/// CV_8UC1 -> mono8, CV_8UC3 (BGR) -> bgr8.
sensor_msgs::Image CameraImageToMsg(const cv::Mat& image, const ::ros::Time& stamp,
                                    const std::string& frame_id);
/// CV_16UC1 depth at `depth_scale_m` -> 16UC1 (copied) when depth_scale_m is REP 118's
/// 0.001, else 32FC1 in metres with NaN where there is no measurement (REP 118).
sensor_msgs::Image DepthImageToMsg(const cv::Mat& depth16, double depth_scale_m, const ::ros::Time& stamp,
                                   const std::string& frame_id);

// ---- camera intrinsics -----------------------------------------------------------------------
/// K, D and distortion_model -> CameraModel: plumb_bob (4 or 5 coefficients) and RealSense's
/// brown_conrady (5) -> radtan, rational_polynomial (8) -> rational_polynomial (radtan when its
/// k4..k6 are zero), equidistant (4) -> equidistant, inverse_brown_conrady (5) ->
/// inverse_brown_conrady, all-zero coefficients -> none. Model names are compared in snake case,
/// so librealsense's "Inverse Brown Conrady" is read too. Binning or a region of interest, a K
/// with skew, an unknown model or a wrong coefficient count are Errors naming `where`.
CameraModel CameraModelFromMsg(const sensor_msgs::CameraInfo& msg, const std::string& where);
/// The inverse: none and radtan -> plumb_bob (5 coefficients), equidistant -> equidistant,
/// rational_polynomial (8), inverse_brown_conrady (5);
/// R = I and P = [K | 0] (a monocular, unrectified camera).
sensor_msgs::CameraInfo CameraInfoToMsg(const CameraModel& camera, const ::ros::Time& stamp,
                                        const std::string& frame_id);

// ---- scans, poses, velocities ---------------------------------------------------------------
/// Ranges are copied bit for bit (float).
io::ScanRecord ScanFromMsg(const sensor_msgs::LaserScan& msg);
/// scan_time, time_increment and intensities (bit for bit), the scan stream's extra.csv row.
/// Intensities whose count is neither 0 nor the beam count are an Error naming `where`.
io::ScanExtraRecord ScanExtraFromMsg(const sensor_msgs::LaserScan& msg, const std::string& where);
/// `extra`, when given, fills scan_time, time_increment and intensities (else 0 and none).
sensor_msgs::LaserScan ScanToMsg(const io::ScanRecord& scan, const std::string& frame_id, const std::string& where,
                                 const io::ScanExtraRecord* extra = nullptr);

/// Planar pose (x, y, yaw of the orientation) and body velocities (twist.linear.x, angular.z:
/// nav_msgs/Odometry's twist is in child_frame_id, i.e. base_link).
io::OdometryRecord OdometryFromMsg(const nav_msgs::Odometry& msg);
nav_msgs::Odometry OdometryToMsg(const io::OdometryRecord& odom, const std::string& odom_frame,
                                 const std::string& base_frame, const std::string& where);

io::PoseRecord PoseFromMsg(const geometry_msgs::PoseStamped& msg);
geometry_msgs::PoseStamped PoseToMsg(const io::PoseRecord& pose, const std::string& map_frame,
                                     const std::string& where);

/// geometry_msgs/Twist carries no time: the caller gives it (the bag's receive time).
io::CmdVelRecord CmdVelFromMsg(const geometry_msgs::Twist& msg, TimeNs t_ns);
geometry_msgs::Twist CmdVelToMsg(const io::CmdVelRecord& cmd);

// ---- tracks ---------------------------------------------------------------------------------
/// One update of the tracks stream (the records of one timestamp) as sensor_msgs/PointCloud2:
/// one point per track (height 1, little-endian, dense), FLOAT64 fields x, y, z (0), vx, vy,
/// radius and the covariance's upper triangle cov_xx, cov_xy, cov_xvx, cov_xvy, cov_yy, cov_yvx,
/// cov_yvy, cov_vxvx, cov_vxvy, cov_vyvy (the tracks stream's columns and units), UINT32 id, UINT8
/// moving and confirmed (0/1). RViz's PointCloud2 display draws it (colour by `moving` or `vx`).
/// Values are copied bit for bit; an id outside 0..2^32-1 or records of different timestamps are
/// an Error naming `where`.
sensor_msgs::PointCloud2 TracksToMsg(const std::vector<io::TrackRecord>& tracks, const ::ros::Time& stamp,
                                     const std::string& frame_id, const std::string& where);
/// Reads TracksToMsg's layout (fields in any order and offset; other fields ignored); t_ns from
/// the header stamp. A missing field or one of another type, a data size that is not
/// width x height x point_step, a big-endian cloud, or a value the tracks stream forbids (NaN,
/// negative radius) is an Error naming `where` and the field.
std::vector<io::TrackRecord> TracksFromMsg(const sensor_msgs::PointCloud2& msg, const std::string& where);

// ---- maps and transforms --------------------------------------------------------------------
/// Same cell layout on both sides (row 0 at origin.y, row-major, -1 unknown, 0..100). The
/// origin's roll and pitch must be zero (a planar map): Error naming `where` otherwise.
io::OccupancyGrid GridFromMsg(const nav_msgs::OccupancyGrid& msg, const std::string& where);
nav_msgs::OccupancyGrid GridToMsg(const io::OccupancyGrid& grid, const ::ros::Time& stamp,
                                  const std::string& frame_id);

Isometry3 IsometryFromMsg(const geometry_msgs::Transform& msg);
geometry_msgs::Transform IsometryToMsg(const Isometry3& T);
/// Planar part of a 3D pose: x, y and the yaw of its rotation (REP 103: z up).
Pose2 PlanarPose(const Isometry3& T);

}  // namespace fusion::ros
