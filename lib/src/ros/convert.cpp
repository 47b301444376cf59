#include "fusion/ros/convert.hpp"

#include <sensor_msgs/image_encodings.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fusion/core/error.hpp"

namespace fusion::ros {
namespace enc = sensor_msgs::image_encodings;

namespace {

// The host's byte order as ROS spells it (Image.is_bigendian).
bool HostIsBigEndian() {
  const std::uint16_t probe = 1;
  std::uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 0;
}

// Checks the geometry of an image message for `elem_bytes` bytes per pixel and returns a Mat
// header over its data (no copy; the caller copies).
cv::Mat MatOver(const sensor_msgs::Image& msg, int cv_type, std::size_t pixel_bytes, const std::string& where) {
  if (msg.width == 0 || msg.height == 0) throw InputError(where + ": empty image (" + std::to_string(msg.width) + "x" + std::to_string(msg.height) + ")");
  // OpenCV's sizes are int: a width or height of 2^31 cannot even be described.
  if (msg.width > static_cast<std::uint32_t>(std::numeric_limits<int>::max()) ||
      msg.height > static_cast<std::uint32_t>(std::numeric_limits<int>::max()))
    throw InputError(where + ": image of " + std::to_string(msg.width) + "x" + std::to_string(msg.height) +
                     " pixels is larger than any image can be");
  const std::size_t row_bytes = static_cast<std::size_t>(msg.width) * pixel_bytes;
  if (msg.step < row_bytes)
    throw InputError(where + ": step " + std::to_string(msg.step) + " is smaller than a row of " + std::to_string(msg.width) + " " + msg.encoding + " pixels");
  if (msg.data.size() < static_cast<std::size_t>(msg.step) * msg.height)
    throw InputError(where + ": data holds " + std::to_string(msg.data.size()) + " bytes, step x height = " +
                     std::to_string(static_cast<std::size_t>(msg.step) * msg.height));
  return cv::Mat(static_cast<int>(msg.height), static_cast<int>(msg.width), cv_type,
                 const_cast<std::uint8_t*>(msg.data.data()), msg.step);
}

void FillImageHeader(sensor_msgs::Image* msg, const cv::Mat& image, const std::string& encoding,
                     const ::ros::Time& stamp, const std::string& frame_id) {
  msg->header.stamp = stamp;
  msg->header.frame_id = frame_id;
  msg->height = static_cast<std::uint32_t>(image.rows);
  msg->width = static_cast<std::uint32_t>(image.cols);
  msg->encoding = encoding;
  msg->is_bigendian = HostIsBigEndian() ? 1 : 0;
  msg->step = static_cast<std::uint32_t>(image.cols * image.elemSize());
  msg->data.resize(static_cast<std::size_t>(msg->step) * image.rows);
  for (int r = 0; r < image.rows; ++r)
    std::memcpy(msg->data.data() + static_cast<std::size_t>(r) * msg->step, image.ptr(r), msg->step);
}

// A depth in units of the written 16-bit image (already rounded): 0 and counted when it does
// not fit in 16 bits.
std::uint16_t DepthUnits(double units, std::size_t* out_of_range) {
  if (units > 65535.0) {
    ++*out_of_range;
    return 0;
  }
  return static_cast<std::uint16_t>(units);
}

double YawOf(const Eigen::Quaterniond& q) {
  return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()), 1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

geometry_msgs::Quaternion YawQuaternion(double yaw_rad) {
  geometry_msgs::Quaternion q;
  q.x = 0.0;
  q.y = 0.0;
  q.z = std::sin(0.5 * yaw_rad);
  q.w = std::cos(0.5 * yaw_rad);
  return q;
}

Eigen::Quaterniond QuaternionFromMsg(const geometry_msgs::Quaternion& q) {
  Eigen::Quaterniond e(q.w, q.x, q.y, q.z);
  const double n = e.norm();
  // An all-zero quaternion (an unset orientation) is the identity, as tf2 treats it.
  if (n < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(e.coeffs() / n);
}

}  // namespace

::ros::Time ToRosTime(TimeNs t_ns, const std::string& where) {
  if (t_ns < 0) throw InputError(where + ": timestamp " + std::to_string(t_ns) + " ns is negative; a ROS time cannot hold it");
  if (t_ns > kMaxRosTimeNs)
    throw InputError(where + ": timestamp " + std::to_string(t_ns) + " ns is after " +
                     std::to_string(kMaxRosTimeNs) + ", the latest a ROS time holds (32-bit seconds)");
  ::ros::Time t;
  t.fromNSec(static_cast<std::uint64_t>(t_ns));
  return t;
}

TimeNs FromRosTime(const ::ros::Time& t) { return static_cast<TimeNs>(t.toNSec()); }

cv::Mat CameraImageFromMsg(const sensor_msgs::Image& msg, const std::string& where) {
  if (msg.encoding == enc::MONO8) return MatOver(msg, CV_8UC1, 1, where).clone();
  if (msg.encoding == enc::BGR8) return MatOver(msg, CV_8UC3, 3, where).clone();
  if (msg.encoding == enc::RGB8) {
    cv::Mat bgr;
    cv::cvtColor(MatOver(msg, CV_8UC3, 3, where), bgr, cv::COLOR_RGB2BGR);
    return bgr;
  }
  throw InputError(where + ": image encoding '" + msg.encoding + "' is not supported for a camera stream (mono8, bgr8, rgb8)");
}

DepthConversion DepthImageFromMsg(const sensor_msgs::Image& msg, double depth_scale_m, const std::string& where) {
  FUSION_CHECK(depth_scale_m > 0.0, "depth_scale must be positive");
  const bool swap = (msg.is_bigendian != 0) != HostIsBigEndian();
  DepthConversion out;
  if (msg.encoding == enc::TYPE_16UC1 || msg.encoding == enc::MONO16) {
    const cv::Mat src = MatOver(msg, CV_16UC1, 2, where);  // the size checked against the data first
    out.depth.create(src.rows, src.cols, CV_16UC1);
    const bool same_scale = depth_scale_m == kRosDepthScale16U;
    if (same_scale && !swap) {  // the usual case: millimetres in host order, a plain copy
      src.copyTo(out.depth);
      return out;
    }
    const double factor = kRosDepthScale16U / depth_scale_m;
    for (int r = 0; r < src.rows; ++r) {
      const std::uint16_t* s = src.ptr<std::uint16_t>(r);
      std::uint16_t* d = out.depth.ptr<std::uint16_t>(r);
      for (int c = 0; c < src.cols; ++c) {
        std::uint16_t v = s[c];
        if (swap) v = static_cast<std::uint16_t>((v >> 8) | (v << 8));
        if (same_scale || v == 0) {
          d[c] = v;
          continue;
        }
        d[c] = DepthUnits(std::round(v * factor), &out.out_of_range);
      }
    }
    return out;
  }
  if (msg.encoding == enc::TYPE_32FC1) {
    const cv::Mat src = MatOver(msg, CV_32FC1, 4, where);
    out.depth.create(src.rows, src.cols, CV_16UC1);
    for (int r = 0; r < src.rows; ++r) {
      const std::uint8_t* s = src.ptr<std::uint8_t>(r);
      std::uint16_t* d = out.depth.ptr<std::uint16_t>(r);
      for (int c = 0; c < src.cols; ++c) {
        std::uint8_t b[4];
        std::memcpy(b, s + 4 * c, 4);
        if (swap) {
          std::swap(b[0], b[3]);
          std::swap(b[1], b[2]);
        }
        float m = 0.0f;
        std::memcpy(&m, b, 4);
        if (!std::isfinite(m) || m <= 0.0f) {
          d[c] = 0;
          continue;
        }
        d[c] = DepthUnits(std::round(static_cast<double>(m) / depth_scale_m), &out.out_of_range);
      }
    }
    return out;
  }
  throw InputError(where + ": image encoding '" + msg.encoding + "' is not supported for a depth stream (16UC1, 32FC1)");
}

DepthConversion DepthImageFromCompressedMsg(const sensor_msgs::CompressedImage& msg, double depth_scale_m,
                                            const std::string& where) {
  FUSION_CHECK(depth_scale_m > 0.0, "depth_scale must be positive");
  const auto semi = msg.format.find(';');
  const std::string encoding = msg.format.substr(0, semi);
  std::string compression = semi == std::string::npos ? std::string() : msg.format.substr(semi + 1);
  while (!compression.empty() && compression.front() == ' ') compression.erase(compression.begin());
  if (compression != "compressedDepth" && compression != "compressedDepth png")
    throw InputError(where + ": CompressedImage format '" + msg.format +
                     "' is not image_transport's compressedDepth PNG (\"16UC1; compressedDepth png\" or \"32FC1; ...\")");
  const bool is16 = encoding == enc::TYPE_16UC1 || encoding == enc::MONO16;
  if (!is16 && encoding != enc::TYPE_32FC1)
    throw InputError(where + ": compressedDepth of encoding '" + encoding + "' is not supported (16UC1, 32FC1)");
  // PNG signature (8) + IHDR length and type (8) + width (4) + height (4), after the header.
  constexpr std::size_t kPngSizeEnd = 24;
  if (msg.data.size() < kCompressedDepthHeaderBytes + kPngSizeEnd)
    throw InputError(where + ": compressedDepth payload of " + std::to_string(msg.data.size()) + " bytes is too short");
  const std::uint8_t* png = msg.data.data() + kCompressedDepthHeaderBytes;
  static const std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::memcmp(png, kSignature, 8) != 0 || std::memcmp(png + 12, "IHDR", 4) != 0)
    throw InputError(where + ": compressedDepth payload is not a PNG after its 12-byte header");
  auto be32 = [](const std::uint8_t* p) {
    return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
  };
  const std::uint64_t w = be32(png + 16), h = be32(png + 20);
  if (w == 0 || h == 0 || w * h > kMaxCompressedDepthPixels)
    throw InputError(where + ": compressedDepth PNG claims " + std::to_string(w) + "x" + std::to_string(h) +
                     " pixels (at most " + std::to_string(kMaxCompressedDepthPixels) + ")");
  float quant[2];
  std::memcpy(quant, msg.data.data() + 4, sizeof quant);
  const cv::Mat bytes(1, static_cast<int>(msg.data.size() - kCompressedDepthHeaderBytes), CV_8UC1, const_cast<std::uint8_t*>(png));
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(where + ": compressedDepth PNG cannot be decoded (" + e.what() + ")");
  }
  if (decoded.empty() || decoded.type() != CV_16UC1)
    throw InputError(where + ": compressedDepth PNG is not a readable 16-bit gray image");
  DepthConversion out;
  out.depth.create(decoded.rows, decoded.cols, CV_16UC1);
  const double factor = kRosDepthScale16U / depth_scale_m;
  for (int r = 0; r < decoded.rows; ++r) {
    const std::uint16_t* q = decoded.ptr<std::uint16_t>(r);
    std::uint16_t* d = out.depth.ptr<std::uint16_t>(r);
    for (int c = 0; c < decoded.cols; ++c) {
      if (q[c] == 0) {
        d[c] = 0;
        continue;
      }
      double units;
      if (is16) {
        units = depth_scale_m == kRosDepthScale16U ? q[c] : std::round(q[c] * factor);
      } else {
        // The plugin's decoder, in float as it computes: depthQuantA / (q - depthQuantB).
        const float metres = quant[0] / (static_cast<float>(q[c]) - quant[1]);
        if (!std::isfinite(metres) || metres <= 0.0f) {
          d[c] = 0;
          continue;
        }
        units = std::round(static_cast<double>(metres) / depth_scale_m);
      }
      d[c] = DepthUnits(units, &out.out_of_range);
    }
  }
  return out;
}

