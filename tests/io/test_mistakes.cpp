// The usual mistakes with rig.yaml, target.yaml and log clocks, each with the message or
// warning that must name it: misspelt keys ("did you mean"), unknown sensor and type names
// (the valid ones listed), lengths in millimetres, a REP-105 base frame, timestamps that are not
// nanoseconds, streams that share no time; and the rig checker's warnings.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/expect_error.hpp"
#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/log_check.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/rig_check.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/io/target.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::io {
namespace {

using fusion::testing::InputErrorOf;
constexpr double kRotTol = 1e-9;   // rad: a composition of exact rotations
constexpr double kPosTol = 1e-12;  // m

bool Has(const std::string& text, const std::string& fragment) { return text.find(fragment) != std::string::npos; }

TEST(Mistakes, MisspeltKeysGetDidYouMean) {
  const std::string e = InputErrorOf([] {
    ParseRig("sensors:\n  cam: {type: camera, intrinsics: [1, 2, 3, 4], resolution: [10, 10], distorsion_model: radtan}\n",
             "rig.yaml");
  });
  EXPECT_TRUE(Has(e, "sensors.cam.distorsion_model (line 2): unknown key (did you mean 'distortion_model'?)")) << e;
  const std::string t = InputErrorOf([] {
    ParseTarget("target_type: aruco_markers\ndictionary: DICT_6X6_250\nmarker_lenght: 0.16\n", "t.yaml");
  });
  // A required key missing comes first; with it present the misspelt extra one is named.
  EXPECT_TRUE(Has(t, "marker_length: required key is missing")) << t;
  const std::string u = InputErrorOf([] {
    ParseTarget("target_type: aruco_markers\ndictionary: DICT_6X6_250\nmarker_length: 0.16\nidz: [1]\n", "t.yaml");
  });
  EXPECT_TRUE(Has(u, "t.yaml: idz (line 4): unknown key (did you mean 'ids'?)")) << u;
  // Nothing close: no suggestion.
  const std::string v = InputErrorOf([] {
    ParseTarget("target_type: aruco_markers\ndictionary: DICT_6X6_250\nmarker_length: 0.16\ncolour: red\n", "t.yaml");
  });
  EXPECT_TRUE(Has(v, "colour (line 4): unknown key")) << v;
  EXPECT_FALSE(Has(v, "did you mean")) << v;
}

// Issue 20: a complex key made every reader's key.as<std::string>() throw yaml-cpp's "bad
// conversion" (exit 1); nine levels of ten aliases expand to 1e9 nodes from 200 bytes.
TEST(Mistakes, YamlComplexKeysAndAliasBombsAreRefusedWhereTheyAre) {
  const std::string k =
      InputErrorOf([] { ParseRig("sensors:\n  laser: {type: scan}\n? [a, b]\n: 1\n", "rig.yaml"); });
  EXPECT_TRUE(Has(k, "rig.yaml:3: a mapping key must be a plain name")) << k;
  const std::string t =
      InputErrorOf([] { ParseTarget("target_type: aruco_markers\n? {x: 1}\n: 2\n", "t.yaml"); });
  EXPECT_TRUE(Has(t, "t.yaml:2: a mapping key must be a plain name")) << t;
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 9; ++i) {
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int j = 0; j < 10; ++j) bomb += (j ? ", *a" : "*a") + std::to_string(i - 1);
    bomb += "]\n";
  }
  const std::string b = InputErrorOf([&] { LoadYamlString(bomb, "bomb.yaml"); });
  EXPECT_TRUE(Has(b, "bomb.yaml: more than 1048576 YAML nodes")) << b;
  EXPECT_NO_THROW(LoadYamlString("a: &x [1, 2]\nb: *x\n", "ok.yaml"));  // an alias is fine
}

