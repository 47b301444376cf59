#pragma once
// The stream types of the log-directory contract: <log>/<stream>/data.csv (+ data/*.png).
// Readers are strict: a row with the wrong column count, a number that does not parse or a
// timestamp that is not strictly increasing is an Error (kInvalidInput) naming file and line.
// Unknown extra trailing columns are ignored, as the contract says.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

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

/// The data.csv of a stream: `stream_dir/data.csv`.
std::filesystem::path DataCsv(const std::filesystem::path& stream_dir);

std::vector<ImageRecord> ReadImageStream(const std::filesystem::path& stream_dir);
std::vector<ScanRecord> ReadScanStream(const std::filesystem::path& stream_dir);
std::vector<PoseRecord> ReadPoseStream(const std::filesystem::path& stream_dir);
std::vector<OdometryRecord> ReadOdometryStream(const std::filesystem::path& stream_dir);
std::vector<CmdVelRecord> ReadCmdVelStream(const std::filesystem::path& stream_dir);
/// Only the timestamps (first column) of any stream's data.csv, checked as above.
std::vector<TimeNs> ReadStreamTimestamps(const std::filesystem::path& stream_dir);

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
  StreamCsvWriter(const std::filesystem::path& stream_dir, const std::string& header);
  ~StreamCsvWriter();
  StreamCsvWriter(const StreamCsvWriter&) = delete;
  StreamCsvWriter& operator=(const StreamCsvWriter&) = delete;

  void Write(const ImageRecord& r);
  void Write(const ScanRecord& r);
  void Write(const PoseRecord& r);
  void Write(const OdometryRecord& r);
  void Write(const CmdVelRecord& r);
  void Close();

 private:
  void CheckTime(TimeNs t);
  std::filesystem::path final_, tmp_;
  std::ofstream out_;
  TimeNs last_t_ = 0;
  bool any_ = false;
  bool closed_ = false;
};

/// The contract's header lines.
extern const char* const kImageHeader;     // "#timestamp [ns],filename"
extern const char* const kScanHeader;      // "#timestamp [ns],angle_min [rad],...,r_0,...,r_{n-1}"
extern const char* const kPoseHeader;
extern const char* const kOdometryHeader;
extern const char* const kCmdVelHeader;

/// Whole-stream writers (a StreamCsvWriter over the list).
void WriteImageStream(const std::filesystem::path& stream_dir, const std::vector<ImageRecord>& records);
void WriteScanStream(const std::filesystem::path& stream_dir, const std::vector<ScanRecord>& records);
void WritePoseStream(const std::filesystem::path& stream_dir, const std::vector<PoseRecord>& records);
void WriteOdometryStream(const std::filesystem::path& stream_dir, const std::vector<OdometryRecord>& records);
void WriteCmdVelStream(const std::filesystem::path& stream_dir, const std::vector<CmdVelRecord>& records);

}  // namespace fusion::io