sensor_msgs::Image CameraImageToMsg(const cv::Mat& image, const ::ros::Time& stamp, const std::string& frame_id) {
  FUSION_CHECK(image.type() == CV_8UC1 || image.type() == CV_8UC3, "camera images are 8-bit gray or BGR");
  sensor_msgs::Image msg;
  FillImageHeader(&msg, image, image.type() == CV_8UC1 ? enc::MONO8 : enc::BGR8, stamp, frame_id);
  return msg;
}

sensor_msgs::Image DepthImageToMsg(const cv::Mat& depth16, double depth_scale_m, const ::ros::Time& stamp,
                                   const std::string& frame_id) {
  FUSION_CHECK(depth16.type() == CV_16UC1, "depth images are 16-bit");
  FUSION_CHECK(depth_scale_m > 0.0, "depth_scale must be positive");
  sensor_msgs::Image msg;
  if (depth_scale_m == kRosDepthScale16U) {
    FillImageHeader(&msg, depth16, enc::TYPE_16UC1, stamp, frame_id);
    return msg;
  }
  cv::Mat metres(depth16.size(), CV_32FC1);
  for (int r = 0; r < depth16.rows; ++r) {
    const std::uint16_t* s = depth16.ptr<std::uint16_t>(r);
    float* d = metres.ptr<float>(r);
    for (int c = 0; c < depth16.cols; ++c)
      d[c] = s[c] == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(s[c] * depth_scale_m);
  }
  FillImageHeader(&msg, metres, enc::TYPE_32FC1, stamp, frame_id);
  return msg;
}