TEST(Mistakes, ClosestNameIsAnEditAway) {
  EXPECT_EQ(ClosestName("distorsion_model", {"distortion_model", "distortion_coeffs", "type"}), "distortion_model");
  EXPECT_EQ(ClosestName("cam_lft", {"cam_left", "cam_right"}), "cam_left");
  EXPECT_EQ(ClosestName("DEPTH", {"camera", "depth"}), "depth");  // case-insensitive
  EXPECT_EQ(ClosestName("lidar", {"camera", "depth", "scan"}), "");
}

TEST(Mistakes, UnknownSensorAndTypeNamesListTheValidOnes) {
  const std::string t = InputErrorOf([] { ParseRig("sensors:\n  laser: {type: lidar}\n", "rig.yaml"); });
  EXPECT_TRUE(Has(t, "sensors.laser.type: unknown stream type 'lidar' (camera | depth | scan | pose | odometry | cmd_vel)"))
      << t;
  const std::string d = InputErrorOf([] { ParseRig("sensors:\n  cam: {type: dpeth}\n", "rig.yaml"); });
  EXPECT_TRUE(Has(d, "(did you mean 'depth'?)")) << d;
  const Rig rig = ParseRig("sensors:\n  laser: {type: scan}\n  cam_left: {type: camera, intrinsics: [1, 1, 1, 1], "
                           "resolution: [2, 2]}\n",
                           "rig.yaml");
  const std::string s = InputErrorOf([&] { rig.Sensor("cam_lft"); });
  EXPECT_TRUE(Has(s, "sensors.cam_lft: no such sensor (did you mean 'cam_left'?) (the rig has cam_left, laser)")) << s;
  const std::string tt = InputErrorOf([] { ParseTarget("target_type: charuko\n", "t.yaml"); });
  EXPECT_TRUE(Has(tt, "unknown target type 'charuko' (did you mean 'charuco'?) (aruco_markers | aruco_grid | charuco | "
                      "checkerboard | aprilgrid)"))
      << tt;
}

TEST(Mistakes, TargetLengthsInMillimetresAreRefused) {
  const std::string e = InputErrorOf([] {
    ParseTarget("target_type: aruco_markers\ndictionary: DICT_6X6_250\nmarker_length: 160\n", "target.yaml");
  });
  EXPECT_TRUE(Has(e, "target.yaml: marker_length: 160 m is not a printable target; lengths are metres (160 mm is 0.16)"))
      << e;
  const std::string c = InputErrorOf([] {
    ParseTarget("target_type: charuco\ndictionary: DICT_6X6_250\nrows: 5\ncols: 7\nsquare_length: 40\nmarker_length: 0.03\n",
                "target.yaml");
  });
  EXPECT_TRUE(Has(c, "square_length: 40 m")) << c;
  EXPECT_EQ(ParseTarget("target_type: aruco_markers\ndictionary: DICT_6X6_250\nmarker_length: 0.16\n", "t").marker_length_m,
            0.16);
}

// A REP-105 tree: the floor frame is base_footprint, base_link the body 0.1 m above it.
const char* kRep105Rig = R"(
base_frame: base_footprint
sensors:
  laser: {type: scan}
transforms:
  - {parent: base_footprint, child: base_link, xyz: [0, 0, 0.1], rpy: [0, 0, 0]}
  - {parent: base_link, child: laser, xyz: [0.2, 0, 0.15], rpy: [0, 0, 0]}
)";

TEST(Mistakes, BaseFrameNamesTheFloorFrameOfAREP105Tree) {
  const Rig rig = ParseRig(kRep105Rig, "rig.yaml");
  EXPECT_EQ(rig.base_frame, "base_footprint");
  // The project's base_link (on the floor) answers for base_footprint: the laser is 0.25 m up.
  const Isometry3 T = rig.Tree().T(kBaseFrame, "laser");
  EXPECT_NEAR(T.translation().z(), 0.25, kPosTol);
  EXPECT_NEAR(T.translation().x(), 0.2, kPosTol);
  // Written back and read again, it keeps its base frame.
  EXPECT_EQ(ParseRig(RigToYaml(rig), "again").base_frame, "base_footprint");
  const std::string e = InputErrorOf([] {
    ParseRig("base_frame: base_footprnt\ntransforms:\n  - {parent: base_footprint, child: laser, xyz: [0, 0, 0.3]}\n",
             "rig.yaml");
  });
  EXPECT_TRUE(Has(e, "rig.yaml: base_frame: 'base_footprnt' is no frame of the transforms (did you mean "
                     "'base_footprint'?)"))
      << e;
}

