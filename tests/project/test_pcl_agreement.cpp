// Our projection against the independent PCL pipeline (bench/project/pcl_baseline: cloud of the
// valid pixels, pcl::transformPointCloud, pcl::PassThrough, atan2 binning) on the same frames, with
// our speckle and flying-pixel filters off (PCL's pipeline has none): every beam agrees to 1 mm.
// One PclDepthToScan serves every frame, as BM_ProjectDepthFramePcl runs it (buffers reused):
// nothing of a previous frame may leak into the next.
#include <gtest/gtest.h>

#include <cmath>

#include "analytic_scene.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/project/rig_cameras.hpp"
#include "pcl_baseline.hpp"

namespace fusion {
namespace {

constexpr double kAgreeM = 0.001;  // issue 5: identical beams to 1 mm

void ExpectAgreement(bench::PclDepthToScan& pcl_pipeline, const io::Rig& rig, const std::string& cam_name,
                     const test::AnalyticScene& scene) {
  const TransformTree tree = rig.Tree();
  const auto dc = project::MakeDepthCamera(rig, cam_name, "laser", "test rig");
  const auto img = test::RenderDepth(scene, dc.camera, tree.T("base_link", cam_name), 0.001);
  const DepthImageView view{img.data(), dc.camera.width, dc.camera.height, dc.camera.width, 0.001};
  const project::ScanGrid grid{DegToRad(-120.0), DegToRad(0.25), 961};
  project::ProjectionOptions o;
  o.min_support_px = 1;
  o.edge_jump_ratio = 0.0;
  const auto ours = project::ProjectDepthFrame(dc.rays, view, grid, o);
  const std::vector<float>& pcl =
      pcl_pipeline.Project(view, dc.camera, tree.T("base_link", cam_name), tree.T("base_link", "laser"), grid);
  int returns = 0;
  for (int i = 0; i < grid.count; ++i) {
    SCOPED_TRACE("beam " + std::to_string(i));
    ASSERT_EQ(std::isfinite(ours.ranges_m[i]), std::isfinite(pcl[i])) << ours.ranges_m[i] << " vs " << pcl[i];
    if (std::isfinite(pcl[i])) {
      EXPECT_NEAR(ours.ranges_m[i], pcl[i], kAgreeM);
      ++returns;
    }
  }
  EXPECT_GT(returns, 300);
}

TEST(PclAgreement, RoomFromBothCamerasAndTilts) {
  bench::PclDepthToScan pcl_pipeline;
  for (double tilt : {15.0, 0.0}) {
    SCOPED_TRACE("tilt " + std::to_string(tilt));
    const io::Rig rig = test::PaperRig(40.0, tilt);
    ExpectAgreement(pcl_pipeline, rig, "cam_left", test::TestRoom());
    ExpectAgreement(pcl_pipeline, rig, "cam_right", test::TestRoom());
  }
}

}  // namespace
}  // namespace fusion
