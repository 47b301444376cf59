#include "fusion/calib/export.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/plot.hpp"
#include "fusion/io/rig_check.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::calib {

namespace {

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.15g", v);
  return buf;
}

template <typename Range>
std::string List(const Range& values) {
  std::string s = "[";
  bool first = true;
  for (double v : values) {
    s += (first ? "" : ", ") + Num(v);
    first = false;
  }
  return s + "]";
}

std::string Matrix16(const Isometry3& T) { return List(RowMajor(T)); }
std::string Vec3List(const Vec3& v) { return List(std::vector<double>{v.x(), v.y(), v.z()}); }

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\', out += c;
    else if (c == '\n') out += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20) out += ' ';
    else out += c;
  }
  return out + "\"";
}

std::vector<double> IntrinsicsVector(const CameraModel& m) { return {m.fx, m.fy, m.cx, m.cy}; }
std::vector<double> CoeffsVector(const CameraModel& m) {
  if (m.distortion == DistortionModel::kNone) return {};
  if (m.distortion == DistortionModel::kEquidistant) return {m.coeffs[0], m.coeffs[1], m.coeffs[2], m.coeffs[3]};
  if (m.distortion == DistortionModel::kRationalPolynomial) return {m.coeffs.begin(), m.coeffs.end()};
  if (m.distortion == DistortionModel::kRadTan && m.coeffs[4] == 0.0) return {m.coeffs[0], m.coeffs[1], m.coeffs[2], m.coeffs[3]};
  return {m.coeffs.begin(), m.coeffs.begin() + 5};
}

}  // namespace

std::string CalibrationYaml(const CalibrationResult& result, const std::vector<std::string>& listed) {
  const BundleResult& b = result.bundle;
  std::ostringstream y;
  y << "reference: " << result.cameras[result.reference] << "\n";
  y << "cameras:\n";
  for (const auto& name : listed) {
    const CameraResult& c = b.cameras[result.CameraIndex(name)];
    y << "  " << name << ": {T_ref_cam: " << Matrix16(c.T_ref_cam) << ", rms_px: " << Num(c.rms_px)
      << ", views: " << c.views << ", rejected_views: " << c.rejected_views << ", points: " << c.points;
    if (c.covariance_ok) {
      y << ", sigma_rotation_deg: " << Vec3List(c.sigma_rotation_deg)
        << ", sigma_translation_mm: " << Vec3List(c.sigma_translation_mm);
    }
    y << ", intrinsics: " << List(IntrinsicsVector(c.model)) << ", distortion_model: " << ToString(c.model.distortion)
      << ", distortion_coeffs: " << List(CoeffsVector(c.model)) << "}\n";
  }
  y << "pairs:\n";
  for (size_t i = 0; i + 1 < listed.size(); ++i) {
    const Isometry3 T = result.T_cam_cam(listed[i + 1], listed[i]);
    y << "  - {from: " << listed[i] << ", to: " << listed[i + 1] << ", T_to_from: " << Matrix16(T)
      << ", rotation_deg: " << Num(RadToDeg(RotationAngle(T.linear())))
      << ", baseline_m: " << Num(T.translation().norm());
    Vec3 sr, st;
    if (b.PairSigmas(result.CameraIndex(listed[i + 1]), result.CameraIndex(listed[i]), &sr, &st))
      y << ", sigma_rotation_deg: " << Vec3List(sr) << ", sigma_translation_mm: " << Vec3List(st);
    y << "}\n";
  }
  y << "reference_rms_px: " << Num(b.cameras[result.reference].rms_px) << "\n";
  y << "reference_views: " << b.cameras[result.reference].views << "\n";
  y << "instants: " << result.instants << "\n";
  y << "final_rms_px: " << Num(b.final_rms_px) << "\n";
  y << "posterior_variance_factor: " << Num(b.posterior_variance_factor) << "\n";
  return y.str();
}

