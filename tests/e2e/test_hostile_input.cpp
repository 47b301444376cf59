// Regression tests for issue 20, items 6 and 8 ("hostile input"), from the findings of
// tests/fuzz/fuzz.py: every case is bad input, so the tool exits 2 (never 1, the code of a bug)
// with ONE line on stderr, "<tool>: ...", naming the file, key or flag as the user wrote it (no
// line of libpng, OpenCV, rosbag or CLI11's "Run with --help"), leaves no output behind and
// leaves its input byte for byte as it was.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/test_paths.hpp"
#include "common/tool_inputs.hpp"
#include "fusion/core/time.hpp"
#include "fusion/io/atomic.hpp"

namespace fusion {
namespace {

namespace fs = std::filesystem;
using test::Lines;
using test::RunCommand;
using test::Snapshot;
using test::ToolPath;
using test::WriteFile;

constexpr int kBadInput = 2;
const std::string kTooLong(300, 'n');  // a path component longer than NAME_MAX (255)

struct Hostile {
  std::string name;
  std::string tool;
  std::string input;  // the seed copied to {IN}: "log", "set" (calibration set) or "world"
  std::string args;   // {IN}, {DIR} (the case's folder) and {OUT} replaced
  std::function<void(const fs::path& in)> damage;  // applied to {IN}
  std::string expect;                              // in the one error line
};

void Append(const fs::path& p, const std::string& text) { WriteFile(p, io::ReadTextFile(p) + text); }

void Loop(const fs::path& p) {  // p becomes a symlink to itself: ELOOP
  fs::remove(p);
  fs::create_symlink(p.filename(), p);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

class HostileInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs the tests of this suite in parallel processes.
    root_ = new fs::path(fs::path(FUSION_BINARY_DIR) / "test-scratch" /
                         ("HostileInput_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    log_ = new fs::path(test::SimLog(*root_ / "seed"));
    std::string out;
    ASSERT_EQ(RunCommand(
                  ToolPath("fusion-sim").string() + " calibration-set --quiet --instants 2 --seed 1 --out " +
                      (*root_ / "seed" / "set").string() + " --truth " + (*root_ / "seed" / "truth").string(),
                  &out),
              0)
        << out;
  }
  static void TearDownTestSuite() {
    if (!std::getenv("FUSION_KEEP_TEST_OUTPUT")) fs::remove_all(*root_);
    delete root_;
    delete log_;
  }

  // Runs every case and checks what the issue demands of it.
  static void Check(const std::vector<Hostile>& cases) {
    for (const Hostile& c : cases) {
      SCOPED_TRACE(c.name);
      const fs::path dir = *root_ / c.name;
      fs::remove_all(dir);
      fs::create_directories(dir);
      const fs::path in = dir / "in";
      if (c.input == "log") fs::copy(*log_, in, fs::copy_options::recursive);
      if (c.input == "set") fs::copy(*root_ / "seed" / "set", in, fs::copy_options::recursive);
      if (c.input == "world") {
        fs::create_directories(in);
        fs::copy(*root_ / "seed" / "corridor.yaml", in / "corridor.yaml");
      }
      fs::create_directories(in);
      if (c.damage) c.damage(in);
      const auto before = Snapshot(in);
      std::string args = c.args;
      for (const auto& [key, value] : {std::pair<std::string, std::string>{"{IN}", in.string()},
                                       {"{DIR}", dir.string()},
                                       {"{OUT}", (dir / "out").string()}})
        for (size_t p; (p = args.find(key)) != std::string::npos;) args.replace(p, key.size(), value);
      std::string err;
      // stderr alone (RunCommand adds 2>&1 after the group).
      const int code = RunCommand("{ " + ToolPath(c.tool).string() + " " + args + " >/dev/null; }", &err);
      EXPECT_EQ(code, kBadInput) << err;
      EXPECT_EQ(Lines(err), 1u) << err;
      EXPECT_EQ(err.rfind(c.tool + ": ", 0), 0u) << err;
      EXPECT_NE(err.find(c.expect), std::string::npos) << err;
      for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename(), "in") << "left behind: " << e.path();
      EXPECT_EQ(Snapshot(in), before) << "the input was changed";
    }
  }

  static fs::path* root_;
  static fs::path* log_;
};
fs::path* HostileInput::root_ = nullptr;
fs::path* HostileInput::log_ = nullptr;

// Complex YAML keys, symlink loops and names longer than the file system allows were exit 1
// ("internal error: yaml-cpp: ... bad conversion", "filesystem error: status: ...") or blamed on a
// missing file.
TEST_F(HostileInput, YamlComplexKeysSymlinkLoopsAndOverlongNamesAreBadInputNamedAsTheyAre) {
  const auto complex_key = [](const std::string& file) {
    return [file](const fs::path& in) { Append(in / file, "? [a, b]\n: 1\n"); };
  };
  Check({
      {"rig_complex_key", "fusion-rig", "log", "--rig {IN}/rig.yaml --quiet", complex_key("rig.yaml"),
       "rig.yaml:"},
      {"project_complex_key", "fusion-project", "log", "--log {IN} --out {OUT} --quiet",
       complex_key("rig.yaml"),
       "a mapping key must be a plain name, not a list or mapping (a YAML complex key)"},
      {"world_complex_key", "fusion-sim", "world", "--world {IN}/corridor.yaml --out {OUT} -q",
       complex_key("corridor.yaml"), "corridor.yaml:"},
      {"map_complex_key", "fusion-sim", "log",
       "--map {IN}/map/map.yaml --start 1,0,0 --goal 2,0 --out {OUT} -q", complex_key("map/map.yaml"),
       "map.yaml:"},
      {"calibrate_target_complex_key", "fusion-calibrate", "set",
       "--log {IN} --reference ref --cameras cam_left,cam_right --out {OUT} --quiet",
       complex_key("target.yaml"), "target.yaml:"},
      {"rig_symlink_loop", "fusion-rig", "log", "--rig {IN}/rig.yaml --quiet",
       [](const fs::path& in) { Loop(in / "rig.yaml"); }, "--rig: " /* + the path */},
      {"rig_symlink_loop_says_so", "fusion-rig", "log", "--rig {IN}/rig.yaml --quiet",
       [](const fs::path& in) { Loop(in / "rig.yaml"); }, "rig.yaml: Too many levels of symbolic links"},
      {"project_rig_symlink_loop", "fusion-project", "log", "--log {IN} --out {OUT} --quiet",
       [](const fs::path& in) { Loop(in / "rig.yaml"); }, "rig.yaml: Too many levels of symbolic links"},
      {"plan_out_too_long", "fusion-plan", "log", "--log {IN} --goal 2,0 --quiet --out {DIR}/" + kTooLong,
       nullptr, "File name too long"},
      {"project_rig_too_long", "fusion-project", "log",
       "--log {IN} --out {OUT} --quiet --rig {IN}/" + kTooLong + "/rig.yaml", nullptr, "File name too long"},
  });
}

// Flags named as the user wrote them, never an options struct's field; CLI11's parse errors as
// one line (they were two: "Could not convert: ..." and "Run with --help for more information.").
TEST_F(HostileInput, AbsurdFlagsAreNamedAsWritten) {
  Check({
      {"plan_goal_nan", "fusion-plan", "log", "--log {IN} --goal nan,nan --out {OUT} --quiet", nullptr,
       "--goal: 'nan,nan': the numbers must be finite"},
      {"sim_robot_radius_zero", "fusion-sim", "world",
       "--world {IN}/corridor.yaml --out {OUT} -q --robot-radius 0", nullptr,
       "--robot-radius: 0 is not in (0, 10] m"},
      {"sim_timeout_inf", "fusion-sim", "world", "--world {IN}/corridor.yaml --out {OUT} -q --timeout inf",
       nullptr, "--timeout: inf is not in (0, 3600] s"},
      {"sim_png_level_text", "fusion-sim", "world", "--world {IN}/corridor.yaml --out {OUT} -q --png-level x",
       nullptr, "--png-level: 'x' is not a number"},
      {"sim_depth_decimation", "fusion-sim", "world",
       "--world {IN}/corridor.yaml --out {OUT} -q --depth-decimation 100", nullptr,
       "--depth-decimation: 100"},
      {"sim_unknown_flag", "fusion-sim", "world", "--world {IN}/corridor.yaml --out {OUT} -q --frobnicate",
       nullptr, "--frobnicate"},
      {"sim_world_missing", "fusion-sim", "world", "--world {IN}/nope.yaml --out {OUT} -q", nullptr,
       "--world: " /* + the path */},
      {"rig_min_height_nan", "fusion-rig", "log", "--rig {IN}/rig.yaml --quiet --min-height nan", nullptr,
       "--min-height: nan is not in [-100, 100] m"},
      {"rig_band_upside_down", "fusion-rig", "log",
       "--rig {IN}/rig.yaml --quiet --min-height 1 --max-height 0.5", nullptr,
       "--max-height must be above --min-height"},
      {"rig_figure_range_zero", "fusion-rig", "log", "--rig {IN}/rig.yaml --quiet --figure-range 0", nullptr,
       "--figure-range"},
      {"calibrate_sync_tolerance_inf", "fusion-calibrate", "set",
       "--log {IN} --reference ref --cameras cam_left,cam_right --out {OUT} --quiet --sync-tolerance-ms inf",
       nullptr, "--sync-tolerance-ms must be in [0, 1000] ms"},
  });
}

// A ChArUco target of rows: 1 reached OpenCV's CV_Assert (exit 1); a map.pgm whose header is not
// numbers had OpenCV print "imdecode_(''): can't read header: OpenCV(4.6.0) ..." before the error.
TEST_F(HostileInput, TargetsAndMapImagesOpenCvRefusesAreRefusedFirst) {
  Check({
      {"charuco_one_row", "fusion-calibrate", "set",
       "--log {IN} --reference ref --cameras cam_left,cam_right --out {OUT} --quiet",
       [](const fs::path& in) {
         WriteFile(in / "target.yaml",
                   "target_type: charuco\ndictionary: DICT_4X4_50\nrows: 1\ncols: 7\nsquare_length: 0.04\n"
                   "marker_length: 0.03\n");
       },
       "target.yaml: rows: must be an integer in [2, 100]"},
      {"target_dictionary_named_by_file", "fusion-calibrate", "set",
       "--log {IN} --reference ref --cameras cam_left,cam_right --out {OUT} --quiet",
       [](const fs::path& in) {
         WriteFile(in / "target.yaml",
                   Replace(io::ReadTextFile(in / "target.yaml"), "DICT_6X6_250", "DICT_6X6_2500"));
       },
       "target.yaml: unknown dictionary 'DICT_6X6_2500'"},
      {"map_pgm_header_not_numbers", "fusion-sim", "log",
       "--map {IN}/map/map.yaml --start 1,0,0 --goal 2,0 --out {OUT} -q",
       [](const fs::path& in) {
         std::string pgm = io::ReadTextFile(in / "map" / "map.pgm");
         pgm[3] = '-';  // "P5\n-..." : the width
         WriteFile(in / "map" / "map.pgm", pgm);
       },
       "map.pgm: not a PGM header"},
      // A depth "PNG" of JPEG 2000 bytes: imdecode tried its every decoder and OpenJPEG logged
      // "[ERROR:0@...] ... OpenJPEG2000: JP2H box missing. Required." twice before the error line.
      {"depth_png_of_jpeg2000_bytes", "fusion-project", "log", "--log {IN} --out {OUT} --quiet",
       [](const fs::path& in) {
         std::vector<fs::path> pngs;
         for (const auto& e : fs::directory_iterator(in / "cam_left" / "data")) pngs.push_back(e.path());
         std::sort(pngs.begin(), pngs.end());
         ASSERT_GE(pngs.size(), 2u);
         WriteFile(pngs[1], std::string("\0\0\0\x0cjP  \r\n\x87\n", 12) + std::string(64, '\x01'));
       },
       ".png: image does not decode: not a PNG (nor a PGM)"},
  });
}

// A value quoted in the error line with a NUL or a newline in it (a damaged rig.yaml, found by the
// 10,000-case fuzzing run of seed 11) made the line two: control characters are written \xNN.
TEST_F(HostileInput, ControlCharactersOfAQuotedValueKeepTheLineOne) {
  const auto model = [](const std::string& value) {
    return [value](const fs::path& in) {
      WriteFile(in / "rig.yaml", Replace(io::ReadTextFile(in / "rig.yaml"), "camera_model: pinhole",
                                         "camera_model: " + value));
    };
  };
  Check({
      {"rig_value_with_nul", "fusion-rig", "log", "--rig {IN}/rig.yaml --quiet",
       model(std::string("p\0nhole", 7)), "camera_model: only 'pinhole' is supported, got 'p\\x"},
      {"project_value_with_newline", "fusion-project", "log", "--log {IN} --out {OUT} --quiet",
       model("\"pin\\nhole\\r\""), "only 'pinhole' is supported, got 'pin\\x0ahole\\x0d'"},
  });
}

// A log on one clock near INT64_MAX (valid int64 nanoseconds) is a log like any other: the clock
// check's slack overflowed and refused its streams as sharing no time (exit 2, blaming pose).
// Issue 20, the long fuzzing run (seed 12, case 6724, when the disk filled): libpng printed its own
// "libpng error: Write Error" line before the tool's. Images are encoded in memory and written by
// io::WritePng itself now: one line, with the system's reason. A file-size limit stands in for the
// full disk (SIGXFSZ ignored, so the write fails with EFBIG).
TEST_F(HostileInput, AWriteThatFailsIsOneLineWithTheReason) {
  const fs::path dir = *root_ / "write_fails";
  fs::remove_all(dir);
  fs::create_directories(dir / "in");
  // The paper's room: its scans fit under the limit, its map image does not.
  fs::copy(test::DatasetsDir() / "worlds" / "paper_room_5m.yaml", dir / "in" / "room.yaml");
  std::string err;
  // sh's ulimit -f counts 512-byte blocks: 60 KB.
  const int code =
      RunCommand("{ trap '' XFSZ; ulimit -f 120; " + ToolPath("fusion-sim").string() + " --world " +
                     (dir / "in" / "room.yaml").string() + " --out " + (dir / "out").string() +
                     " -q --timeout 0.1 --no-depth-log --planner lidar >/dev/null; }",
                 &err);
  EXPECT_EQ(code, kBadInput) << err;
  EXPECT_EQ(Lines(err), 1u) << err;
  EXPECT_NE(err.find("cannot write image (File too large)"), std::string::npos) << err;
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename(), "in") << "left behind: " << e.path();
}

TEST_F(HostileInput, ALogNearTheEndOfInt64IsPlannedAndProjected) {
  const fs::path dir = *root_ / "int64_end";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy(*log_, dir / "in", fs::copy_options::recursive);
  constexpr TimeNs kShift = std::numeric_limits<TimeNs>::max() - 10 * kNsPerSecond;  // the log spans 3 s
  for (const auto& e : fs::directory_iterator(dir / "in")) {
    const fs::path csv = e.path() / "data.csv";
    if (!fs::is_regular_file(csv)) continue;
    std::istringstream in(io::ReadTextFile(csv));
    std::string line, shifted;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] != '#') {
        const auto comma = line.find(',');
        line = std::to_string(kShift + std::stoll(line.substr(0, comma))) + line.substr(comma);
      }
      shifted += line + "\n";
    }
    WriteFile(csv, shifted);
  }
  std::string out;
  EXPECT_EQ(RunCommand(ToolPath("fusion-plan").string() + " --quiet --goal 4,0 --log " +
                           (dir / "in").string() + " --out " + (dir / "plan").string(),
                       &out),
            0)
      << out;
  EXPECT_EQ(RunCommand(ToolPath("fusion-project").string() + " --quiet --log " + (dir / "in").string() +
                           " --out " + (dir / "project").string(),
                       &out),
            0)
      << out;
}