CameraModel CameraModelFromMsg(const sensor_msgs::CameraInfo& msg, const std::string& where) {
  if (msg.width == 0 || msg.height == 0) throw InputError(where + ": camera_info has no image size");
  if (msg.binning_x > 1 || msg.binning_y > 1)
    throw InputError(where + ": camera_info with binning is not supported");
  const bool full_roi = (msg.roi.width == 0 && msg.roi.height == 0) ||
                        (msg.roi.x_offset == 0 && msg.roi.y_offset == 0 && msg.roi.width == msg.width &&
                         msg.roi.height == msg.height);
  if (!full_roi) throw InputError(where + ": camera_info with a region of interest is not supported");
  const auto& K = msg.K;
  if (!(K[0] > 0.0 && K[4] > 0.0) || K[1] != 0.0 || K[3] != 0.0 || K[6] != 0.0 || K[7] != 0.0 || K[8] != 1.0)
    throw InputError(where + ": camera_info K is not a pinhole matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  CameraModel cam;
  cam.width = static_cast<int>(msg.width);
  cam.height = static_cast<int>(msg.height);
  cam.fx = K[0];
  cam.cx = K[2];
  cam.fy = K[4];
  cam.cy = K[5];
  const auto& D = msg.D;
  const bool all_zero = std::all_of(D.begin(), D.end(), [](double d) { return d == 0.0; });
  // librealsense's own bag recorder writes its model names spelled out ("Inverse Brown Conrady");
  // realsense2_camera and ROS write snake case: compare in snake case.
  std::string model;
  for (char c : msg.distortion_model) model += c == ' ' ? '_' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const bool known = model.empty() || model == "none" || model == "plumb_bob" || model == "rational_polynomial" ||
                     model == "equidistant" || model == "brown_conrady" || model == "inverse_brown_conrady";
  if (!known)
    throw InputError(where + ": distortion model '" + msg.distortion_model +
                     "' is not supported (plumb_bob, rational_polynomial, equidistant, brown_conrady, inverse_brown_conrady)");
  if (all_zero) {
    cam.distortion = DistortionModel::kNone;
    return cam;
  }
  if (model.empty() || model == "none")
    throw InputError(where + ": camera_info has distortion coefficients but no distortion_model");
  DistortionModel dm = *ParseDistortionModel(model);
  // rational_polynomial with k4..k6 = 0 is plumb_bob written with 8 numbers.
  if (dm == DistortionModel::kRationalPolynomial && D.size() == 8 &&
      std::all_of(D.begin() + 5, D.end(), [](double d) { return d == 0.0; }))
    dm = DistortionModel::kRadTan;
  // plumb_bob and brown_conrady: 4 or 5; realsense2_camera writes 5 for every model.
  const std::size_t expected = dm == DistortionModel::kRationalPolynomial ? 8 : (dm == DistortionModel::kEquidistant ? 4 : 5);
  const bool count_ok = D.size() == expected || (dm == DistortionModel::kRadTan && (D.size() == 4 || D.size() == 8));
  if (!count_ok)
    throw InputError(where + ": " + msg.distortion_model + " distortion needs " + std::to_string(expected) +
                     " coefficients, got " + std::to_string(D.size()));
  cam.distortion = dm;
  for (std::size_t i = 0; i < std::min<std::size_t>(dm == DistortionModel::kRadTan ? 5 : expected, D.size()); ++i) cam.coeffs[i] = D[i];
  return cam;
}

sensor_msgs::CameraInfo CameraInfoToMsg(const CameraModel& camera, const ::ros::Time& stamp, const std::string& frame_id) {
  sensor_msgs::CameraInfo msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame_id;
  msg.width = static_cast<std::uint32_t>(camera.width);
  msg.height = static_cast<std::uint32_t>(camera.height);
  switch (camera.distortion) {
    case DistortionModel::kNone:
      msg.distortion_model = "plumb_bob";
      msg.D.assign(5, 0.0);
      break;
    case DistortionModel::kRadTan:
      msg.distortion_model = "plumb_bob";
      msg.D.assign(camera.coeffs.begin(), camera.coeffs.begin() + 5);
      break;
    case DistortionModel::kEquidistant:
      msg.distortion_model = "equidistant";
      msg.D.assign(camera.coeffs.begin(), camera.coeffs.begin() + 4);
      break;
    case DistortionModel::kRationalPolynomial:
      msg.distortion_model = "rational_polynomial";
      msg.D.assign(camera.coeffs.begin(), camera.coeffs.begin() + 8);
      break;
    case DistortionModel::kInverseBrownConrady:  // realsense2_camera's name; image_geometry has no such model
      msg.distortion_model = "inverse_brown_conrady";
      msg.D.assign(camera.coeffs.begin(), camera.coeffs.begin() + 5);
      break;
  }
  msg.K = {camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0};
  msg.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  msg.P = {camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return msg;
}

io::ScanRecord ScanFromMsg(const sensor_msgs::LaserScan& msg) {
  io::ScanRecord scan;
  scan.t_ns = FromRosTime(msg.header.stamp);
  scan.angle_min_rad = msg.angle_min;
  scan.angle_increment_rad = msg.angle_increment;
  scan.range_min_m = msg.range_min;
  scan.range_max_m = msg.range_max;
  scan.ranges_m = msg.ranges;
  return scan;
}

io::ScanExtraRecord ScanExtraFromMsg(const sensor_msgs::LaserScan& msg, const std::string& where) {
  if (!msg.intensities.empty() && msg.intensities.size() != msg.ranges.size())
    throw InputError(where + ": " + std::to_string(msg.intensities.size()) + " intensities for " +
                     std::to_string(msg.ranges.size()) + " ranges");
  io::ScanExtraRecord extra;
  extra.t_ns = FromRosTime(msg.header.stamp);
  extra.scan_time_s = msg.scan_time;
  extra.time_increment_s = msg.time_increment;
  extra.intensities = msg.intensities;
  return extra;
}

sensor_msgs::LaserScan ScanToMsg(const io::ScanRecord& scan, const std::string& frame_id, const std::string& where,
                                 const io::ScanExtraRecord* extra) {
  sensor_msgs::LaserScan msg;
  msg.header.stamp = ToRosTime(scan.t_ns, where);
  msg.header.frame_id = frame_id;
  msg.angle_min = static_cast<float>(scan.angle_min_rad);
  msg.angle_increment = static_cast<float>(scan.angle_increment_rad);
  const std::size_t n = scan.ranges_m.size();
  msg.angle_max = static_cast<float>(scan.angle_min_rad + scan.angle_increment_rad * (n > 0 ? static_cast<double>(n - 1) : 0.0));
  msg.range_min = static_cast<float>(scan.range_min_m);
  msg.range_max = static_cast<float>(scan.range_max_m);
  msg.time_increment = extra ? extra->time_increment_s : 0.0f;  // 0: unknown, as ROS reads it
  msg.scan_time = extra ? extra->scan_time_s : 0.0f;
  msg.ranges = scan.ranges_m;
  if (extra) msg.intensities = extra->intensities;
  return msg;
}

io::OdometryRecord OdometryFromMsg(const nav_msgs::Odometry& msg) {
  io::OdometryRecord odom;
  odom.t_ns = FromRosTime(msg.header.stamp);
  odom.pose.x = msg.pose.pose.position.x;
  odom.pose.y = msg.pose.pose.position.y;
  odom.pose.theta = YawOf(QuaternionFromMsg(msg.pose.pose.orientation));
  odom.v_mps = msg.twist.twist.linear.x;
  odom.omega_radps = msg.twist.twist.angular.z;
  return odom;
}

nav_msgs::Odometry OdometryToMsg(const io::OdometryRecord& odom, const std::string& odom_frame,
                                 const std::string& base_frame, const std::string& where) {
  nav_msgs::Odometry msg;
  msg.header.stamp = ToRosTime(odom.t_ns, where);
  msg.header.frame_id = odom_frame;
  msg.child_frame_id = base_frame;
  msg.pose.pose.position.x = odom.pose.x;
  msg.pose.pose.position.y = odom.pose.y;
  msg.pose.pose.orientation = YawQuaternion(odom.pose.theta);
  msg.twist.twist.linear.x = odom.v_mps;
  msg.twist.twist.angular.z = odom.omega_radps;
  return msg;
}

io::PoseRecord PoseFromMsg(const geometry_msgs::PoseStamped& msg) {
  io::PoseRecord pose;
  pose.t_ns = FromRosTime(msg.header.stamp);
  pose.pose.x = msg.pose.position.x;
  pose.pose.y = msg.pose.position.y;
  pose.pose.theta = YawOf(QuaternionFromMsg(msg.pose.orientation));
  return pose;
}

geometry_msgs::PoseStamped PoseToMsg(const io::PoseRecord& pose, const std::string& map_frame, const std::string& where) {
  geometry_msgs::PoseStamped msg;
  msg.header.stamp = ToRosTime(pose.t_ns, where);
  msg.header.frame_id = map_frame;
  msg.pose.position.x = pose.pose.x;
  msg.pose.position.y = pose.pose.y;
  msg.pose.orientation = YawQuaternion(pose.pose.theta);
  return msg;
}

io::CmdVelRecord CmdVelFromMsg(const geometry_msgs::Twist& msg, TimeNs t_ns) {
  io::CmdVelRecord cmd;
  cmd.t_ns = t_ns;
  cmd.v_mps = msg.linear.x;
  cmd.omega_radps = msg.angular.z;
  return cmd;
}

geometry_msgs::Twist CmdVelToMsg(const io::CmdVelRecord& cmd) {
  geometry_msgs::Twist msg;
  msg.linear.x = cmd.v_mps;
  msg.angular.z = cmd.omega_radps;
  return msg;
}

namespace {
// The tracks cloud's fields: the FLOAT64 ones in the order TracksToMsg writes them.
constexpr const char* kTrackDoubles[] = {"x",       "y",        "z",        "vx",      "vy",     "radius",
                                         "cov_xx",  "cov_xy",   "cov_xvx",  "cov_xvy", "cov_yy", "cov_yvx",
                                         "cov_yvy", "cov_vxvx", "cov_vxvy", "cov_vyvy"};
constexpr int kTrackDoubleCount = static_cast<int>(sizeof kTrackDoubles / sizeof kTrackDoubles[0]);
// (row, col) of the covariance entries cov_xx ... cov_vyvy in (x, y, vx, vy).
constexpr int kCovIndex[10][2] = {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {1, 1},
                                  {1, 2}, {1, 3}, {2, 2}, {2, 3}, {3, 3}};

sensor_msgs::PointField Field(const char* name, std::uint32_t offset, std::uint8_t type) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = type;
  f.count = 1;
  return f;
}
}  // namespace

sensor_msgs::PointCloud2 TracksToMsg(const std::vector<io::TrackRecord>& tracks, const ::ros::Time& stamp,
                                     const std::string& frame_id, const std::string& where) {
  sensor_msgs::PointCloud2 msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame_id;
  std::uint32_t offset = 0;
  for (const char* name : kTrackDoubles) {
    msg.fields.push_back(Field(name, offset, sensor_msgs::PointField::FLOAT64));
    offset += 8;
  }
  msg.fields.push_back(Field("id", offset, sensor_msgs::PointField::UINT32));
  msg.fields.push_back(Field("moving", offset + 4, sensor_msgs::PointField::UINT8));
  msg.fields.push_back(Field("confirmed", offset + 5, sensor_msgs::PointField::UINT8));
  msg.point_step = offset + 8;  // padded to 8 bytes
  msg.height = 1;
  msg.width = static_cast<std::uint32_t>(tracks.size());
  msg.row_step = msg.point_step * msg.width;
  msg.is_bigendian = false;
  msg.is_dense = true;
  msg.data.assign(static_cast<std::size_t>(msg.row_step), 0);
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const io::TrackRecord& r = tracks[i];
    if (r.t_ns != tracks.front().t_ns)
      throw InputError(where + ": tracks of one message must share a timestamp (" +
                       std::to_string(tracks.front().t_ns) + " and " + std::to_string(r.t_ns) + ")");
    if (r.id < 0 || r.id > static_cast<std::int64_t>(std::numeric_limits<std::uint32_t>::max()))
      throw InputError(where + ": track id " + std::to_string(r.id) +
                       " does not fit the cloud's UINT32 id field");
    double v[kTrackDoubleCount] = {r.x_m, r.y_m, 0.0, r.vx_mps, r.vy_mps, r.radius_m};
    for (int k = 0; k < 10; ++k) v[6 + k] = r.covariance(kCovIndex[k][0], kCovIndex[k][1]);
    std::uint8_t* p = msg.data.data() + i * msg.point_step;
    std::memcpy(p, v, sizeof v);
    const std::uint32_t id = static_cast<std::uint32_t>(r.id);
    std::memcpy(p + offset, &id, 4);
    p[offset + 4] = r.moving ? 1 : 0;
    p[offset + 5] = r.confirmed ? 1 : 0;
  }
  return msg;
}

