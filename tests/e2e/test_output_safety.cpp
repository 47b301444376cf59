// Regression tests for issue 20, item 4 ("lost input"): no tool ever replaces or deletes what it
// did not write. For every tool and form: an --out that is, contains or lies inside an input is
// refused (exit 2, one line naming --out) and the input is byte for byte unchanged; an existing
// folder that is not the tool's own earlier output is refused and kept, unless --overwrite; the
// tool's own earlier output is replaced; a file a user dropped into it makes it foreign again.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>

#include "common/test_paths.hpp"
#include "common/tool_inputs.hpp"

namespace fusion {
namespace {

namespace fs = std::filesystem;
using test::Lines;
using test::RunCommand;
using test::ScratchDir;
using test::SimLog;
using test::Snapshot;
using test::ToolPath;
using test::WriteFile;

constexpr int kBadInput = 2;

// Runs `command(OUT)` with OUT = each dangerous place and checks what the issue demands.
// `input` is a file or folder the command reads; `work` an empty folder for the outputs.
void CheckTool(const std::string& name, const fs::path& input, const fs::path& work,
               const std::function<std::string(const fs::path&)>& command) {
  SCOPED_TRACE(name);
  const bool input_is_dir = fs::is_directory(input);
  const fs::path watched = input_is_dir ? input : input.parent_path();
  fs::create_directories(work);
  const auto before = Snapshot(watched);
  std::string out;

  // 1. --out is the input: refused, input untouched.
  EXPECT_EQ(RunCommand(command(input), &out), kBadInput) << out;
  EXPECT_EQ(Lines(out), 1u) << out;
  EXPECT_NE(out.find("--out"), std::string::npos) << out;
  EXPECT_NE(out.find("is the input"), std::string::npos) << out;
  // 2. --out lies inside the input folder.
  if (input_is_dir) {
    EXPECT_EQ(RunCommand(command(input / "sub"), &out), kBadInput) << out;
    EXPECT_NE(out.find("lies inside the input"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(input / "sub"));
  }
  // 3. --out contains the input (its folder's parent).
  EXPECT_EQ(RunCommand(command(watched.parent_path()), &out), kBadInput) << out;
  EXPECT_NE(out.find("contains the input"), std::string::npos) << out;
  EXPECT_EQ(Snapshot(watched), before) << "the input was changed";

  // 4. A folder of the user's: refused and kept; --overwrite replaces it.
  const fs::path mine = work / "mydata";
  WriteFile(mine / "thesis.txt", "four years of work");
  EXPECT_EQ(RunCommand(command(mine), &out), kBadInput) << out;
  EXPECT_EQ(Lines(out), 1u) << out;
  EXPECT_NE(out.find("thesis.txt"), std::string::npos) << out;
  EXPECT_NE(out.find("--overwrite"), std::string::npos) << out;
  ASSERT_TRUE(fs::exists(mine / "thesis.txt"));
  EXPECT_EQ(Snapshot(mine).at("thesis.txt"), "four years of work");
  EXPECT_EQ(RunCommand(command(mine) + " --overwrite", &out), 0) << out;
  EXPECT_FALSE(fs::exists(mine / "thesis.txt"));

  // 5. Its own earlier output is replaced; once a user adds a file to it, it is not any more.
  EXPECT_EQ(RunCommand(command(mine), &out), 0) << out;
  WriteFile(mine / "notes" / "todo.txt", "mine");
  EXPECT_EQ(RunCommand(command(mine), &out), kBadInput) << out;
  EXPECT_NE(out.find("notes/todo.txt"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(mine / "notes" / "todo.txt"));

  // Nothing left beside the outputs (no temporaries of the refused or finished runs).
  for (const auto& e : fs::directory_iterator(work)) EXPECT_EQ(e.path().filename(), "mydata") << e.path();
  EXPECT_EQ(Snapshot(watched), before) << "the input was changed";
}

TEST(OutputSafety, FusionPlanNeverReplacesItsInput) {
  const fs::path dir = ScratchDir();
  const fs::path log = SimLog(dir / "in");
  CheckTool("fusion-plan", log, dir / "work", [&](const fs::path& out) {
    return ToolPath("fusion-plan").string() + " --quiet --layers lidar --log " + log.string() + " --goal 4,0 --out " +
           out.string();
  });
}

TEST(OutputSafety, FusionProjectNeverReplacesItsInput) {
  const fs::path dir = ScratchDir();
  const fs::path log = SimLog(dir / "in");
  CheckTool("fusion-project", log, dir / "work", [&](const fs::path& out) {
    return ToolPath("fusion-project").string() + " --quiet --log " + log.string() + " --out " + out.string();
  });
}

TEST(OutputSafety, FusionSimNeverReplacesAFolderItDidNotWrite) {
  const fs::path dir = ScratchDir();
  const fs::path world = SimLog(dir / "in").parent_path() / "corridor.yaml";
  CheckTool("fusion-sim", world, dir / "work", [&](const fs::path& o) {
    return ToolPath("fusion-sim").string() + " --quiet --no-depth-log --planner lidar --timeout 1 --world " +
           world.string() + " --out " + o.string();
  });
}

TEST(OutputSafety, FusionSimCalibrationSetsKeepOutAndTruthApart) {
  const fs::path dir = ScratchDir();
  const std::string sim = ToolPath("fusion-sim").string();
  std::string out;
  for (const std::string form : {"calibration-set --instants 2", "lidar-calibration-set --instants 3"}) {
    SCOPED_TRACE(form);
    // --truth inside --out, --out inside --truth, the same folder: refused before rendering.
    EXPECT_EQ(RunCommand(sim + " " + form + " --quiet --out " + (dir / "a").string() + " --truth " + (dir / "a" / "t").string(), &out),
              kBadInput)
        << out;
    EXPECT_EQ(Lines(out), 1u) << out;
    EXPECT_EQ(RunCommand(sim + " " + form + " --quiet --out " + (dir / "b" / "s").string() + " --truth " + (dir / "b").string(), &out),
              kBadInput)
        << out;
    EXPECT_FALSE(fs::exists(dir / "a"));
    // A truth folder of the user's is kept.
    WriteFile(dir / "truth" / "thesis.txt", "keep");
    EXPECT_EQ(RunCommand(sim + " " + form + " --quiet --out " + (dir / "set").string() + " --truth " + (dir / "truth").string(), &out),
              kBadInput)
        << out;
    EXPECT_NE(out.find("--truth"), std::string::npos) << out;
    EXPECT_TRUE(fs::exists(dir / "truth" / "thesis.txt"));
    EXPECT_FALSE(fs::exists(dir / "set"));
    fs::remove_all(dir / "truth");
    // Twice into its own outputs: replaced.
    for (int run = 0; run < 2; ++run)
      EXPECT_EQ(RunCommand(sim + " " + form + " --quiet --out " + (dir / "set").string() + " --truth " + (dir / "truth").string(), &out), 0)
          << out;
    fs::remove_all(dir / "set");
    fs::remove_all(dir / "truth");
  }
}

TEST(OutputSafety, FusionCalibrateNeverReplacesItsInput) {
  const fs::path dir = ScratchDir();
  const std::string sim = ToolPath("fusion-sim").string();
  std::string out;
  const fs::path inputs = dir / "in";
  ASSERT_EQ(RunCommand(sim + " calibration-set --quiet --instants 8 --seed 1 --out " + (inputs / "set").string() +
                           " --truth " + (inputs / "truth").string(), &out), 0) << out;
  ASSERT_EQ(RunCommand(sim + " lidar-calibration-set --quiet --instants 6 --seed 1 --out " + (inputs / "lset").string() +
                           " --truth " + (inputs / "ltruth").string(), &out), 0) << out;
  CheckTool("fusion-calibrate", inputs / "set", dir / "work", [&](const fs::path& o) {
    return ToolPath("fusion-calibrate").string() + " --quiet --log " + (inputs / "set").string() +
           " --reference ref --cameras cam_left,cam_right --out " + o.string();
  });
  CheckTool("fusion-calibrate lidar", inputs / "lset", dir / "work-lidar", [&](const fs::path& o) {
    return ToolPath("fusion-calibrate").string() + " lidar --quiet --log " + (inputs / "lset").string() +
           " --camera cam_left --laser laser --board-border 0.14 --out " + o.string();
  });
}

#ifdef FUSION_HAVE_BAG_TOOLS  // built with the ROS libraries
TEST(OutputSafety, FusionImportAndExportNeverReplaceTheirInput) {
  const fs::path dir = ScratchDir();
  const fs::path log = SimLog(dir / "in");
  const fs::path bags = dir / "bags";
  fs::create_directories(bags);
  std::string out;
  const std::string exporter = ToolPath("fusion-export").string() + " --quiet --log " + log.string() + " --out ";
  // Export: the bag may not be written into the log, nor replace a file unasked.
  EXPECT_EQ(RunCommand(exporter + (log / "run.bag").string(), &out), kBadInput) << out;
  EXPECT_NE(out.find("lies inside the input"), std::string::npos) << out;
  EXPECT_EQ(RunCommand(exporter + (log / "rig.yaml").string(), &out), kBadInput) << out;
  ASSERT_EQ(RunCommand(exporter + (bags / "run.bag").string(), &out), 0) << out;
  WriteFile(dir / "other" / "thesis.bag", "not a bag");
  EXPECT_EQ(RunCommand(exporter + (dir / "other" / "thesis.bag").string(), &out), kBadInput) << out;
  EXPECT_NE(out.find("--overwrite"), std::string::npos) << out;
  EXPECT_EQ(Snapshot(dir / "other").at("thesis.bag"), "not a bag");
  EXPECT_EQ(RunCommand(exporter + (dir / "other" / "thesis.bag").string() + " --overwrite", &out), 0) << out;
  // Import: the bag's folder is its input.
  CheckTool("fusion-import", bags / "run.bag", dir / "work", [&](const fs::path& o) {
    return ToolPath("fusion-import").string() + " --quiet --bag " + (bags / "run.bag").string() + " --out " + o.string();
  });
}
#endif

}  // namespace
}  // namespace fusion