#ifdef FUSION_HAVE_BAG_TOOLS
// A valid int64 timestamp beyond a ROS time (INT64_MAX) made ros::Time throw (exit 1); a negative
// one was blamed on the "rig transforms" stamped with the first time; a damaged bag header had
// rosbag print "Error:   Received an invalid TCPROS header ..." before the tool's line.
TEST_F(HostileInput, TimesBeyondRosTimeAndDamagedBagsAreNamed) {
  const fs::path bag = *root_ / "seed" / "log.bag";
  if (!fs::exists(bag)) {
    std::string out;
    ASSERT_EQ(RunCommand(ToolPath("fusion-export").string() + " --quiet --compression none --log " +
                             log_->string() + " --out " + bag.string(),
                         &out),
              0)
        << out;
  }
  const auto last_scan = [](const fs::path& in) {
    const std::string csv = io::ReadTextFile(in / "laser" / "data.csv");
    const std::string row = csv.substr(csv.rfind('\n', csv.size() - 2) + 1);
    return row.substr(row.find(','));
  };
  Check({
      {"export_int64_max", "fusion-export", "log", "--log {IN} --out {OUT}.bag --quiet",
       [&](const fs::path& in) { Append(in / "laser" / "data.csv", "9223372036854775807" + last_scan(in)); },
       "laser/data.csv: timestamp 9223372036854775807 ns"},
      {"export_negative_time", "fusion-export", "log", "--log {IN} --out {OUT}.bag --quiet",
       [](const fs::path& in) {
         const fs::path csv = in / "laser" / "data.csv";
         WriteFile(csv, Replace(io::ReadTextFile(csv), "\n0,", "\n-5000,"));
       },
       "laser/data.csv: timestamp -5000 ns"},
      {"import_damaged_header", "fusion-import", "none", "--bag {IN}/log.bag --out {OUT} --quiet",
       [&](const fs::path& in) {
         std::string b = io::ReadTextFile(bag);
         b[b.find('=', 13)] = 'x';  // the file header's first field: "name=value" without '='
         WriteFile(in / "log.bag", b);
       },
       "log.bag"},
  });
}
#endif

}  // namespace
}  // namespace fusion