std::vector<io::TrackRecord> TracksFromMsg(const sensor_msgs::PointCloud2& msg, const std::string& where) {
  if (msg.is_bigendian) throw InputError(where + ": big-endian tracks cloud is not supported");
  const std::uint64_t points = static_cast<std::uint64_t>(msg.width) * msg.height;
  if (static_cast<std::uint64_t>(msg.point_step) * points != msg.data.size())
    throw InputError(where + ": tracks cloud holds " + std::to_string(msg.data.size()) +
                     " bytes, width x height x point_step = " +
                     std::to_string(static_cast<std::uint64_t>(msg.point_step) * points));
  auto offset_of = [&](const char* name, std::uint8_t type, std::uint32_t size) {
    for (const sensor_msgs::PointField& f : msg.fields) {
      if (f.name != name) continue;
      if (f.datatype != type || f.count != 1)
        throw InputError(where + ": tracks cloud field '" + name + "' has datatype " +
                         std::to_string(f.datatype) + " x " + std::to_string(f.count) + ", expected " +
                         std::to_string(type) + " x 1");
      if (static_cast<std::uint64_t>(f.offset) + size > msg.point_step)
        throw InputError(where + ": tracks cloud field '" + name + "' lies beyond point_step " +
                         std::to_string(msg.point_step));
      return f.offset;
    }
    throw InputError(where + ": tracks cloud has no field '" + std::string(name) + "'");
  };
  std::uint32_t dbl[kTrackDoubleCount];
  for (int k = 0; k < kTrackDoubleCount; ++k)
    dbl[k] = offset_of(kTrackDoubles[k], sensor_msgs::PointField::FLOAT64, 8);
  const std::uint32_t id_at = offset_of("id", sensor_msgs::PointField::UINT32, 4);
  const std::uint32_t moving_at = offset_of("moving", sensor_msgs::PointField::UINT8, 1);
  const std::uint32_t confirmed_at = offset_of("confirmed", sensor_msgs::PointField::UINT8, 1);
  std::vector<io::TrackRecord> out(static_cast<std::size_t>(points));
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::uint8_t* p = msg.data.data() + i * msg.point_step;
    double v[kTrackDoubleCount];
    for (int k = 0; k < kTrackDoubleCount; ++k) {
      std::memcpy(&v[k], p + dbl[k], 8);
      if (!std::isfinite(v[k]))
        throw InputError(where + ": track " + std::to_string(i) + ": field '" + kTrackDoubles[k] +
                         "' must be finite");
    }
    io::TrackRecord& r = out[i];
    r.t_ns = FromRosTime(msg.header.stamp);
    std::uint32_t id;
    std::memcpy(&id, p + id_at, 4);
    r.id = id;
    r.x_m = v[0];
    r.y_m = v[1];
    r.vx_mps = v[3];
    r.vy_mps = v[4];
    r.radius_m = v[5];
    if (r.radius_m < 0.0)
      throw InputError(where + ": track " + std::to_string(i) + ": field 'radius' must be >= 0");
    for (int k = 0; k < 10; ++k) {
      r.covariance(kCovIndex[k][0], kCovIndex[k][1]) = v[6 + k];
      r.covariance(kCovIndex[k][1], kCovIndex[k][0]) = v[6 + k];
    }
    r.moving = p[moving_at] != 0;
    r.confirmed = p[confirmed_at] != 0;
  }
  return out;
}

