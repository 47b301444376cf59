// Every stream type of the log contract round-trips exactly, and every bad row is one clear
// error naming the file and line.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>

#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::io {
namespace {
namespace fs = std::filesystem;

void WriteFile(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// Expects `fn` to throw a fusion::Error with code 2 whose message contains every fragment.
template <typename Fn>
void ExpectInputError(Fn fn, const std::vector<std::string>& fragments) {
  try {
    fn();
    FAIL() << "expected an input error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    for (const auto& f : fragments) EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
  }
}

TEST(Streams, ScanRoundTripIsExactIncludingNoReturns) {
  const fs::path dir = test::ScratchDir() / "laser";
  std::vector<ScanRecord> scans(3);
  for (size_t k = 0; k < scans.size(); ++k) {
    auto& s = scans[k];
    s.t_ns = 1'600'000'000'000'000'000LL + static_cast<TimeNs>(k) * 25'000'000;
    s.angle_min_rad = -2.0943951023931953;
    s.angle_increment_rad = 0.004363323129985824;
    s.range_min_m = 0.02;
    s.range_max_m = 5.6;
    s.ranges_m = {0.5f, 1.234567f, std::numeric_limits<float>::infinity(),
                  std::numeric_limits<float>::quiet_NaN(), 5.59999f, 0.0f};
  }
  WriteScanStream(dir, scans);
  const auto back = ReadScanStream(dir);
  ASSERT_EQ(back.size(), scans.size());
  for (size_t k = 0; k < scans.size(); ++k) {
    EXPECT_EQ(back[k].t_ns, scans[k].t_ns);
    EXPECT_EQ(back[k].angle_min_rad, scans[k].angle_min_rad);
    EXPECT_EQ(back[k].angle_increment_rad, scans[k].angle_increment_rad);
    EXPECT_EQ(back[k].range_max_m, scans[k].range_max_m);
    ASSERT_EQ(back[k].ranges_m.size(), scans[k].ranges_m.size());
    for (size_t i = 0; i < scans[k].ranges_m.size(); ++i) {
      if (std::isnan(scans[k].ranges_m[i])) EXPECT_TRUE(std::isnan(back[k].ranges_m[i]));
      else EXPECT_EQ(back[k].ranges_m[i], scans[k].ranges_m[i]);
    }
    EXPECT_TRUE(back[k].IsReturn(0));
    EXPECT_FALSE(back[k].IsReturn(2));  // inf
    EXPECT_FALSE(back[k].IsReturn(3));  // nan
    EXPECT_FALSE(back[k].IsReturn(5));  // below range_min
  }
  std::ifstream in(DataCsv(dir));
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, kScanHeader);
}

TEST(Streams, PoseOdometryCmdVelImageRoundTrip) {
  const fs::path root = test::ScratchDir();
  std::vector<PoseRecord> poses = {{10, {1.5, -2.25, 0.1}}, {20, {1.6, -2.2, -3.1}}};
  std::vector<OdometryRecord> odom = {{5, {0.1, 0.2, 0.3}, 0.45, -0.7}, {15, {0.2, 0.2, 0.31}, 0.5, 1e-9}};
  std::vector<CmdVelRecord> cmd = {{7, 0.3, 0.9}, {8, 0.0, -1.5}};
  std::vector<ImageRecord> img = {{100, "100.png"}, {200, "200.png"}};
  WritePoseStream(root / "pose", poses);
  WriteOdometryStream(root / "odometry", odom);
  WriteCmdVelStream(root / "cmd_vel", cmd);
  WriteImageStream(root / "cam", img);
  const auto p = ReadPoseStream(root / "pose");
  const auto o = ReadOdometryStream(root / "odometry");
  const auto c = ReadCmdVelStream(root / "cmd_vel");
  const auto i = ReadImageStream(root / "cam");
  ASSERT_EQ(p.size(), 2u);
  ASSERT_EQ(o.size(), 2u);
  ASSERT_EQ(c.size(), 2u);
  ASSERT_EQ(i.size(), 2u);
  EXPECT_EQ(p[1].pose.theta, -3.1);
  EXPECT_EQ(p[0].pose.y, -2.25);
  EXPECT_EQ(o[1].omega_radps, 1e-9);
  EXPECT_EQ(o[0].v_mps, 0.45);
  EXPECT_EQ(c[1].omega_radps, -1.5);
  EXPECT_EQ(i[1].filename, "200.png");
  EXPECT_EQ(i[1].t_ns, 200);
}

TEST(Streams, ExtraTrailingColumnsAreIgnored) {
  const fs::path dir = test::ScratchDir() / "pose";
  WriteFile(DataCsv(dir), "#timestamp [ns],x [m],y [m],theta [rad],quality\n1,0.5,0.25,0.1,0.9\n");
  const auto p = ReadPoseStream(dir);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].pose.x, 0.5);
}