// ---- log clocks ----

LogDir MakeLog(const std::filesystem::path& dir, const std::vector<TimeNs>& scan_t, const std::vector<TimeNs>& pose_t) {
  WriteTextFile(dir / "rig.yaml", "sensors:\n  laser: {type: scan}\n  pose: {type: pose}\n");
  std::vector<ScanRecord> scans;
  for (TimeNs t : scan_t) {
    ScanRecord s;
    s.t_ns = t;
    s.angle_increment_rad = 0.01;
    s.range_max_m = 10;
    s.ranges_m = {1.0f, 2.0f};
    scans.push_back(s);
  }
  WriteScanStream(dir / "laser", scans);
  std::vector<PoseRecord> poses;
  for (TimeNs t : pose_t) poses.push_back({t, {}});
  WritePoseStream(dir / "pose", poses);
  return LogDir::Open(dir);
}

std::vector<TimeNs> Every(TimeNs start, TimeNs step, int n) {
  std::vector<TimeNs> t;
  for (int i = 0; i < n; ++i) t.push_back(start + step * i);
  return t;
}

constexpr TimeNs kT0 = 1'700'000'000'000'000'000;  // an epoch time in ns (2023)

TEST(Mistakes, LogTimeCheckPassesAConsistentLog) {
  const LogDir log = MakeLog(test::ScratchDir(), Every(kT0, 25'000'000, 40), Every(kT0 + 5'000'000, 10'000'000, 100));
  const LogTimeCheck c = CheckStreamTimes(log, {"laser", "pose"});
  EXPECT_TRUE(c.ok()) << c.overlap_problem;
  ASSERT_EQ(c.spans.size(), 2u);
  EXPECT_EQ(c.spans[0].median_step_ns, 25'000'000);
  EXPECT_EQ(c.spans[1].median_step_ns, 10'000'000);
  EXPECT_TRUE(c.overlap);
  EXPECT_EQ(c.overlap_first_ns, kT0 + 5'000'000);
  EXPECT_EQ(c.overlap_last_ns, kT0 + 25'000'000 * 39);
  RequireStreamTimes(log, c);  // no throw
}

TEST(Mistakes, ScanTimestampsInMillisecondsAreNamed) {
  // A 40 Hz scan stamped in ms (25 apart), the pose in ns: exit 2 naming the scan's data.csv.
  const auto dir = test::ScratchDir();
  const LogDir log = MakeLog(dir, Every(kT0 / 1'000'000, 25, 40), Every(kT0, 10'000'000, 100));
  const LogTimeCheck c = CheckStreamTimes(log, {"laser", "pose"});
  ASSERT_EQ(c.unit_problems.size(), 1u);
  EXPECT_TRUE(Has(c.unit_problems[0], "laser: the median step between records is 25 ns")) << c.unit_problems[0];
  EXPECT_TRUE(Has(c.unit_problems[0], "25 ms apart if they are milliseconds")) << c.unit_problems[0];
  EXPECT_FALSE(c.overlap_problem.empty());  // and, of course, no common time with the ns stream
  const std::string e = InputErrorOf([&] { RequireStreamTimes(log, c); });
  EXPECT_TRUE(Has(e, (dir / "laser" / "data.csv").string() + ": the median step between records is 25 ns")) << e;
}