std::string ReportJson(const CalibrationResult& result, const std::vector<std::string>& listed,
                       const std::string& options_summary) {
  const BundleResult& b = result.bundle;
  std::ostringstream j;
  j << "{\n  \"tool\": \"fusion-calibrate\",\n  \"options\": " << JsonString(options_summary) << ",\n";
  j << "  \"reference\": " << JsonString(result.cameras[result.reference]) << ",\n";
  j << "  \"instants\": " << result.instants << ",\n  \"views\": " << result.views.size() << ",\n";
  j << "  \"solver\": {\"converged\": " << (b.converged ? "true" : "false") << ", \"rounds\": " << b.rounds
    << ", \"iterations\": " << b.iterations << ", \"initial_rms_px\": " << Num(b.initial_rms_px)
    << ", \"final_rms_px\": " << Num(b.final_rms_px)
    << ", \"posterior_variance_factor\": " << Num(b.posterior_variance_factor)
    << ", \"rejection_threshold_px\": " << Num(b.rejection_threshold_px)
    << ", \"report\": " << JsonString(b.solver_report) << "},\n";
  j << "  \"cameras\": [\n";
  for (size_t c = 0; c < b.cameras.size(); ++c) {
    const CameraResult& cr = b.cameras[c];
    j << "    {\"name\": " << JsonString(cr.name) << ", \"T_ref_cam\": " << Matrix16(cr.T_ref_cam)
      << ", \"rms_px\": " << Num(cr.rms_px) << ", \"views\": " << cr.views << ", \"rejected_views\": "
      << cr.rejected_views << ", \"points\": " << cr.points << ", \"covariance_ok\": "
      << (cr.covariance_ok ? "true" : "false") << ", \"sigma_rotation_deg\": " << Vec3List(cr.sigma_rotation_deg)
      << ", \"sigma_translation_mm\": " << Vec3List(cr.sigma_translation_mm)
      << ", \"intrinsics\": " << List(IntrinsicsVector(cr.model))
      << ", \"distortion_model\": " << JsonString(ToString(cr.model.distortion))
      << ", \"distortion_coeffs\": " << List(CoeffsVector(cr.model)) << ", \"chain\": [";
    for (size_t k = 0; k < result.graph.chain[c].size(); ++k)
      j << (k ? ", " : "") << JsonString(result.cameras[result.graph.chain[c][k]]);
    j << "]}" << (c + 1 < b.cameras.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"pairs\": [\n";
  for (size_t i = 0; i + 1 < listed.size(); ++i) {
    const Isometry3 T = result.T_cam_cam(listed[i + 1], listed[i]);
    j << "    {\"from\": " << JsonString(listed[i]) << ", \"to\": " << JsonString(listed[i + 1])
      << ", \"T_to_from\": " << Matrix16(T) << ", \"rotation_deg\": " << Num(RadToDeg(RotationAngle(T.linear())))
      << ", \"baseline_m\": " << Num(T.translation().norm());
    Vec3 sr, st;
    const bool ok = b.PairSigmas(result.CameraIndex(listed[i + 1]), result.CameraIndex(listed[i]), &sr, &st);
    j << ", \"covariance_ok\": " << (ok ? "true" : "false");
    if (ok) j << ", \"sigma_rotation_deg\": " << Vec3List(sr) << ", \"sigma_translation_mm\": " << Vec3List(st);
    j << "}" << (i + 2 < listed.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"graph_edges\": [\n";
  for (size_t e = 0; e < result.graph.edges.size(); ++e) {
    const CameraEdge& ed = result.graph.edges[e];
    j << "    {\"from\": " << JsonString(result.cameras[ed.from]) << ", \"to\": " << JsonString(result.cameras[ed.to])
      << ", \"shared_targets\": " << ed.shared_targets << ", \"inliers\": " << ed.inliers
      << ", \"rms_rotation_deg\": " << Num(ed.rms_rotation_deg) << ", \"rms_translation_m\": "
      << Num(ed.rms_translation_m) << "}" << (e + 1 < result.graph.edges.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"per_view\": [\n";
  for (size_t v = 0; v < b.views.size(); ++v) {
    const ViewResidual& r = b.views[v];
    j << "    {\"camera\": " << JsonString(result.cameras[r.camera]) << ", \"t_ns\": " << r.t_ns
      << ", \"instant\": " << r.instant << ", \"image\": " << JsonString(r.image_path) << ", \"points\": " << r.points
      << ", \"rms_px\": " << Num(r.rms_px) << ", \"max_px\": " << Num(r.max_px)
      << ", \"rejected\": " << (r.rejected ? "true" : "false") << ", \"reason\": " << JsonString(r.reason) << "}"
      << (v + 1 < b.views.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"rejected_views\": [\n";
  std::vector<const ViewResidual*> rejected;
  for (const auto& r : b.views)
    if (r.rejected) rejected.push_back(&r);
  for (size_t k = 0; k < rejected.size(); ++k) {
    j << "    {\"camera\": " << JsonString(result.cameras[rejected[k]->camera]) << ", \"image\": "
      << JsonString(rejected[k]->image_path) << ", \"reason\": " << JsonString(rejected[k]->reason) << "}"
      << (k + 1 < rejected.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"warnings\": [\n";
  for (size_t k = 0; k < result.warnings.size(); ++k) {
    const InputWarning& w = result.warnings[k];
    j << "    {\"camera\": " << JsonString(w.camera) << ", \"path\": " << JsonString(w.path)
      << ", \"what\": " << JsonString(w.what) << "}" << (k + 1 < result.warnings.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"model_warnings\": [\n";
  for (size_t k = 0; k < result.model_warnings.size(); ++k) {
    const InputWarning& w = result.model_warnings[k];
    j << "    {\"camera\": " << JsonString(w.camera) << ", \"what\": " << JsonString(w.what) << "}"
      << (k + 1 < result.model_warnings.size() ? "," : "") << "\n";
  }
  j << "  ]\n}\n";
  return j.str();
}

std::string KalibrCamchainYaml(const CalibrationResult& result, const std::vector<std::string>& listed) {
  std::vector<std::string> order = {result.cameras[result.reference]};
  for (const auto& name : listed)
    if (name != order.front()) order.push_back(name);
  std::ostringstream y;
  for (size_t n = 0; n < order.size(); ++n) {
    const CameraResult& c = result.bundle.cameras[result.CameraIndex(order[n])];
    const CameraModel& m = c.model;
    y << "cam" << n << ":\n";
    if (n > 0) {
      const Isometry3 T = result.T_cam_cam(order[n], order[n - 1]);  // T_cn_cnm1
      y << "  T_cn_cnm1:\n";
      for (int r = 0; r < 4; ++r) {
        y << "  - [";
        for (int col = 0; col < 4; ++col) y << (col ? ", " : "") << Num(T.matrix()(r, col));
        y << "]\n";
      }
    }
    y << "  cam_overlaps: []\n";
    y << "  camera_model: pinhole\n";
    y << "  distortion_coeffs: " << List(CoeffsVector(m)) << "\n";
    y << "  distortion_model: " << (m.distortion == DistortionModel::kNone ? "none" : ToString(m.distortion)) << "\n";
    y << "  intrinsics: " << List(IntrinsicsVector(m)) << "\n";
    y << "  resolution: [" << m.width << ", " << m.height << "]\n";
    y << "  rostopic: /" << order[n] << "/image_raw\n";
  }
  return y.str();
}

io::Rig RigWithRelativeTransform(io::Rig rig, const std::string& anchor, const std::string& moved,
                                const Isometry3& T_anchor_moved) {
  auto parent_of = [&](const std::string& child) -> std::string {
    for (const auto& t : rig.transforms)
      if (t.child == child) return t.parent;
    return "";
  };
  const std::string parent = parent_of(moved);
  if (!parent.empty()) {
    bool below = false;  // the parent hangs below `moved`: it would move with it
    for (std::string p = parent; !p.empty(); p = parent_of(p))
      if (p == moved) below = true;
    // T(parent, anchor) must not pass through `moved` either.
    bool anchor_below = false;
    for (std::string p = anchor; !p.empty(); p = parent_of(p))
      if (p == moved) anchor_below = true;
    const auto T_parent_anchor = rig.Tree().Find(parent, anchor);
    if (!below && !anchor_below && T_parent_anchor) {
      rig.SetTransform(parent, moved, *T_parent_anchor * T_anchor_moved);
      return rig;
    }
  }
  rig.SetTransform(anchor, moved, T_anchor_moved);
  return rig;
}

io::Rig RigWithCalibration(io::Rig rig, const CalibrationResult& result, const std::vector<std::string>& listed) {
  FUSION_CHECK(!listed.empty(), "RigWithCalibration: no camera listed");
  const std::string& ref = result.cameras[result.reference];
  const std::string& first = listed.front();
  for (const auto& name : listed) {
    auto it = rig.sensors.find(name);
    if (it != rig.sensors.end() && it->second.camera)
      it->second.camera = result.bundle.cameras[result.CameraIndex(name)].model;
  }
  const Isometry3 T_ref_first = result.bundle.cameras[result.CameraIndex(first)].T_ref_cam;
  const bool first_placed = std::any_of(rig.transforms.begin(), rig.transforms.end(),
                                        [&](const io::RigTransform& t) { return t.child == first; });
  if (!first_placed) rig.SetTransform(ref, first, T_ref_first);
  for (size_t i = 1; i < listed.size(); ++i)
    rig = RigWithRelativeTransform(std::move(rig), first, listed[i], result.T_cam_cam(first, listed[i]));
  if (!rig.Tree().HasFrame(ref)) rig.SetTransform(first, ref, T_ref_first.inverse());
  return rig;
}

std::string UrdfJoints(const CalibrationResult& result, const std::vector<std::string>& listed) {
  auto joint = [](const std::string& parent, const std::string& child, const Isometry3& T) {
    const Vec3 rpy = RpyFromRotation(T.linear());
    std::ostringstream j;
    j << "  <joint name=\"" << parent << "_to_" << child << "\" type=\"fixed\">\n"
      << "    <parent link=\"" << parent << "\"/>\n    <child link=\"" << child << "\"/>\n"
      << "    <origin xyz=\"" << Num(T.translation().x()) << " " << Num(T.translation().y()) << " "
      << Num(T.translation().z()) << "\" rpy=\"" << Num(rpy.x()) << " " << Num(rpy.y()) << " " << Num(rpy.z())
      << "\"/>\n  </joint>\n";
    return j.str();
  };
  const std::string& ref = result.cameras[result.reference];
  std::ostringstream x;
  x << "<!-- fusion-calibrate: fixed joints (optical frames: z forward, x right, y down). Paste into\n"
       "     your robot's URDF/xacro; use either the reference joints or the pair joints. -->\n<robot name=\"calibration\">\n";
  for (const auto& name : listed)
    if (name != ref) x << joint(ref, name, result.bundle.cameras[result.CameraIndex(name)].T_ref_cam);
  for (size_t i = 0; i + 1 < listed.size(); ++i)
    x << joint(listed[i], listed[i + 1], result.T_cam_cam(listed[i], listed[i + 1]));
  x << "</robot>\n";
  return x.str();
}

cv::Mat DrawView(const cv::Mat& image, const CalibView& view, const ViewResidual& residual, const CameraModel& model,
                 const Isometry3& T_cam_ref, const BundleResult& bundle) {
  cv::Mat out;
  if (image.channels() == 1) cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else out = image.clone();
  const double scale = std::max(1.0, out.cols / 640.0);
  const int thick = static_cast<int>(std::lround(scale));
  for (const auto& t : view.image.targets) {
    const auto it = bundle.T_ref_target.find({view.instant, t.target_id});
    for (size_t i = 0; i < t.pixels.size(); ++i) {
      const cv::Point2d m(t.pixels[i].x(), t.pixels[i].y());
      cv::circle(out, m, static_cast<int>(4 * scale), cv::Scalar(0, 200, 0), thick, cv::LINE_AA);
      if (it == bundle.T_ref_target.end()) continue;
      const auto uv = model.Project(T_cam_ref * it->second * t.points_target_m[i]);
      if (!uv) continue;
      const cv::Point2d p(uv->x(), uv->y());
      const double a = 3 * scale;
      cv::line(out, p - cv::Point2d(a, a), p + cv::Point2d(a, a), cv::Scalar(0, 0, 255), thick, cv::LINE_AA);
      cv::line(out, p - cv::Point2d(a, -a), p + cv::Point2d(a, -a), cv::Scalar(0, 0, 255), thick, cv::LINE_AA);
    }
    if (!t.pixels.empty())
      cv::putText(out, std::to_string(t.target_id), cv::Point2d(t.pixels[0].x(), t.pixels[0].y() - 6 * scale),
                  cv::FONT_HERSHEY_SIMPLEX, 0.5 * scale, cv::Scalar(255, 128, 0), thick, cv::LINE_AA);
  }
  char text[160];
  std::snprintf(text, sizeof(text), "%s t=%lld rms %.3f px%s", view.image.camera.c_str(),
                static_cast<long long>(view.image.t_ns), residual.rms_px, residual.rejected ? " REJECTED" : "");
  cv::putText(out, text, cv::Point(10, static_cast<int>(24 * scale)), cv::FONT_HERSHEY_SIMPLEX, 0.6 * scale,
              residual.rejected ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 255, 255), thick, cv::LINE_AA);
  cv::putText(out, "green o: measured   red x: adjusted model", cv::Point(10, out.rows - static_cast<int>(10 * scale)),
              cv::FONT_HERSHEY_SIMPLEX, 0.5 * scale, cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  return out;
}

namespace {
const cv::Scalar kViewGreen(0, 150, 0), kViewRed(0, 0, 220);
cv::Scalar CameraColour(int c) {
  static const cv::Scalar colours[] = {{200, 90, 0}, {0, 140, 230}, {160, 0, 160}, {0, 160, 80}, {90, 90, 200}};
  return colours[c % 5];
}
std::string Fmt(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char text[200];
  std::snprintf(text, sizeof(text), fmt, a, b, c);
  return text;
}
}  // namespace

cv::Mat ResidualPlot(const CalibrationResult& result) {
  const BundleResult& b = result.bundle;
  const int n_cam = static_cast<int>(b.cameras.size());
  std::vector<cv::Mat> panels;
  // Scatter per camera: du, dv; limits from the 99th percentile of this camera's active
  // residuals (a 0.02 px cloud fills its panel as a 2 px one does).
  for (int c = 0; c < n_cam; ++c) {
    std::vector<double> mags;
    int active = 0, rejected = 0;
    for (const auto& r : b.views)
      if (r.camera == c)
        for (const auto& e : r.residuals_px) {
          if (!r.rejected) mags.push_back(std::max(std::abs(e.x()), std::abs(e.y())));
          ++(r.rejected ? rejected : active);
        }
    std::sort(mags.begin(), mags.end());
    const double lim = std::max(1e-3, mags.empty() ? 1.0 : 1.25 * mags[static_cast<size_t>(0.99 * (mags.size() - 1))]);
    io::Plot plot(420, 440, -lim, lim, -lim, lim, true);
    plot.Axes("du = projected - measured (px)", "dv (px)",
              b.cameras[c].name + Fmt(": rms %.3f px", b.cameras[c].rms_px));
    plot.Line(-lim, 0, lim, 0, cv::Scalar(150, 150, 150));
    plot.Line(0, -lim, 0, lim, cv::Scalar(150, 150, 150));
    int clipped = 0;
    for (const bool draw_rejected : {false, true})
      for (const auto& r : b.views) {
        if (r.camera != c || r.rejected != draw_rejected) continue;
        for (const auto& e : r.residuals_px) {
          // Image y grows down: dv is drawn downwards as in the image.
          const double x = std::clamp(e.x(), -lim, lim), y = std::clamp(-e.y(), -lim, lim);
          clipped += (x != e.x() || y != -e.y());
          plot.Dot(x, y, r.rejected ? kViewRed : kViewGreen, 1);
        }
      }
    std::vector<io::Plot::LegendEntry> legend = {{"active views (" + std::to_string(active) + " points)", kViewGreen, io::Plot::Mark::kDot}};
    if (rejected) legend.push_back({"rejected views (" + std::to_string(rejected) + ")", kViewRed, io::Plot::Mark::kDot});
    if (clipped) legend.push_back({std::to_string(clipped) + " beyond the frame, drawn on its edge", cv::Scalar(90, 90, 90), io::Plot::Mark::kDot});
    plot.Legend(legend, 1);
    panels.push_back(plot.image());
  }
  cv::Mat top = io::SideBySide(panels);
  // Bars: per-view RMS in view order, coloured by camera, rejected views red, the threshold.
  const int n_views = static_cast<int>(b.views.size());
  // Scaled to the bars; a threshold far above them is written instead of squashing them.
  double max_rms = 0.0;
  for (const auto& r : b.views) max_rms = std::max(max_rms, r.rms_px);
  if (b.rejection_threshold_px > 0 && b.rejection_threshold_px < 2.0 * max_rms) max_rms = b.rejection_threshold_px;
  max_rms = std::max(max_rms, 1e-3) * 1.15;
  io::Plot bars(std::max(top.cols, 600), 320, -0.5, std::max(1, n_views) - 0.5, 0.0, max_rms, false);
  bars.Axes("view (in the order of report.json's views)", "RMS (px)", "per-view reprojection RMS");
  for (int v = 0; v < n_views; ++v) {
    const auto& r = b.views[v];
    const cv::Scalar colour = r.rejected ? kViewRed : CameraColour(r.camera);
    bars.Fill({{v - 0.4, 0.0}, {v + 0.4, 0.0}, {v + 0.4, r.rms_px}, {v - 0.4, r.rms_px}}, colour, 1.0);
  }
  std::vector<io::Plot::LegendEntry> legend;
  for (int c = 0; c < n_cam; ++c) legend.push_back({b.cameras[c].name, CameraColour(c), io::Plot::Mark::kPatch});
  if (std::any_of(b.views.begin(), b.views.end(), [](const ViewResidual& r) { return r.rejected; }))
    legend.push_back({"rejected view", kViewRed, io::Plot::Mark::kPatch});
  if (b.rejection_threshold_px > 0 && b.rejection_threshold_px <= max_rms) {
    bars.Line(-0.5, b.rejection_threshold_px, n_views - 0.5, b.rejection_threshold_px, kViewRed, 1);
    legend.push_back({Fmt("rejection threshold %.3f px", b.rejection_threshold_px), kViewRed, io::Plot::Mark::kLine});
  } else if (b.rejection_threshold_px > 0) {
    legend.push_back({Fmt("rejection threshold %.3f px (above the frame)", b.rejection_threshold_px), kViewRed,
                      io::Plot::Mark::kLine});
  }
  bars.Legend(legend, 1);
  cv::Mat out(top.rows + bars.image().rows, std::max(top.cols, bars.image().cols), CV_8UC3, cv::Scalar(255, 255, 255));
  top.copyTo(out(cv::Rect(0, 0, top.cols, top.rows)));
  bars.image().copyTo(out(cv::Rect(0, top.rows, bars.image().cols, bars.image().rows)));
  return out;
}

cv::Mat LidarResultPlot(const std::vector<BoardScan>& boards, const LidarCalibResult& result, const std::string& camera,
                        const std::string& laser) {
  FUSION_CHECK(result.T_cam_board.size() == boards.size() && result.boards.size() == boards.size(),
               "LidarResultPlot: result does not belong to these boards");
  // Each board's cut by the scan plane (z = 0 of the laser) under the calibrated transform.
  std::vector<std::pair<Vec2, Vec2>> cuts(boards.size());
  std::vector<bool> has_cut(boards.size(), false);
  Vec2 lo(0, 0), hi(0, 0);
  const Vec3 cam_laser = result.T_laser_cam.translation();
  lo = lo.cwiseMin(cam_laser.head<2>()), hi = hi.cwiseMax(cam_laser.head<2>());
  for (size_t k = 0; k < boards.size(); ++k) {
    const Isometry3 T_laser_board = result.T_laser_cam * result.T_cam_board[k];
    const Vec2 a = boards[k].board_min_m, c = boards[k].board_max_m;
    const Vec3 corners[4] = {T_laser_board * Vec3(a.x(), a.y(), 0), T_laser_board * Vec3(c.x(), a.y(), 0),
                             T_laser_board * Vec3(c.x(), c.y(), 0), T_laser_board * Vec3(a.x(), c.y(), 0)};
    std::vector<Vec2> hits;
    for (int e = 0; e < 4; ++e) {
      const Vec3 &p = corners[e], &q = corners[(e + 1) % 4];
      if ((p.z() > 0) == (q.z() > 0)) continue;
      const double t = p.z() / (p.z() - q.z());
      hits.push_back((p + t * (q - p)).head<2>());
    }
    if (hits.size() < 2) continue;
    cuts[k] = {hits[0], hits[1]};
    has_cut[k] = true;
    for (const auto& h : hits) lo = lo.cwiseMin(h), hi = hi.cwiseMax(h);
  }
  const double pad = 0.15 * std::max(0.5, (hi - lo).maxCoeff());
  lo.array() -= pad, hi.array() += pad;
  io::Plot top(760, 640, lo.x(), hi.x(), lo.y(), hi.y(), true);
  top.Axes("x in " + laser + " (m)", "y (m)", "scan points on the board planes, " + laser + " frame");
  const double gate = std::max(3.0 * result.rms_m, 0.02);
  const cv::Scalar gray(170, 170, 170);
  for (size_t k = 0; k < boards.size(); ++k)
    for (const auto& p : boards[k].scan_points_laser_m)
      if (p.x() > lo.x() && p.x() < hi.x() && p.y() > lo.y() && p.y() < hi.y()) top.Dot(p.x(), p.y(), gray, 1);
  for (size_t k = 0; k < boards.size(); ++k) {
    const cv::Scalar colour = CameraColour(static_cast<int>(k));
    BoardScan adjusted = boards[k];
    adjusted.T_cam_board = result.T_cam_board[k];
    for (const auto& p : PointsOnBoard(adjusted, result.T_laser_cam, gate, 0.0, 0.0)) top.Dot(p.x(), p.y(), colour, 2);
  }
  // The cuts over the points, thin and dark, so that both stay visible.
  for (size_t k = 0; k < boards.size(); ++k)
    if (has_cut[k]) {  // a white halo keeps the line visible over dark points
      top.Line(cuts[k].first.x(), cuts[k].first.y(), cuts[k].second.x(), cuts[k].second.y(), cv::Scalar(255, 255, 255), 3);
      top.Line(cuts[k].first.x(), cuts[k].first.y(), cuts[k].second.x(), cuts[k].second.y(), cv::Scalar(40, 40, 40), 1);
    }
  top.Dot(0, 0, cv::Scalar(0, 0, 0), 4);
  top.Label(0, 0, laser, cv::Scalar(0, 0, 0));
  top.Cross(cam_laser.x(), cam_laser.y(), cv::Scalar(0, 0, 0), 6);
  top.Label(cam_laser.x(), cam_laser.y(), camera, cv::Scalar(0, 0, 0));
  top.Legend({{"scan points (every board's scan)", gray, io::Plot::Mark::kDot},
              {"points on a board (one colour per board)", CameraColour(0), io::Plot::Mark::kDot},
              {"board cut by the scan plane (calibrated)", cv::Scalar(40, 40, 40), io::Plot::Mark::kLine},
              {laser + " origin", cv::Scalar(0, 0, 0), io::Plot::Mark::kDot},
              {camera + " (calibrated)", cv::Scalar(0, 0, 0), io::Plot::Mark::kCross}},
             1);
  // Residuals: signed point-to-plane distances per board.
  double lim = 1e-3;
  for (const auto& b : result.boards)
    for (double r : b.residuals_m) lim = std::max(lim, std::abs(r) * 1e3);
  lim *= 1.15;
  io::Plot res(640, 640, -0.5, std::max<double>(1, boards.size()) - 0.5, -lim, lim, false);
  res.Axes("board (in time order)", "point-to-plane distance (mm)",
           "residuals: rms " + Fmt("%.2f mm over %g points", result.rms_m * 1e3, result.points_used));
  res.Line(-0.5, 0, boards.size() - 0.5, 0, gray);
  const double sigma_mm = result.point_sigma_m * 1e3;
  res.BandY(-sigma_mm, sigma_mm, cv::Scalar(120, 200, 120), 0.3);
  for (size_t k = 0; k < result.boards.size(); ++k) {
    const auto& b = result.boards[k];
    const size_t n = b.residuals_m.size();
    for (size_t i = 0; i < n; ++i) {
      const double x = static_cast<double>(k) + 0.6 * ((n > 1 ? static_cast<double>(i) / (n - 1) : 0.5) - 0.5);
      res.Dot(x, b.residuals_m[i] * 1e3, b.used ? CameraColour(static_cast<int>(k)) : kViewRed, 1);
    }
  }
  std::vector<io::Plot::LegendEntry> res_legend = {{"residual of a point (colour: board)", CameraColour(0), io::Plot::Mark::kDot}};
  if (std::any_of(result.boards.begin(), result.boards.end(), [](const BoardResidual& b) { return !b.used; }))
    res_legend.push_back({"board not used (too few points)", kViewRed, io::Plot::Mark::kDot});
  res_legend.push_back({Fmt("+-1 sigma range noise (%.1f mm)", sigma_mm), cv::Scalar(120, 200, 120), io::Plot::Mark::kPatch});
  res.Legend(res_legend, 1);
  return io::SideBySide({top.image(), res.image()});
}

void WriteCalibrationOutputs(const std::filesystem::path& dir, const CalibrationResult& result,
                             const std::vector<std::string>& listed, const io::Rig* rig,
                             const std::string& options_summary, int figure_views_per_camera) {
  io::WriteTextFile(dir / "calibration.yaml", CalibrationYaml(result, listed));
  io::WriteTextFile(dir / "report.json", ReportJson(result, listed, options_summary));
  io::WriteTextFile(dir / "camchain.yaml", KalibrCamchainYaml(result, listed));
  io::WriteTextFile(dir / "urdf_joints.xml", UrdfJoints(result, listed));
  if (rig) io::WriteRig(dir / "rig.yaml", RigWithCalibration(*rig, result, listed));
  std::filesystem::create_directories(dir / "figures");
  io::WritePng(dir / "figures" / "residuals.png", ResidualPlot(result));
  if (rig) {
    // The calibrated rig as the robot carries it (with the reference hung from the first camera).
    io::Rig drawn = RigWithCalibration(*rig, result, listed);
    io::RigCheckOptions view;
    view.figure_range_m = 1.0;
    std::string frame = "in " + drawn.base_frame;
    if (!drawn.Tree().Find(io::kBaseFrame, listed.front())) {
      // No floor frame (a calibration set's rig): the first camera's body frame instead (x its
      // viewing axis, z up in its image), so that the views still show the rig from above.
      Isometry3 T_body_optical = Isometry3::Identity();
      T_body_optical.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
      const std::string body = listed.front() + "_body";
      drawn.transforms.push_back({listed.front(), body, T_body_optical.inverse(), io::TransformSpelling::kMatrix});
      drawn.base_frame = body;
      view.draw_floor = false;
      frame = "in " + body + " (x " + listed.front() + "'s axis, z up in its image)";
    }
    io::WritePng(dir / "figures" / "rig_top.png", io::DrawRigTopView(drawn, view, "calibrated rig from above, " + frame));
    io::WritePng(dir / "figures" / "rig_side.png", io::DrawRigSideView(drawn, view, "calibrated rig from the side, " + frame));
  }
  const BundleResult& b = result.bundle;
  for (size_t c = 0; c < result.cameras.size(); ++c) {
    // A few views spread over the set, plus every rejected one (people look at those).
    std::vector<size_t> idx;
    for (size_t v = 0; v < result.views.size(); ++v)
      if (result.views[v].camera == static_cast<int>(c)) idx.push_back(v);
    std::vector<size_t> pick;
    // At most one figure per view, however many are asked for.
    const std::size_t n_pick =
        std::min(idx.size(), static_cast<std::size_t>(std::max(0, figure_views_per_camera)));
    for (std::size_t k = 0; k < n_pick; ++k) pick.push_back(idx[idx.size() * k / n_pick]);
    for (size_t v : idx)
      if (b.views[v].rejected) pick.push_back(v);
    std::sort(pick.begin(), pick.end());
    pick.erase(std::unique(pick.begin(), pick.end()), pick.end());
    for (size_t v : pick) {
      cv::Mat image;
      try {
        image = io::ReadImage(result.views[v].image.image_path);
      } catch (const Error&) {
        continue;  // drawn from the input set; an unreadable image is already a warning
      }
      const CameraResult& cr = b.cameras[c];
      const cv::Mat drawn = DrawView(image, result.views[v], b.views[v], cr.model, cr.T_ref_cam.inverse(), b);
      io::WritePng(dir / "figures" /
                       (result.cameras[c] + "_" + std::to_string(result.views[v].image.t_ns) + ".png"),
                   drawn);
    }
  }
}

std::string LidarCalibrationYaml(const LidarCalibResult& r, const std::string& camera, const std::string& laser) {
  std::ostringstream y;
  y << "camera: " << camera << "\nlaser: " << laser << "\n";
  y << "T_laser_cam: " << Matrix16(r.T_laser_cam) << "\n";
  y << "rms_m: " << Num(r.rms_m) << "\ninitial_rms_m: " << Num(r.initial_rms_m) << "\n";
  y << "boards_used: " << r.boards_used << "\npoints_used: " << r.points_used << "\n";
  y << "converged: " << (r.converged ? "true" : "false") << "\n";
  y << "range_sigma_m: " << Num(r.point_sigma_m) << "  # of the last round (estimated from the residuals)\n";
  if (r.covariance_ok) {
    y << "sigma_rotation_deg: " << Vec3List(r.sigma_rotation_deg) << "\n";
    y << "sigma_translation_mm: " << Vec3List(r.sigma_translation_mm) << "\n";
  }
  y << "boards:\n";
  for (const auto& b : r.boards)
    y << "  - {t_ns: " << b.t_ns << ", points: " << b.points << ", rms_m: " << Num(b.rms_m) << "}\n";
  return y.str();
}

namespace {

CameraModel ModelFrom(const std::vector<double>& k4, const std::string& distortion, const std::vector<double>& coeffs,
                      int width, int height, const std::string& where) {
  CameraModel m;
  if (k4.size() != 4) throw InputError(where + ": intrinsics must be [fx, fy, cx, cy]");
  m.fx = k4[0], m.fy = k4[1], m.cx = k4[2], m.cy = k4[3];
  m.width = width, m.height = height;
  const auto model = ParseDistortionModel(distortion);
  if (!model) throw InputError(where + ": unknown distortion model '" + distortion + "'");
  m.distortion = *model;
  // ROS's rational_polynomial with k4..k6 = 0 is plumb_bob with 8 numbers.
  if (m.distortion == DistortionModel::kRationalPolynomial && coeffs.size() == 8 &&
      std::all_of(coeffs.begin() + 5, coeffs.end(), [](double v) { return v == 0.0; }))
    m.distortion = DistortionModel::kRadTan;
  if ((m.distortion == DistortionModel::kRationalPolynomial || m.distortion == DistortionModel::kInverseBrownConrady) &&
      !ValidCoefficientCount(m.distortion, coeffs.size()))
    throw InputError(where + ": " + ToString(m.distortion) + " needs " +
                     (m.distortion == DistortionModel::kRationalPolynomial ? "8" : "5") + " coefficients");
  const bool all_zero = std::all_of(coeffs.begin(), coeffs.end(), [](double v) { return v == 0.0; });
  if (m.distortion == DistortionModel::kRadTan && !(coeffs.size() == 4 || coeffs.size() == 5 || coeffs.size() == 8))
    throw InputError(where + ": radtan needs 4 or 5 coefficients (k1 k2 p1 p2 [k3])");
  if (m.distortion == DistortionModel::kRadTan && coeffs.size() == 8 && !std::all_of(coeffs.begin() + 5, coeffs.end(), [](double v) { return v == 0.0; }))
    throw InputError(where + ": rational_polynomial coefficients k4..k6 are not supported");
  if (m.distortion == DistortionModel::kEquidistant && coeffs.size() != 4)
    throw InputError(where + ": equidistant needs 4 coefficients (k1 k2 k3 k4)");
  if (m.distortion == DistortionModel::kNone && !all_zero) throw InputError(where + ": model none with coefficients");
  const std::size_t used = m.distortion == DistortionModel::kRationalPolynomial ? 8 : 5;
  for (size_t i = 0; i < std::min(used, coeffs.size()); ++i) m.coeffs[i] = coeffs[i];
  if (!(m.fx > 0 && m.fy > 0) || width <= 0 || height <= 0)
    throw InputError(where + ": focal lengths and resolution must be positive");
  return m;
}

// A file of intrinsics for a camera that is not calibrated would be silently ignored.
void RequireKnownCameras(const std::map<std::string, CameraModel>& read, const std::vector<std::string>& cameras,
                         const std::string& where) {
  if (cameras.empty()) return;
  for (const auto& [name, model] : read)
    if (std::find(cameras.begin(), cameras.end(), name) == cameras.end())
      throw InputError(where + ": camera '" + name + "' is none of the cameras calibrated (" +
                       io::JoinNames(cameras, ", ") + ")" + io::DidYouMean(name, cameras) +
                       ": its intrinsics would be ignored");
}

}  // namespace

std::map<std::string, CameraModel> ReadIntrinsicsFile(const std::filesystem::path& path,
                                                      const std::vector<std::string>& camera_order) {
  const YAML::Node root = io::LoadYamlFile(path);
  const std::string file = path.string();
  if (!root.IsMap()) throw InputError(file + ": not a Kalibr camchain or ROS camera_info YAML mapping");
  std::map<std::string, CameraModel> out;
  if (root["camera_matrix"]) {  // ROS camera_info
    io::StrictMap m(root, file);
    const int width = m.Required<int>("image_width");
    const int height = m.Required<int>("image_height");
    const std::string name = m.Required<std::string>("camera_name");
    io::StrictMap K = m.Map("camera_matrix");
    K.Required<int>("rows"), K.Required<int>("cols");
    const auto k = K.Required<std::vector<double>>("data");
    K.Finish();
    if (k.size() != 9) throw InputError(file + ": camera_matrix.data must have 9 numbers");
    const std::string dist = m.Get<std::string>("distortion_model", "plumb_bob");
    std::vector<double> coeffs;
    if (m.Has("distortion_coefficients")) {
      io::StrictMap D = m.Map("distortion_coefficients");
      D.Get<int>("rows", 1), D.Get<int>("cols", 0);
      coeffs = D.Required<std::vector<double>>("data");
      D.Finish();
    }
    for (const char* key : {"rectification_matrix", "projection_matrix", "binning_x", "binning_y", "roi"})
      if (m.Has(key)) m.Node(key);
    m.Finish();
    out[name] = ModelFrom({k[0], k[4], k[2], k[5]}, dist, coeffs, width, height, file);
    RequireKnownCameras(out, camera_order, file + ": camera_name");
    return out;
  }
  // Kalibr camchain: cam0, cam1, ...
  for (int n = 0;; ++n) {
    const std::string key = "cam" + std::to_string(n);
    if (!root[key]) {
      if (n == 0) throw InputError(file + ": neither camera_info (camera_matrix) nor Kalibr camchain (cam0) keys");
      break;
    }
    io::StrictMap c(root[key], file + ": " + key);
    const std::string model = c.Get<std::string>("camera_model", "pinhole");
    if (model != "pinhole") throw InputError(c.WhereKey("camera_model") + ": only pinhole is supported");
    const auto k = c.Required<std::vector<double>>("intrinsics");
    const std::string dist = c.Get<std::string>("distortion_model", "none");
    const auto coeffs = c.Get<std::vector<double>>("distortion_coeffs", {});
    const auto res = c.Required<std::vector<int>>("resolution");
    if (res.size() != 2) throw InputError(c.WhereKey("resolution") + ": must be [width, height]");
    const std::string topic = c.Get<std::string>("rostopic", "");
    for (const char* extra : {"T_cn_cnm1", "T_cam_imu", "cam_overlaps", "timeshift_cam_imu", "line_delay"})
      if (c.Has(extra)) c.Node(extra);
    c.Finish();
    std::string name;
    for (const auto& cam : camera_order)
      if (topic.find("/" + cam + "/") != std::string::npos || topic == "/" + cam) name = cam;
    if (name.empty() && n < static_cast<int>(camera_order.size())) name = camera_order[n];
    if (name.empty()) throw InputError(c.WhereKey("rostopic") + ": cannot tell which camera this entry is");
    out[name] = ModelFrom(k, dist, coeffs, res[0], res[1], c.where());
  }
  RequireKnownCameras(out, camera_order, file + ": cam*.rostopic");
  return out;
}

}  // namespace fusion::calib