TEST(Streams, WrongColumnCountNamesFileAndLine) {
  const fs::path dir = test::ScratchDir() / "odometry";
  WriteFile(DataCsv(dir), std::string(kOdometryHeader) + "\n1,0,0,0,0,0\n2,0,0,0\n");
  ExpectInputError([&] { ReadOdometryStream(dir); }, {"odometry/data.csv:3", "expected 6 columns", "got 4"});
}

TEST(Streams, ScanRowsMustKeepTheirBeamCount) {
  const fs::path dir = test::ScratchDir() / "laser";
  WriteFile(DataCsv(dir), std::string(kScanHeader) + "\n1,-1,0.1,0.1,5,1,2,3\n2,-1,0.1,0.1,5,1,2\n");
  ExpectInputError([&] { ReadScanStream(dir); }, {"laser/data.csv:3", "columns"});
}

TEST(Streams, ScanExtrasRoundTripBesideAnUnchangedDataCsv) {
  const fs::path dir = test::ScratchDir() / "laser";
  std::vector<ScanRecord> scans(2);
  std::vector<ScanExtraRecord> extras(2);
  for (int k = 0; k < 2; ++k) {
    scans[k].t_ns = 100 + k;
    scans[k].angle_min_rad = -1.5;
    scans[k].angle_increment_rad = 0.01;
    scans[k].range_min_m = 0.02f;
    scans[k].range_max_m = 5.6f;
    scans[k].ranges_m = {1.0f, std::numeric_limits<float>::infinity(), 2.5f};
    extras[k] = {100 + k, 0.1f, 9.765625e-05f, {310.0f + k, std::numeric_limits<float>::quiet_NaN(), 0.125f}};
  }
  WriteScanStream(dir, scans);
  WriteScanExtras(dir, extras);
  // data.csv is the contract's row, whatever extra.csv holds: a contract reader sees 3 beams.
  EXPECT_EQ(ReadScanStream(dir)[1].ranges_m.size(), 3u);
  const auto back = ReadScanExtras(dir, ReadScanStream(dir));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].scan_time_s, 0.1f);
  EXPECT_EQ(back[1].time_increment_s, 9.765625e-05f);
  EXPECT_EQ(back[1].intensities[0], 311.0f);
  EXPECT_TRUE(std::isnan(back[1].intensities[1]));
  EXPECT_EQ(back[0].intensities[2], 0.125f);
  // Absent: no extras. Out of step with data.csv, or a wrong intensity count: named errors.
  EXPECT_TRUE(ReadScanExtras(test::ScratchDir(), {}).empty());
  WriteFile(dir / "extra.csv", std::string(kScanExtraHeader) + "\n100,0.1,0\n102,0.1,0\n");
  ExpectInputError([&] { ReadScanExtras(dir, scans); }, {"laser/extra.csv:3", "differs from data.csv's row 2"});
  WriteFile(dir / "extra.csv", std::string(kScanExtraHeader) + "\n100,0.1,0,1,2\n101,0.1,0,1,2\n");
  ExpectInputError([&] { ReadScanExtras(dir, scans); }, {"laser/extra.csv:2", "2 intensities; expected 0 or 3"});
  WriteFile(dir / "extra.csv", std::string(kScanExtraHeader) + "\n100,0.1,0\n");
  ExpectInputError([&] { ReadScanExtras(dir, scans); }, {"extra.csv: 1 rows, data.csv has 2 scans"});
}

TEST(Streams, NonMonotonicTimestampNamesLine) {
  const fs::path dir = test::ScratchDir() / "cmd_vel";
  WriteFile(DataCsv(dir), std::string(kCmdVelHeader) + "\n10,0,0\n20,0,0\n20,0,0\n");
  ExpectInputError([&] { ReadCmdVelStream(dir); }, {"cmd_vel/data.csv:4", "strictly increasing"});
}

TEST(Streams, BadNumberAndBadTimestamp) {
  const fs::path dir = test::ScratchDir() / "pose";
  WriteFile(DataCsv(dir), std::string(kPoseHeader) + "\n10,0,abc,0\n");
  ExpectInputError([&] { ReadPoseStream(dir); }, {"pose/data.csv:2", "column 3", "'abc'"});
  WriteFile(DataCsv(dir), std::string(kPoseHeader) + "\n1.5e9,0,0,0\n");
  ExpectInputError([&] { ReadPoseStream(dir); }, {"pose/data.csv:2", "not an integer"});
}