TEST(Mistakes, StreamsThatShareNoTimeAreUnsolvable) {
  // The pose recorded 100 s after the scan ended: valid files, no instant with both (exit 3).
  const LogDir log = MakeLog(test::ScratchDir(), Every(kT0, 25'000'000, 40), Every(kT0 + 100'000'000'000, 10'000'000, 100));
  const LogTimeCheck c = CheckStreamTimes(log, {"laser", "pose"});
  EXPECT_TRUE(c.unit_problems.empty());
  EXPECT_FALSE(c.overlap);
  EXPECT_TRUE(Has(c.overlap_problem, "the streams share no time: pose starts at")) << c.overlap_problem;
  EXPECT_TRUE(Has(c.overlap_problem, "after laser ended at")) << c.overlap_problem;
  try {
    RequireStreamTimes(log, c);
    FAIL() << "expected an UnsolvableError";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsolvable);
  }
  // A required overlap longer than the one there is: named too.
  const LogDir log2 = MakeLog(test::ScratchDir() / "b", Every(kT0, 25'000'000, 40), Every(kT0 + 900'000'000, 10'000'000, 100));
  LogTimeCheckOptions o;
  o.min_overlap_ns = 500'000'000;
  const LogTimeCheck c2 = CheckStreamTimes(log2, {"laser", "pose"}, o);
  EXPECT_TRUE(Has(c2.overlap_problem, "the streams share only 0.075 s")) << c2.overlap_problem;
}

// Issue 20: a stream 1000 s before the others was accepted, every message of it skipped, and a
// later check blamed another stream. Against two streams that share a clock it is named by its
// own data.csv (exit 2); two streams alone that share no time cannot say which is off (exit 3).
TEST(Mistakes, AStreamOnAnotherClockIsNamedByItsFile) {
  const auto dir = test::ScratchDir();
  const LogDir log = MakeLog(dir, Every(kT0, 25'000'000, 40), Every(kT0, 10'000'000, 100));
  const StreamTimeSpan laser{"laser", 40, kT0, kT0 + 975'000'000};
  const StreamTimeSpan pose{"pose", 100, kT0, kT0 + 990'000'000};
  const StreamTimeSpan cam{"cam", 30, kT0 - 1000'000'000'000, kT0 - 999'000'000'000};
  const std::string e = InputErrorOf([&] { RequireOneClock(log, {laser, cam, pose}); });
  EXPECT_EQ(e.rfind((dir / "cam" / "data.csv").string() + ": its records (", 0), 0u) << e;
  EXPECT_TRUE(Has(e, "share no time with the other streams laser, pose")) << e;
  // The pose stream off instead: the pose is named.
  const StreamTimeSpan cam_ok{"cam", 30, kT0 + 1'000'000, kT0 + 900'000'000};
  StreamTimeSpan pose_off = pose;
  pose_off.first_ns -= 1000'000'000'000;
  pose_off.last_ns -= 1000'000'000'000;
  const std::string p = InputErrorOf([&] { RequireOneClock(log, {laser, cam_ok, pose_off}); });
  EXPECT_EQ(p.rfind((dir / "pose" / "data.csv").string() + ": its records (", 0), 0u) << p;
  // Two streams: which one is off cannot be told.
  try {
    RequireOneClock(log, {laser, pose_off});
    FAIL() << "expected an UnsolvableError";
  } catch (const Error& err) {
    EXPECT_EQ(err.code(), ExitCode::kUnsolvable);
    EXPECT_TRUE(Has(err.what(), "the streams share no time: laser from")) << err.what();
  }
  // On one clock, or within the slack, or without records: nothing.
  RequireOneClock(log, {laser, cam_ok, pose});
  RequireOneClock(log, {laser, StreamTimeSpan{"cam", 3, kT0 + 1'000'000'000, kT0 + 2'000'000'000}},
                  25'000'000);
  RequireOneClock(log, {laser, StreamTimeSpan{"cam", 0, 0, 0}, pose});
  // Issue 20: a log on one clock near INT64_MAX (valid int64 ns): last + slack overflowed and
  // the streams that share their time were refused as sharing none.
  constexpr TimeNs kEnd = std::numeric_limits<TimeNs>::max();
  const StreamTimeSpan late_laser{"laser", 40, kEnd - 2'000'000'000, kEnd - 25'000'000};
  const StreamTimeSpan late_pose{"pose", 100, kEnd - 2'000'000'000, kEnd};
  const StreamTimeSpan late_cam{"cam", 30, kEnd - 1'900'000'000, kEnd - 100'000'000};
  RequireOneClock(log, {late_laser, late_cam, late_pose}, 25'000'000);
  RequireOneClock(log, {late_laser, late_pose}, 25'000'000);
}

// ---- the rig checker ----

// Two cameras tilted up 15 deg and yawed 30 deg outwards, and a laser, as docs/your-robot.md writes them.
Rig PaperLikeRig(const std::string& left_rpy, const std::string& right_rpy, const std::string& left_xyz = "[0.12, 0.1, 0.2]") {
  return ParseRig(
      "sensors:\n"
      "  cam_left: {type: depth, intrinsics: [425, 425, 424, 240], resolution: [848, 480]}\n"
      "  cam_right: {type: depth, intrinsics: [425, 425, 424, 240], resolution: [848, 480]}\n"
      "  laser: {type: scan, angle_min: -2.094, angle_max: 2.094, range_max: 5.6}\n"
      "transforms:\n"
      "  - {parent: base_link, child: laser, xyz: [0.12, 0, 0.3], rpy: [0, 0, 0]}\n"
      "  - {parent: base_link, child: cam_left, xyz: " + left_xyz + ", rpy: " + left_rpy + "}\n"
      "  - {parent: base_link, child: cam_right, xyz: [0.12, -0.1, 0.2], rpy: " + right_rpy + "}\n",
      "rig.yaml");
}

std::string Rpy(const Vec3& r) {
  char text[128];
  std::snprintf(text, sizeof(text), "[%.9f, %.9f, %.9f]", r.x(), r.y(), r.z());
  return text;
}

TEST(RigCheck, OpticalFrameRpyLooksWhereTheBodyLooks) {
  const Vec3 body(0.0, -DegToRad(15), DegToRad(30));  // tilted up 15 deg, yawed 30 deg left
  const Isometry3 T = IsometryFromXyzRpy(Vec3::Zero(), OpticalFrameRpy(body));
  const Mat3 R_body = IsometryFromXyzRpy(Vec3::Zero(), body).linear();
  // Optical z = body x (forward), optical x = -body y (right), optical y = -body z (down).
  EXPECT_NEAR((T.linear().col(2) - R_body.col(0)).norm(), 0.0, kRotTol);
  EXPECT_NEAR((T.linear().col(0) + R_body.col(1)).norm(), 0.0, kRotTol);
  EXPECT_NEAR((T.linear().col(1) + R_body.col(2)).norm(), 0.0, kRotTol);
  // The axis: 30 deg left of forward, 15 deg above the horizontal.
  const Vec3 z = T.linear().col(2);
  EXPECT_NEAR(RadToDeg(std::atan2(z.y(), z.x())), 30.0, 1e-7);
  EXPECT_NEAR(RadToDeg(std::asin(z.z())), 15.0, 1e-7);
}

TEST(RigCheck, AGoodRigHasNoWarnings) {
  const Rig rig = PaperLikeRig(Rpy(OpticalFrameRpy({0, -DegToRad(15), DegToRad(30)})),
                               Rpy(OpticalFrameRpy({0, -DegToRad(15), -DegToRad(30)})));
  const RigCheck c = CheckRig(rig);
  for (const auto& w : c.warnings) ADD_FAILURE() << w.key << ": " << w.what;
  const std::string tree = TransformTreeText(rig);
  EXPECT_TRUE(Has(tree, "- cam_left")) << tree;
  EXPECT_TRUE(Has(tree, "looks 30.0 deg left, 15.0 deg up")) << tree;
  EXPECT_TRUE(Has(tree, "looks -30.0 deg left, 15.0 deg up")) << tree;
}

bool Warns(const RigCheck& c, const std::string& key, const std::string& fragment) {
  for (const auto& w : c.warnings)
    if (Has(w.key, key) && Has(w.what, fragment)) return true;
  return false;
}

std::string All(const RigCheck& c) {
  std::string s;
  for (const auto& w : c.warnings) s += w.key + ": " + w.what + "\n";
  return s;
}

TEST(RigCheck, DegreesWrittenAsRadiansAreWarned) {
  const Rig rig = PaperLikeRig("[-90, 0, -60]", Rpy(OpticalFrameRpy({0, -DegToRad(15), -DegToRad(30)})));
  const RigCheck c = CheckRig(rig);
  EXPECT_TRUE(Warns(c, "transforms[1] (cam_left).rpy", "roll -90 is more than 2 pi: degrees written as radians?")) << All(c);
  EXPECT_TRUE(Warns(c, "transforms[1] (cam_left).rpy", "yaw -60 is more than 2 pi")) << All(c);
  EXPECT_FALSE(Warns(c, "cam_right", "")) << All(c);
}

TEST(RigCheck, CameraLinkAnglesForAnOpticalFrameAreWarnedWithTheFix) {
  // The body's rpy (x forward, z up) written for the optical frame: the optical axis points up.
  const Vec3 body(0, -DegToRad(15), DegToRad(30));
  const Rig rig = PaperLikeRig(Rpy(body), Rpy(OpticalFrameRpy({0, -DegToRad(15), -DegToRad(30)})));
  const RigCheck c = CheckRig(rig);
  EXPECT_TRUE(Warns(c, "sensors.cam_left", "the optical axis (z) points 75 deg above the horizontal")) << All(c);
  EXPECT_TRUE(Warns(c, "sensors.cam_left", "camera_link's convention")) << All(c);
  const Vec3 fix = OpticalFrameRpy(body).unaryExpr([](double v) { return std::abs(v) < 5e-7 ? 0.0 : v; });
  char text[96];
  std::snprintf(text, sizeof(text), "rpy %.4f, %.4f, %.4f rad", fix.x(), fix.y(), fix.z());
  EXPECT_TRUE(Warns(c, "sensors.cam_left", text)) << All(c);
  EXPECT_FALSE(Warns(c, "sensors.cam_right", "")) << All(c);
}

TEST(RigCheck, ACameraThatMissesTheBandIsWarned) {
  // Mounted at 2.5 m and tilted up 40 deg: its frustum (to 4 m) stays above 1.2 m.
  const Rig rig = PaperLikeRig(Rpy(OpticalFrameRpy({0, -DegToRad(40), DegToRad(30)})),
                               Rpy(OpticalFrameRpy({0, -DegToRad(15), -DegToRad(30)})), "[0.12, 0.1, 2.5]");
  const RigCheck c = CheckRig(rig);
  EXPECT_TRUE(Warns(c, "sensors.cam_left", "never meets the band 0.05..1.20 m")) << All(c);
  EXPECT_FALSE(Warns(c, "sensors.cam_right", "")) << All(c);
}

TEST(RigCheck, MillimetresWrittenAsMetresAreWarned) {
  const Rig rig = PaperLikeRig(Rpy(OpticalFrameRpy({0, -DegToRad(15), DegToRad(30)})),
                               Rpy(OpticalFrameRpy({0, -DegToRad(15), -DegToRad(30)})), "[120, 100, 0.2]");
  const RigCheck c = CheckRig(rig);
  EXPECT_TRUE(Warns(c, "sensors.cam_left", "m from base_link's origin")) << All(c);
  EXPECT_TRUE(Warns(c, "sensors.cam_left, sensors.cam_right", "m apart")) << All(c);
}

TEST(RigCheck, SensorsBelowTheFloorPointToBaseFrame) {
  const Rig rig = ParseRig("sensors:\n  laser: {type: scan}\ntransforms:\n"
                           "  - {parent: base_link, child: laser, xyz: [0.1, 0, -0.05], rpy: [0, 0, 0]}\n",
                           "rig.yaml");
  const RigCheck c = CheckRig(rig);
  EXPECT_TRUE(Warns(c, "sensors.laser", "0.050 m below the floor")) << All(c);
  EXPECT_TRUE(Warns(c, "sensors.laser", "base_frame")) << All(c);
}

}  // namespace
}  // namespace fusion::io
