#include "fusion/io/streams.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <system_error>

#include "fusion/core/error.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

const char* const kImageHeader = "#timestamp [ns],filename";
const char* const kScanHeader =
    "#timestamp [ns],angle_min [rad],angle_increment [rad],range_min [m],range_max [m],r_0,...,r_{n-1}";
const char* const kPoseHeader = "#timestamp [ns],x [m],y [m],theta [rad]";
const char* const kOdometryHeader = "#timestamp [ns],x [m],y [m],theta [rad],v [m/s],omega [rad/s]";
const char* const kCmdVelHeader = "#timestamp [ns],v [m/s],omega [rad/s]";
const char* const kTrackHeader =
    "#timestamp [ns],id,x [m],y [m],vx [m/s],vy [m/s],radius [m],moving,confirmed,"
    "cov_xx [m^2],cov_xy [m^2],cov_xvx [m^2/s],cov_xvy [m^2/s],cov_yy [m^2],cov_yvx [m^2/s],cov_yvy [m^2/s],"
    "cov_vxvx [m^2/s^2],cov_vxvy [m^2/s^2],cov_vyvy [m^2/s^2]";
const char* const kScanExtraHeader = "#timestamp [ns],scan_time [s],time_increment [s],i_0,...,i_{n-1}";

fs::path DataCsv(const fs::path& stream_dir) { return stream_dir / "data.csv"; }

namespace {

// Reads data.csv line by line, splitting on commas, with the file and line for messages.
class CsvReader {
 public:
  explicit CsvReader(const fs::path& stream_dir, const char* file = "data.csv") : path_(stream_dir / file) {
    file_ = std::fopen(path_.c_str(), "rb");
    if (!file_) throw InputError(path_.string() + ": cannot open file");
    if (!ReadLine() || line_.empty() || line_[0] != '#')
      throw InputError(path_.string() + ":1: expected a header line starting with '#'");
  }
  ~CsvReader() {
    if (file_) std::fclose(file_);
    std::free(buf_);
  }
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  // Next non-empty row split into fields; false at the end of the file.
  bool Next() {
    while (ReadLine()) {
      if (line_.empty()) continue;
      fields_.clear();
      size_t start = 0;
      for (;;) {
        const size_t comma = line_.find(',', start);
        fields_.push_back(std::string_view(line_).substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      return true;
    }
    return false;
  }

  size_t size() const { return fields_.size(); }
  std::string Where() const { return path_.string() + ":" + std::to_string(line_no_); }

  void RequireColumns(size_t n, const char* what) const {
    if (fields_.size() < n)
      throw InputError(Where() + ": expected " + std::to_string(n) + " columns (" + what + "), got " +
                       std::to_string(fields_.size()));
  }

  TimeNs Timestamp(TimeNs* last, bool* any) const {
    const std::string s(Trim(fields_[0]));
    const long long v = ParseTimestamp();
    if (*any && v <= *last)
      throw InputError(Where() + ": timestamp " + s + " is not after the previous one (" +
                       std::to_string(*last) + "): timestamps must be strictly increasing");
    *last = v;
    *any = true;
    return v;
  }

  // A timestamp that may repeat the previous row's (rows of one tracker update) but not go back.
  TimeNs TimestampNotBefore(TimeNs* last, bool* any) const {
    const long long v = ParseTimestamp();
    if (*any && v < *last)
      throw InputError(Where() + ": timestamp " + std::string(Trim(fields_[0])) + " is before the previous one (" +
                       std::to_string(*last) + "): timestamps must not decrease");
    *last = v;
    *any = true;
    return v;
  }

  // A non-negative integer (an id).
  std::int64_t Index(size_t i, const char* what) const {
    const std::string s(Trim(fields_[i]));
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0' || errno == ERANGE || v < 0)
      throw InputError(Where() + ": column " + std::to_string(i + 1) + ": " + what + " '" + s +
                       "' is not a non-negative integer");
    return v;
  }

  // A number that must be finite (positions, velocities: nan or inf there is a broken writer).
  double FiniteNumber(size_t i, const char* what) const {
    const double v = Number(i);
    if (!std::isfinite(v))
      throw InputError(Where() + ": column " + std::to_string(i + 1) + ": " + what + " must be finite, got '" +
                       std::string(Trim(fields_[i])) + "'");
    return v;
  }

  // 0 or 1.
  bool Flag(size_t i, const char* what) const {
    const std::string_view t = Trim(fields_[i]);
    if (t == "0") return false;
    if (t == "1") return true;
    throw InputError(Where() + ": column " + std::to_string(i + 1) + ": " + what + " must be 0 or 1, got '" +
                     std::string(t) + "'");
  }

  double Number(size_t i) const {
    // std::from_chars is strtod in the C locale for finite decimal numbers (both correctly
    // rounded), without the copy and the locale (~5x cheaper: fusion-project parses 2.3 M laser
    // ranges before it can start); everything else (inf, nan, a '+', hex, out of range, not a
    // number) goes to strtod, as before.
    const std::string_view t = Trim(fields_[i]);
    double parsed = 0.0;
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), parsed);
    if (!t.empty() && ec == std::errc() && ptr == t.data() + t.size() && std::isfinite(parsed)) return parsed;
    const std::string s(t);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0')
      throw InputError(Where() + ": column " + std::to_string(i + 1) + ": '" + s + "' is not a number");
    return v;
  }