// Issue 20: a pose stream whose theta (or x) was NaN on every row gave a plan.csv full of NaN,
// exit 0, and a costmap that silently dropped every frame. The contract lets a range be nan or
// inf (no return) and nothing else: poses, odometry, commands and a scan's geometry are finite,
// else bad input naming the file, line and column.
TEST(Streams, NanAndInfWhereTheContractAllowsNoneNameFileLineAndColumn) {
  const fs::path root = test::ScratchDir();
  // One case per column the contract wants finite: stream, header, rows (with B for the bad
  // value), the reader, and what the message must name.
  struct Case {
    const char* stream;
    const char* header;
    std::string rows;
    std::function<void(const fs::path&)> read;
    std::vector<std::string> names;
  };
  const auto pose = [](const fs::path& d) { ReadPoseStream(d); };
  const auto odom = [](const fs::path& d) { ReadOdometryStream(d); };
  const auto cmd = [](const fs::path& d) { ReadCmdVelStream(d); };
  const auto scan = [](const fs::path& d) { ReadScanStream(d); };
  const std::vector<Case> cases = {
      {"pose",
       kPoseHeader,
       "10,0,0,0\n20,1,B,0\n",
       pose,
       {"pose/data.csv:3", "column 3", "y must be finite"}},
      {"pose", kPoseHeader, "10,0,0,B\n", pose, {"pose/data.csv:2", "column 4", "theta must be finite"}},
      {"odometry",
       kOdometryHeader,
       "10,0,0,0,0,B\n",
       odom,
       {"odometry/data.csv:2", "column 6", "omega must be finite"}},
      {"odometry",
       kOdometryHeader,
       "10,B,0,0,0,0\n",
       odom,
       {"odometry/data.csv:2", "column 2", "x must be finite"}},
      {"cmd_vel", kCmdVelHeader, "10,B,0\n", cmd, {"cmd_vel/data.csv:2", "column 2", "v must be finite"}},
      {"laser",
       kScanHeader,
       "10,-1,B,0.1,5,1,2\n",
       scan,
       {"laser/data.csv:2", "column 3", "angle_increment must be finite"}},
      {"laser",
       kScanHeader,
       "10,-1,0.1,0.1,B,1,2\n",
       scan,
       {"laser/data.csv:2", "column 5", "range_max must be finite"}},
  };
  for (const char* bad : {"nan", "inf", "-inf", "NaN"}) {
    for (const Case& c : cases) {
      std::string rows = c.rows;
      rows.replace(rows.find('B'), 1, bad);
      WriteFile(DataCsv(root / c.stream), std::string(c.header) + "\n" + rows);
      ExpectInputError([&] { c.read(root / c.stream); }, c.names);
    }
  }
  // Ranges may be nan or inf: no return.
  WriteFile(DataCsv(root / "laser"), std::string(kScanHeader) + "\n10,-1,0.1,0.1,5,nan,inf,-inf,2\n");
  const auto scans = ReadScanStream(root / "laser");
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_TRUE(std::isnan(scans[0].ranges_m[0]));
  EXPECT_TRUE(std::isinf(scans[0].ranges_m[1]));
  EXPECT_EQ(scans[0].ranges_m[3], 2.0f);
}

TEST(Streams, MissingFileAndMissingHeader) {
  const fs::path dir = test::ScratchDir() / "nothing";
  ExpectInputError([&] { ReadPoseStream(dir); }, {"nothing/data.csv", "cannot open"});
  WriteFile(DataCsv(dir), "1,0,0,0\n");
  ExpectInputError([&] { ReadPoseStream(dir); }, {"nothing/data.csv:1", "header"});
}

TEST(Streams, WriterLeavesNothingWhenNotClosed) {
  const fs::path dir = test::ScratchDir() / "pose";
  {
    StreamCsvWriter w(dir, kPoseHeader);
    w.Write(PoseRecord{1, {}});
    // destroyed without Close(): as if an exception unwound the writer
  }
  EXPECT_FALSE(fs::exists(DataCsv(dir)));
  size_t files = 0;
  for (auto it = fs::directory_iterator(dir); it != fs::directory_iterator(); ++it) ++files;
  EXPECT_EQ(files, 0u);
}

TEST(Streams, WriterRejectsOutOfOrderRowsAsABug) {
  StreamCsvWriter w(test::ScratchDir() / "pose", kPoseHeader);
  w.Write(PoseRecord{5, {}});
  EXPECT_THROW(w.Write(PoseRecord{5, {}}), InternalError);
}

