#pragma once
// The stream types of the log-directory contract: <log>/<stream>/data.csv (+ data/*.png).
// Readers are strict: a row with the wrong column count, a number that does not parse or a
// timestamp that is not strictly increasing is an Error (kInvalidInput) naming file and line.
// Unknown extra trailing columns are ignored, as the contract says.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"

namespace fusion::io {

struct ImageRecord {
  TimeNs t_ns = 0;
  std::string filename;  ///< relative to <stream>/data/
};

struct ScanRecord {
  TimeNs t_ns = 0;
  double angle_min_rad = 0.0;
  double angle_increment_rad = 0.0;
  double range_min_m = 0.0;
  double range_max_m = 0.0;
  /// Metres; a value outside [range_min, range_max], nan or inf means no return.
  std::vector<float> ranges_m;

  bool IsReturn(size_t i) const {
    const float r = ranges_m[i];
    return std::isfinite(r) && r >= range_min_m && r <= range_max_m;
  }
  double Angle(size_t i) const { return angle_min_rad + angle_increment_rad * static_cast<double>(i); }
};

/// What a sensor_msgs/LaserScan carries beyond the contract's scan row, kept beside the stream in
/// `<stream>/extra.csv` (see ReadScanExtras). Readers of the contract never open that file, so a
/// log that has it is still read by them exactly as before.
struct ScanExtraRecord {
  TimeNs t_ns = 0;
  float scan_time_s = 0.0f;       ///< seconds between scans (0 = unknown, as in ROS)
  float time_increment_s = 0.0f;  ///< seconds between beams (0 = unknown)
  std::vector<float> intensities; ///< empty, or one per beam (device units)
};

struct PoseRecord {
  TimeNs t_ns = 0;
  Pose2 pose;  ///< base_link in the map frame
};

struct OdometryRecord {
  TimeNs t_ns = 0;
  Pose2 pose;  ///< base_link in the odom frame
  double v_mps = 0.0;
  double omega_radps = 0.0;
};

struct CmdVelRecord {
  TimeNs t_ns = 0;
  double v_mps = 0.0;
  double omega_radps = 0.0;
};

/// One tracked object at one tracker update (stream type `tracks`). A stream holds one row per
/// track per update: the rows of one update share its timestamp and come in increasing id, so
/// timestamps do not decrease and (t_ns, id) strictly increases. An update without tracks has no
/// row. Positions and velocities are in the pose frame (the rig sensor's `frame_id`, e.g. map).
struct TrackRecord {
  TimeNs t_ns = 0;
  std::int64_t id = 0;            ///< >= 0, the same object keeps its id across updates
  double x_m = 0.0, y_m = 0.0;    ///< position, metres
  double vx_mps = 0.0, vy_mps = 0.0;  ///< velocity, metres per second
  double radius_m = 0.0;          ///< the object's radius, metres (>= 0)
  bool moving = false;            ///< the tracker's moving decision
  bool confirmed = false;         ///< confirmed (else tentative)
  /// Covariance of (x, y, vx, vy), symmetric; the 10 numbers of its upper triangle, row by row:
  /// xx, xy, xvx, xvy, yy, yvx, yvy, vxvx, vxvy, vyvy (m^2, m^2/s, m^2/s^2).
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
};

/// The data.csv of a stream: `stream_dir/data.csv`.
std::filesystem::path DataCsv(const std::filesystem::path& stream_dir);

std::vector<ImageRecord> ReadImageStream(const std::filesystem::path& stream_dir);
std::vector<ScanRecord> ReadScanStream(const std::filesystem::path& stream_dir);
std::vector<PoseRecord> ReadPoseStream(const std::filesystem::path& stream_dir);
std::vector<OdometryRecord> ReadOdometryStream(const std::filesystem::path& stream_dir);
std::vector<CmdVelRecord> ReadCmdVelStream(const std::filesystem::path& stream_dir);
/// Besides the common rules: (t_ns, id) must strictly increase (a timestamp may repeat within
/// one update), id is a non-negative integer, position, velocity and radius are finite (radius
/// >= 0), moving and confirmed are 0 or 1, the covariance is finite with a non-negative diagonal.
std::vector<TrackRecord> ReadTrackStream(const std::filesystem::path& stream_dir);

/// `<stream>/extra.csv` of a scan stream: `#timestamp [ns],scan_time [s],time_increment [s],
/// i_0,...,i_{n-1}`, one row per row of data.csv with the same timestamp, and either no
/// intensity columns in every row or exactly as many as the scan has beams. Returns an empty
/// list when the file is absent. Errors (kInvalidInput) name the file and line: a row count or a
/// timestamp that differs from data.csv's, an intensity count that is neither 0 nor the beam
/// count.
std::vector<ScanExtraRecord> ReadScanExtras(const std::filesystem::path& stream_dir,
                                            const std::vector<ScanRecord>& scans);
/// Writes `<stream>/extra.csv` (atomic, like data.csv); one record per scan, same timestamps.
void WriteScanExtras(const std::filesystem::path& stream_dir, const std::vector<ScanExtraRecord>& records);

/// Only the timestamps (first column) of any stream's data.csv, checked as above. A tracks
/// stream's rows of one update share its timestamp (`tracks`: each update's time once, in order).
std::vector<TimeNs> ReadStreamTimestamps(const std::filesystem::path& stream_dir, bool tracks = false);

/// Timestamps of any record list (for time association).
template <typename Record>
std::vector<TimeNs> Timestamps(const std::vector<Record>& records) {
  std::vector<TimeNs> t;
  t.reserve(records.size());
  for (const auto& r : records) t.push_back(r.t_ns);
  return t;
}

/// Writes a stream's data.csv row by row (streams can be long), to a temporary file renamed
/// into place by Close(). Rows must come in strictly increasing time (checked: InternalError).
/// A writer destroyed without Close() removes its temporary file: nothing half-written.
class StreamCsvWriter {
 public:
  /// `file`: the CSV's name in the stream folder (data.csv; extra.csv for scan extras).
  StreamCsvWriter(const std::filesystem::path& stream_dir, const std::string& header,
                  const std::string& file = "data.csv");
  ~StreamCsvWriter();
  StreamCsvWriter(const StreamCsvWriter&) = delete;
  StreamCsvWriter& operator=(const StreamCsvWriter&) = delete;