  std::string Text(size_t i) const { return std::string(Trim(fields_[i])); }

 private:
  long long ParseTimestamp() const {
    const std::string s(Trim(fields_[0]));
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0' || errno == ERANGE)
      throw InputError(Where() + ": timestamp '" + s + "' is not an integer number of nanoseconds");
    return v;
  }
  static std::string_view Trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return s;
  }
  bool ReadLine() {
    const ssize_t n = ::getline(&buf_, &cap_, file_);
    if (n < 0) return false;
    ++line_no_;
    line_.assign(buf_, static_cast<size_t>(n));
    while (!line_.empty() && (line_.back() == '\n' || line_.back() == '\r')) line_.pop_back();
    return true;
  }

  fs::path path_;
  std::FILE* file_ = nullptr;
  char* buf_ = nullptr;
  size_t cap_ = 0;
  size_t line_no_ = 0;
  std::string line_;
  std::vector<std::string_view> fields_;
};

}  // namespace

std::vector<ImageRecord> ReadImageStream(const fs::path& stream_dir) {
  CsvReader csv(stream_dir);
  std::vector<ImageRecord> out;
  TimeNs last = 0;
  bool any = false;
  while (csv.Next()) {
    csv.RequireColumns(2, "timestamp, filename");
    ImageRecord r;
    r.t_ns = csv.Timestamp(&last, &any);
    r.filename = csv.Text(1);
    if (r.filename.empty()) throw InputError(csv.Where() + ": empty filename");
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<ScanRecord> ReadScanStream(const fs::path& stream_dir) {
  CsvReader csv(stream_dir);
  std::vector<ScanRecord> out;
  TimeNs last = 0;
  bool any = false;
  size_t beams = 0;
  while (csv.Next()) {
    csv.RequireColumns(6, "timestamp, angle_min, angle_increment, range_min, range_max, ranges...");
    if (!out.empty() && csv.size() - 5 != beams)
      throw InputError(csv.Where() + ": expected " + std::to_string(beams + 5) + " columns as in the first row, got " +
                       std::to_string(csv.size()));
    ScanRecord r;
    r.t_ns = csv.Timestamp(&last, &any);
    // The beam geometry must be finite; a range may be nan or inf (no return, by the contract).
    r.angle_min_rad = csv.FiniteNumber(1, "angle_min");
    r.angle_increment_rad = csv.FiniteNumber(2, "angle_increment");
    r.range_min_m = csv.FiniteNumber(3, "range_min");
    r.range_max_m = csv.FiniteNumber(4, "range_max");
    beams = csv.size() - 5;
    r.ranges_m.resize(beams);
    for (size_t i = 0; i < beams; ++i) r.ranges_m[i] = static_cast<float>(csv.Number(5 + i));
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<PoseRecord> ReadPoseStream(const fs::path& stream_dir) {
  CsvReader csv(stream_dir);
  std::vector<PoseRecord> out;
  TimeNs last = 0;
  bool any = false;
  while (csv.Next()) {
    csv.RequireColumns(4, "timestamp, x, y, theta");
    PoseRecord r;
    r.t_ns = csv.Timestamp(&last, &any);
    r.pose = {csv.FiniteNumber(1, "x"), csv.FiniteNumber(2, "y"), csv.FiniteNumber(3, "theta")};
    out.push_back(r);
  }
  return out;
}

std::vector<OdometryRecord> ReadOdometryStream(const fs::path& stream_dir) {
  CsvReader csv(stream_dir);
  std::vector<OdometryRecord> out;
  TimeNs last = 0;
  bool any = false;
  while (csv.Next()) {
    csv.RequireColumns(6, "timestamp, x, y, theta, v, omega");
    OdometryRecord r;
    r.t_ns = csv.Timestamp(&last, &any);
    r.pose = {csv.FiniteNumber(1, "x"), csv.FiniteNumber(2, "y"), csv.FiniteNumber(3, "theta")};
    r.v_mps = csv.FiniteNumber(4, "v");
    r.omega_radps = csv.FiniteNumber(5, "omega");
    out.push_back(r);
  }
  return out;
}

std::vector<TimeNs> ReadStreamTimestamps(const fs::path& stream_dir, bool tracks) {
  CsvReader csv(stream_dir);
  std::vector<TimeNs> out;
  TimeNs last = 0;
  bool any = false;
  while (csv.Next()) {
    if (!tracks) {
      out.push_back(csv.Timestamp(&last, &any));
    } else if (const TimeNs t = csv.TimestampNotBefore(&last, &any); out.empty() || t != out.back()) {
      out.push_back(t);
    }
  }
  return out;
}

std::vector<CmdVelRecord> ReadCmdVelStream(const fs::path& stream_dir) {
  CsvReader csv(stream_dir);
  std::vector<CmdVelRecord> out;
  TimeNs last = 0;
  bool any = false;
  while (csv.Next()) {
    csv.RequireColumns(3, "timestamp, v, omega");
    CmdVelRecord r;
    r.t_ns = csv.Timestamp(&last, &any);
    r.v_mps = csv.FiniteNumber(1, "v");
    r.omega_radps = csv.FiniteNumber(2, "omega");
    out.push_back(r);
  }
  return out;
}

namespace {
// The upper triangle of the covariance, row by row, in the header's order.
constexpr int kCovRow[10] = {0, 0, 0, 0, 1, 1, 1, 2, 2, 3};
constexpr int kCovCol[10] = {0, 1, 2, 3, 1, 2, 3, 2, 3, 3};
constexpr size_t kTrackColumns = 19;
}  // namespace

std::vector<TrackRecord> ReadTrackStream(const fs::path& stream_dir) {
  CsvReader csv(stream_dir);
  std::vector<TrackRecord> out;
  TimeNs last = 0;
  bool any = false;
  while (csv.Next()) {
    csv.RequireColumns(kTrackColumns, "timestamp, id, x, y, vx, vy, radius, moving, confirmed, 10 covariance terms");
    TrackRecord r;
    r.t_ns = csv.TimestampNotBefore(&last, &any);
    r.id = csv.Index(1, "id");
    if (!out.empty() && out.back().t_ns == r.t_ns && r.id <= out.back().id)
      throw InputError(csv.Where() + ": id " + std::to_string(r.id) + " is not above the previous row's (" +
                       std::to_string(out.back().id) + ") at the same timestamp: ids must increase within an update");
    r.x_m = csv.FiniteNumber(2, "x");
    r.y_m = csv.FiniteNumber(3, "y");
    r.vx_mps = csv.FiniteNumber(4, "vx");
    r.vy_mps = csv.FiniteNumber(5, "vy");
    r.radius_m = csv.FiniteNumber(6, "radius");
    if (r.radius_m < 0.0) throw InputError(csv.Where() + ": column 7: radius must be >= 0");
    r.moving = csv.Flag(7, "moving");
    r.confirmed = csv.Flag(8, "confirmed");
    for (int k = 0; k < 10; ++k) {
      const double v = csv.FiniteNumber(9 + static_cast<size_t>(k), "a covariance term");
      if (kCovRow[k] == kCovCol[k] && v < 0.0)
        throw InputError(csv.Where() + ": column " + std::to_string(10 + k) + ": a variance must be >= 0");
      r.covariance(kCovRow[k], kCovCol[k]) = v;
      r.covariance(kCovCol[k], kCovRow[k]) = v;
    }
    out.push_back(r);
  }
  return out;
}

std::vector<ScanExtraRecord> ReadScanExtras(const fs::path& stream_dir, const std::vector<ScanRecord>& scans) {
  std::vector<ScanExtraRecord> out;
  std::error_code ec;
  if (!fs::exists(stream_dir / "extra.csv", ec)) return out;
  CsvReader csv(stream_dir, "extra.csv");
  TimeNs last = 0;
  bool any = false;
  std::size_t intensities = 0;
  while (csv.Next()) {
    csv.RequireColumns(3, "timestamp, scan_time, time_increment");
    const std::size_t i = out.size();
    if (i >= scans.size())
      throw InputError(csv.Where() + ": more rows than data.csv has scans (" + std::to_string(scans.size()) + ")");
    ScanExtraRecord r;
    r.t_ns = csv.Timestamp(&last, &any);
    if (r.t_ns != scans[i].t_ns)
      throw InputError(csv.Where() + ": timestamp " + std::to_string(r.t_ns) + " differs from data.csv's row " +
                       std::to_string(i + 1) + " (" + std::to_string(scans[i].t_ns) + ")");
    r.scan_time_s = static_cast<float>(csv.Number(1));
    r.time_increment_s = static_cast<float>(csv.Number(2));
    const std::size_t n = csv.size() - 3;
    if (i == 0) intensities = n;
    if (n != intensities || (n != 0 && n != scans[i].ranges_m.size()))
      throw InputError(csv.Where() + ": " + std::to_string(n) + " intensities; expected " +
                       (i == 0 ? "0 or " : "") + std::to_string(i == 0 ? scans[i].ranges_m.size() : intensities) +
                       " (one per beam, the same in every row)");
    r.intensities.resize(n);
    for (std::size_t k = 0; k < n; ++k) r.intensities[k] = static_cast<float>(csv.Number(3 + k));
    out.push_back(std::move(r));
  }
  if (out.size() != scans.size())
    throw InputError((stream_dir / "extra.csv").string() + ": " + std::to_string(out.size()) + " rows, data.csv has " +
                     std::to_string(scans.size()) + " scans");
  return out;
}

// ---------------------------------------------------------------------------------------------

namespace {
// Significant digits of the shortest decimal that reads back to `f` (Ryu, via std::to_chars).
int ShortestDigits(float f) {
  char buf[32];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, f, std::chars_format::scientific);
  int first = -1, last = -1, i = 0;
  for (const char* q = buf; q < r.ptr && *q != 'e'; ++q) {
    if (*q < '0' || *q > '9') continue;
    if (*q != '0') {
      if (first < 0) first = i;
      last = i;
    }
    ++i;
  }
  return first < 0 ? 1 : last - first + 1;
}

// Shortest text that reads back to the same float / double: the first of %.6g (floats; %.15g
// doubles), %.7g, ... that does. std::to_chars with a precision is printf's %.*g and from_chars
// reads as strtod does, at a fraction of their cost (scan rows are millions of numbers). For a
// float no precision below its shortest round-trip digit count can read back, so the search
// starts there: the text is the same as the search from 6 gives.
void PutNumber(std::ostream& out, double v, bool is_float) {
  if (std::isnan(v)) { out << "nan"; return; }
  if (std::isinf(v)) { out << (v > 0 ? "inf" : "-inf"); return; }
  char buf[64];
  std::to_chars_result r{buf, std::errc()};
  for (int prec = is_float ? std::max(6, ShortestDigits(static_cast<float>(v))) : 15; prec <= 17; ++prec) {
    r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, prec);
    double back = 0.0;
    std::from_chars(buf, r.ptr, back);
    if (is_float ? static_cast<float>(back) == static_cast<float>(v) : back == v) break;
  }
  out.write(buf, r.ptr - buf);
}
}  // namespace

StreamCsvWriter::StreamCsvWriter(const fs::path& stream_dir, const std::string& header, const std::string& file)
    : final_(stream_dir / file) {
  std::error_code ec;
  fs::create_directories(stream_dir, ec);
  tmp_ = stream_dir / (file + ".tmp-" + std::to_string(::getpid()));
  out_.open(tmp_, std::ios::binary);
  if (!out_) throw InputError(final_.string() + ": cannot write file");
  out_ << header << '\n';
}

StreamCsvWriter::~StreamCsvWriter() {
  if (!closed_) {
    out_.close();
    std::error_code ec;
    fs::remove(tmp_, ec);
  }
}

void StreamCsvWriter::CheckTime(TimeNs t) {
  FUSION_CHECK(!closed_, "write after Close()");
  FUSION_CHECK(!any_ || t > last_t_, "stream rows must have strictly increasing timestamps");
  last_t_ = t;
  any_ = true;
}

void StreamCsvWriter::Write(const ImageRecord& r) {
  CheckTime(r.t_ns);
  out_ << r.t_ns << ',' << r.filename << '\n';
}

void StreamCsvWriter::Write(const ScanRecord& r) {
  CheckTime(r.t_ns);
  out_ << r.t_ns << ',';
  PutNumber(out_, r.angle_min_rad, false);
  out_ << ',';
  PutNumber(out_, r.angle_increment_rad, false);
  out_ << ',';
  PutNumber(out_, r.range_min_m, false);
  out_ << ',';
  PutNumber(out_, r.range_max_m, false);
  for (float v : r.ranges_m) {
    out_ << ',';
    PutNumber(out_, v, true);
  }
  out_ << '\n';
}

void StreamCsvWriter::Write(const PoseRecord& r) {
  CheckTime(r.t_ns);
  out_ << r.t_ns;
  for (double v : {r.pose.x, r.pose.y, r.pose.theta}) {
    out_ << ',';
    PutNumber(out_, v, false);
  }
  out_ << '\n';
}

void StreamCsvWriter::Write(const OdometryRecord& r) {
  CheckTime(r.t_ns);
  out_ << r.t_ns;
  for (double v : {r.pose.x, r.pose.y, r.pose.theta, r.v_mps, r.omega_radps}) {
    out_ << ',';
    PutNumber(out_, v, false);
  }
  out_ << '\n';
}

void StreamCsvWriter::Write(const CmdVelRecord& r) {
  CheckTime(r.t_ns);
  out_ << r.t_ns;
  for (double v : {r.v_mps, r.omega_radps}) {
    out_ << ',';
    PutNumber(out_, v, false);
  }
  out_ << '\n';
}

void StreamCsvWriter::Write(const TrackRecord& r) {
  FUSION_CHECK(!closed_, "write after Close()");
  FUSION_CHECK(!any_ || r.t_ns > last_t_ || (r.t_ns == last_t_ && r.id > last_id_),
               "track rows must have non-decreasing timestamps and increasing ids within an update");
  FUSION_CHECK(r.id >= 0, "track ids are non-negative");
  last_t_ = r.t_ns;
  last_id_ = r.id;
  any_ = true;
  out_ << r.t_ns << ',' << r.id;
  for (double v : {r.x_m, r.y_m, r.vx_mps, r.vy_mps, r.radius_m}) {
    out_ << ',';
    PutNumber(out_, v, false);
  }
  out_ << ',' << (r.moving ? '1' : '0') << ',' << (r.confirmed ? '1' : '0');
  for (int k = 0; k < 10; ++k) {
    out_ << ',';
    PutNumber(out_, r.covariance(kCovRow[k], kCovCol[k]), false);
  }
  out_ << '\n';
}

void StreamCsvWriter::Write(const ScanExtraRecord& r) {
  CheckTime(r.t_ns);
  out_ << r.t_ns << ',';
  PutNumber(out_, r.scan_time_s, true);
  out_ << ',';
  PutNumber(out_, r.time_increment_s, true);
  for (float v : r.intensities) {
    out_ << ',';
    PutNumber(out_, v, true);
  }
  out_ << '\n';
}

void StreamCsvWriter::Close() {
  if (closed_) return;
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  closed_ = true;
  std::error_code ec;
  if (!ok) {
    fs::remove(tmp_, ec);
    throw InputError(final_.string() + ": write failed");
  }
  fs::rename(tmp_, final_, ec);
  if (ec) {
    fs::remove(tmp_, ec);
    throw InputError(final_.string() + ": cannot rename temporary file into place");
  }
}

namespace {
template <typename Record>
void WriteAll(const fs::path& dir, const char* header, const std::vector<Record>& records) {
  StreamCsvWriter w(dir, header);
  for (const auto& r : records) w.Write(r);
  w.Close();
}
}  // namespace

void WriteImageStream(const fs::path& d, const std::vector<ImageRecord>& r) { WriteAll(d, kImageHeader, r); }
void WriteScanStream(const fs::path& d, const std::vector<ScanRecord>& r) { WriteAll(d, kScanHeader, r); }
void WritePoseStream(const fs::path& d, const std::vector<PoseRecord>& r) { WriteAll(d, kPoseHeader, r); }
void WriteOdometryStream(const fs::path& d, const std::vector<OdometryRecord>& r) { WriteAll(d, kOdometryHeader, r); }
void WriteCmdVelStream(const fs::path& d, const std::vector<CmdVelRecord>& r) { WriteAll(d, kCmdVelHeader, r); }
void WriteTrackStream(const fs::path& d, const std::vector<TrackRecord>& r) { WriteAll(d, kTrackHeader, r); }
void WriteScanExtras(const fs::path& d, const std::vector<ScanExtraRecord>& records) {
  StreamCsvWriter w(d, kScanExtraHeader, "extra.csv");
  for (const auto& r : records) w.Write(r);
  w.Close();
}

}  // namespace fusion::io