namespace {
double ShortestDecimal(float value) {
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, value);
  double parsed = value;
  std::from_chars(text, written.ptr, parsed);
  return parsed;
}
}  // namespace

io::OccupancyGrid GridFromMsg(const nav_msgs::OccupancyGrid& msg, const std::string& where) {
  const std::size_t cells = static_cast<std::size_t>(msg.info.width) * msg.info.height;
  if (msg.data.size() != cells)
    throw InputError(where + ": OccupancyGrid holds " + std::to_string(msg.data.size()) + " cells, width x height = " + std::to_string(cells));
  // The bounds of map.yaml's resolution and origin (io::ReadMap): an infinite resolution was
  // written as a map every reader refuses.
  if (!(msg.info.resolution >= io::MapMetadata::kMinResolutionM &&
        msg.info.resolution <= io::MapMetadata::kMaxResolutionM))
    throw InputError(where + ": OccupancyGrid resolution " + std::to_string(msg.info.resolution) +
                     " m is outside [" + std::to_string(io::MapMetadata::kMinResolutionM) + ", " +
                     std::to_string(io::MapMetadata::kMaxResolutionM) + "] m");
  const auto& o = msg.info.origin;
  if (!std::isfinite(o.position.x) || !std::isfinite(o.position.y) || !std::isfinite(o.position.z) ||
      !std::isfinite(o.orientation.x) || !std::isfinite(o.orientation.y) || !std::isfinite(o.orientation.z) ||
      !std::isfinite(o.orientation.w))
    throw InputError(where + ": OccupancyGrid origin must be finite");
  const Eigen::Quaterniond q = QuaternionFromMsg(msg.info.origin.orientation);
  const Mat3 R = q.toRotationMatrix();
  if (std::abs(R(2, 2) - 1.0) > 1e-9) throw InputError(where + ": OccupancyGrid origin is not planar (roll/pitch nonzero)");
  io::OccupancyGrid grid;
  grid.width = static_cast<int>(msg.info.width);
  grid.height = static_cast<int>(msg.info.height);
  // The message's resolution is a float (0.05f = 0.0500000007...): take the decimal it was
  // written as (the shortest one that reads back as that float), so that 240 cells of "0.05 m"
  // span 12 m and not 12.0000002 m (which a costmap at 0.05 m would round up to 241 cells).
  grid.resolution_m = ShortestDecimal(msg.info.resolution);
  grid.origin.x = msg.info.origin.position.x;
  grid.origin.y = msg.info.origin.position.y;
  grid.origin.theta = YawOf(q);
  grid.data = msg.data;
  for (std::size_t i = 0; i < grid.data.size(); ++i)
    if (grid.data[i] < -1 || grid.data[i] > 100)
      throw InputError(where + ": OccupancyGrid cell " + std::to_string(i) + " = " + std::to_string(grid.data[i]) + " is outside -1..100");
  return grid;
}