  void Write(const ImageRecord& r);
  void Write(const ScanRecord& r);
  void Write(const PoseRecord& r);
  void Write(const OdometryRecord& r);
  void Write(const CmdVelRecord& r);
  /// Rows of one update share its timestamp, in increasing id ((t, id) strictly increasing:
  /// InternalError otherwise, as the other rows' time order).
  void Write(const TrackRecord& r);
  void Write(const ScanExtraRecord& r);
  void Close();

 private:
  void CheckTime(TimeNs t);
  std::filesystem::path final_, tmp_;
  std::ofstream out_;
  TimeNs last_t_ = 0;
  std::int64_t last_id_ = 0;
  bool any_ = false;
  bool closed_ = false;
};

/// The contract's header lines.
extern const char* const kImageHeader;     // "#timestamp [ns],filename"
extern const char* const kScanHeader;      // "#timestamp [ns],angle_min [rad],...,r_0,...,r_{n-1}"
extern const char* const kPoseHeader;
extern const char* const kOdometryHeader;
extern const char* const kCmdVelHeader;
extern const char* const kTrackHeader;     // "#timestamp [ns],id,x [m],y [m],vx [m/s],vy [m/s],radius [m],moving,confirmed,cov_xx [m^2],..."
extern const char* const kScanExtraHeader;  // "#timestamp [ns],scan_time [s],time_increment [s],i_0,...,i_{n-1}"

/// Whole-stream writers (a StreamCsvWriter over the list).
void WriteImageStream(const std::filesystem::path& stream_dir, const std::vector<ImageRecord>& records);
void WriteScanStream(const std::filesystem::path& stream_dir, const std::vector<ScanRecord>& records);
void WritePoseStream(const std::filesystem::path& stream_dir, const std::vector<PoseRecord>& records);
void WriteOdometryStream(const std::filesystem::path& stream_dir, const std::vector<OdometryRecord>& records);
void WriteCmdVelStream(const std::filesystem::path& stream_dir, const std::vector<CmdVelRecord>& records);
void WriteTrackStream(const std::filesystem::path& stream_dir, const std::vector<TrackRecord>& records);

}  // namespace fusion::io