// ---- tracks ------------------------------------------------------------------------------------

TrackRecord Track(TimeNs t, std::int64_t id, double x) {
  TrackRecord r;
  r.t_ns = t;
  r.id = id;
  r.x_m = x;
  r.y_m = -2.5;
  r.vx_mps = 0.7;
  r.vy_mps = -0.1;
  r.radius_m = 0.23;
  r.moving = id % 2 == 1;
  r.confirmed = true;
  Eigen::Matrix4d A = Eigen::Matrix4d::Random();
  r.covariance = A * A.transpose() + Eigen::Matrix4d::Identity() * 1e-3;
  return r;
}

std::string TrackRow(const std::string& t, const std::string& id, const std::string& vx = "0.5") {
  return t + "," + id + ",1,2," + vx + ",0,0.2,1,1,0.01,0,0,0,0.01,0,0,0.1,0,0.1\n";
}

TEST(Streams, TrackRoundTripIsExactAndRowsOfOneUpdateShareTheTimestamp) {
  const fs::path dir = test::ScratchDir() / "tracks";
  std::vector<TrackRecord> rows = {Track(100, 0, 1.0), Track(100, 3, 2.0), Track(140, 3, 2.1), Track(200, 1, 0.1)};
  rows[1].confirmed = false;
  WriteTrackStream(dir, rows);
  const auto back = ReadTrackStream(dir);
  ASSERT_EQ(back.size(), rows.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    EXPECT_EQ(back[k].t_ns, rows[k].t_ns);
    EXPECT_EQ(back[k].id, rows[k].id);
    EXPECT_EQ(back[k].x_m, rows[k].x_m);
    EXPECT_EQ(back[k].y_m, rows[k].y_m);
    EXPECT_EQ(back[k].vx_mps, rows[k].vx_mps);
    EXPECT_EQ(back[k].vy_mps, rows[k].vy_mps);
    EXPECT_EQ(back[k].radius_m, rows[k].radius_m);
    EXPECT_EQ(back[k].moving, rows[k].moving);
    EXPECT_EQ(back[k].confirmed, rows[k].confirmed);
    EXPECT_EQ(back[k].covariance, rows[k].covariance) << "all 16 entries, symmetric";
  }
  std::ifstream in(DataCsv(dir));
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, kTrackHeader);
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), 18);
}

TEST(Streams, BadTrackRowsNameFileAndLine) {
  const fs::path dir = test::ScratchDir() / "tracks";
  const std::string h = std::string(kTrackHeader) + "\n";
  WriteFile(DataCsv(dir), h + TrackRow("10", "0") + "20,1,1,2,0.5,0,0.2,1,1\n");
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:3", "expected 19 columns", "got 9"});
  WriteFile(DataCsv(dir), h + TrackRow("10", "0") + TrackRow("20", "0", "nan"));
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:3", "column 5", "vx must be finite", "nan"});
  WriteFile(DataCsv(dir), h + TrackRow("10", "0", "inf"));
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:2", "vx must be finite"});
  WriteFile(DataCsv(dir), h + TrackRow("20", "0") + TrackRow("10", "1"));
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:3", "before the previous", "must not decrease"});
  WriteFile(DataCsv(dir), h + TrackRow("20", "4") + TrackRow("20", "4"));
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:3", "ids must increase within an update"});
  WriteFile(DataCsv(dir), h + TrackRow("20", "-1"));
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:2", "column 2", "non-negative integer"});
  WriteFile(DataCsv(dir), h + "20,1,1,2,0.5,0,0.2,yes,1,0.01,0,0,0,0.01,0,0,0.1,0,0.1\n");
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:2", "column 8", "moving must be 0 or 1"});
  WriteFile(DataCsv(dir), h + "20,1,1,2,0.5,0,0.2,1,1,-0.01,0,0,0,0.01,0,0,0.1,0,0.1\n");
  ExpectInputError([&] { ReadTrackStream(dir); }, {"tracks/data.csv:2", "column 10", "variance"});
}

TEST(Streams, TrackWriterRejectsRowsOutOfUpdateOrderAsABug) {
  StreamCsvWriter w(test::ScratchDir() / "tracks", kTrackHeader);
  w.Write(Track(5, 2, 0.0));
  w.Write(Track(5, 3, 0.0));
  EXPECT_THROW(w.Write(Track(5, 3, 0.0)), InternalError);
  EXPECT_THROW(w.Write(Track(4, 7, 0.0)), InternalError);
}

}  // namespace
}  // namespace fusion::io