nav_msgs::OccupancyGrid GridToMsg(const io::OccupancyGrid& grid, const ::ros::Time& stamp, const std::string& frame_id) {
  FUSION_CHECK(grid.data.size() == static_cast<std::size_t>(grid.width) * grid.height, "grid data size");
  nav_msgs::OccupancyGrid msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame_id;
  msg.info.map_load_time = stamp;
  msg.info.resolution = static_cast<float>(grid.resolution_m);
  msg.info.width = static_cast<std::uint32_t>(grid.width);
  msg.info.height = static_cast<std::uint32_t>(grid.height);
  msg.info.origin.position.x = grid.origin.x;
  msg.info.origin.position.y = grid.origin.y;
  msg.info.origin.orientation = YawQuaternion(grid.origin.theta);
  msg.data = grid.data;
  return msg;
}

Isometry3 IsometryFromMsg(const geometry_msgs::Transform& msg) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = QuaternionFromMsg(msg.rotation).toRotationMatrix();
  T.translation() = Vec3(msg.translation.x, msg.translation.y, msg.translation.z);
  return T;
}

geometry_msgs::Transform IsometryToMsg(const Isometry3& T) {
  geometry_msgs::Transform msg;
  const Eigen::Quaterniond q(T.linear());
  msg.translation.x = T.translation().x();
  msg.translation.y = T.translation().y();
  msg.translation.z = T.translation().z();
  msg.rotation.x = q.x();
  msg.rotation.y = q.y();
  msg.rotation.z = q.z();
  msg.rotation.w = q.w();
  return msg;
}

Pose2 PlanarPose(const Isometry3& T) {
  return {T.translation().x(), T.translation().y(), YawOf(Eigen::Quaterniond(T.linear()))};
}

}  // namespace fusion::ros
