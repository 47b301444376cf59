#include "fusion/calib/calibrate.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::calib {

void CalibrateOptions::Validate() const {
  pnp.Validate();
  graph.Validate();
  bundle.Validate();
  if (sync_tolerance_ns < 0) throw InputError("CalibrateOptions.sync_tolerance_ns must be >= 0");
  if (!(model_warning_ratio > 1.0)) throw InputError("CalibrateOptions.model_warning_ratio must be > 1");
}

void DetectSetOptions::Validate() const {
  detect.Validate();
  if (!(blank_frame_max_stddev >= 0.0)) throw InputError("DetectSetOptions.blank_frame_max_stddev must be >= 0");
}

int CalibrationResult::CameraIndex(const std::string& name) const {
  const auto it = std::find(cameras.begin(), cameras.end(), name);
  if (it == cameras.end()) throw InputError("camera '" + name + "' is not part of the calibration");
  return static_cast<int>(it - cameras.begin());
}

std::vector<int> AssignInstants(const std::vector<TimeNs>& t_ns, TimeNs tolerance_ns, int* count) {
  std::vector<size_t> order(t_ns.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return t_ns[a] < t_ns[b]; });
  std::vector<int> instant(t_ns.size(), -1);
  int n = 0;
  TimeNs start = 0;
  for (size_t k = 0; k < order.size(); ++k) {
    const TimeNs t = t_ns[order[k]];
    if (k == 0 || t - start > tolerance_ns) {
      ++n;
      start = t;
    }
    instant[order[k]] = n - 1;
  }
  if (count) *count = n;
  return instant;
}

namespace {

// The dictionary family of a predefined name ("DICT_6X6_250" -> "DICT_6X6"), or the name.
std::string Family(const std::string& dictionary) {
  const size_t last = dictionary.rfind('_');
  if (dictionary.rfind("DICT_APRILTAG", 0) == 0 || dictionary == "DICT_ARUCO_ORIGINAL" || last == std::string::npos)
    return dictionary;
  return dictionary.substr(0, last);
}

std::string Ms(double t_ns) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f ms", t_ns * 1e-6);
  return text;
}

// A camera none of whose views shares an instant with another camera's can never be chained to
// the reference. The usual cause is a clock offset between unsynchronised cameras (the reference
// and a D435i are not hardware-synchronised): say how far apart the frames are.
void RequireSharedInstants(const std::vector<std::string>& cameras, const std::vector<CalibView>& views,
                           TimeNs tolerance_ns) {
  if (cameras.size() < 2) return;
  std::map<int, std::set<int>> cameras_of_instant;
  for (const auto& v : views) cameras_of_instant[v.instant].insert(v.camera);
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
    bool shared = false;
    for (const auto& v : views)
      if (v.camera == c && cameras_of_instant[v.instant].size() > 1) shared = true;
    if (shared) continue;
    std::vector<TimeNs> others;
    for (const auto& v : views)
      if (v.camera != c) others.push_back(v.image.t_ns);
    std::sort(others.begin(), others.end());
    std::vector<TimeNs> offsets;
    for (const auto& v : views) {
      if (v.camera != c || others.empty()) continue;
      const auto it = std::lower_bound(others.begin(), others.end(), v.image.t_ns);
      TimeNs best = std::numeric_limits<TimeNs>::max();
      if (it != others.end()) best = std::min(best, *it - v.image.t_ns);
      if (it != others.begin()) best = std::min(best, v.image.t_ns - *std::prev(it));
      offsets.push_back(best);
    }
    std::string why;
    if (!offsets.empty()) {
      std::nth_element(offsets.begin(), offsets.begin() + static_cast<std::ptrdiff_t>(offsets.size() / 2), offsets.end());
      const TimeNs median = offsets[offsets.size() / 2];
      why = ": its frames with the target are " + Ms(static_cast<double>(median)) +
            " (median) from the nearest frame of another camera with the target, beyond the sync tolerance of " +
            Ms(static_cast<double>(tolerance_ns)) +
            (median < 200'000'000 ? " (a clock offset between unsynchronised cameras: with the target held still, "
                                    "raise the tolerance: fusion-calibrate --sync-tolerance-ms " +
                                        std::to_string(static_cast<long long>(std::ceil(median * 1e-6 * 1.5))) + ")"
                                  : " (were they recorded together, on one clock?)");
    }
    throw UnsolvableError("camera " + cameras[c] + " is never seen at the same instant as another camera" + why +
                          ": no extrinsics");
  }
}

}  // namespace

CalibrationResult CalibrateRig(const std::vector<std::string>& cameras, const std::vector<CameraModel>& models,
                               const std::vector<ImageObservation>& observations, const CalibrateOptions& options) {
  options.Validate();
  FUSION_CHECK(!cameras.empty() && cameras.size() == models.size(), "CalibrateRig: one model per camera");
  CalibrationResult result;
  result.cameras = cameras;
  result.initial_models = models;
  std::map<std::string, int> index;
  for (size_t c = 0; c < cameras.size(); ++c) index[cameras[c]] = static_cast<int>(c);

  std::vector<const ImageObservation*> used;
  std::vector<TimeNs> times;
  for (const auto& obs : observations) {
    if (!index.count(obs.camera) || obs.targets.empty()) continue;
    used.push_back(&obs);
    times.push_back(obs.t_ns);
  }
  const std::vector<int> instant = AssignInstants(times, options.sync_tolerance_ns, &result.instants);
  std::set<std::pair<int, int>> taken;  // (camera, instant)
  for (size_t i = 0; i < used.size(); ++i) {
    const int c = index[used[i]->camera];
    if (!taken.insert({c, instant[i]}).second) continue;
    CalibView view;
    view.camera = c;
    view.instant = instant[i];
    view.image = *used[i];
    for (const auto& t : view.image.targets) view.pnp.push_back(SolvePnp(t, models[c], options.pnp));
    // A target whose pose cannot be solved in this view carries no information here.
    std::vector<TargetObservation> targets;
    std::vector<PnpResult> pnp;
    for (size_t t = 0; t < view.pnp.size(); ++t) {
      if (!view.pnp[t].ok) continue;
      targets.push_back(view.image.targets[t]);
      pnp.push_back(view.pnp[t]);
    }
    if (targets.empty()) continue;
    view.image.targets = std::move(targets);
    view.pnp = std::move(pnp);
    result.views.push_back(std::move(view));
  }
  for (size_t c = 0; c < cameras.size(); ++c) {
    const bool seen = std::any_of(result.views.begin(), result.views.end(),
                                  [&](const CalibView& v) { return v.camera == static_cast<int>(c); });
    if (!seen) throw UnsolvableError("camera " + cameras[c] + " never sees the calibration target: no extrinsics");
  }
  RequireSharedInstants(cameras, result.views, options.sync_tolerance_ns);

  result.graph = InitializeGraph(cameras, models, 0, result.views, options.graph);

  BundleProblem problem;
  problem.cameras = cameras;
  problem.models = models;
  problem.reference = 0;
  problem.views = result.views;
  problem.T_ref_cam = result.graph.T_ref_cam;
  problem.T_ref_target = result.graph.T_ref_target;
  result.bundle = RunBundleAdjustment(problem, options.bundle);
  result.ok = result.bundle.converged;
  if (!result.ok) throw UnsolvableError("bundle adjustment did not converge: " + result.bundle.solver_report);
  // Does each camera's model explain its images? Compare its RMS with the RMS of the sigmas its
  // corners were weighted with (the noise the adjustment and its covariance assume).
  std::vector<bool> rejected(result.views.size(), false);
  for (const ViewResidual& vr : result.bundle.views)
    if (vr.rejected && vr.view >= 0 && vr.view < static_cast<int>(rejected.size())) rejected[vr.view] = true;
  for (const CameraResult& cr : result.bundle.cameras) {
    const int c = index[cr.name];
    double sum_sigma2 = 0.0;
    int n = 0;
    for (size_t v = 0; v < result.views.size(); ++v) {
      if (result.views[v].camera != c || rejected[v]) continue;
      for (const TargetObservation& t : result.views[v].image.targets) {
        sum_sigma2 += t.sigma_px * t.sigma_px * static_cast<double>(t.pixels.size());
        n += static_cast<int>(t.pixels.size());
      }
    }
    if (n == 0) continue;
    const double sigma = std::sqrt(sum_sigma2 / n);
    if (cr.rms_px > options.model_warning_ratio * sigma) {
      std::ostringstream what;
      what.setf(std::ios::fixed);
      what.precision(2);
      what << "reprojection RMS " << cr.rms_px << " px is " << cr.rms_px / sigma << "x the corner noise (" << sigma
           << " px): the camera's " << (options.bundle.estimate_intrinsics ? "model" : "given intrinsics")
           << " do not fit its images, so its extrinsics and their sigmas are not reliable"
           << (options.bundle.estimate_intrinsics ? "" : " (estimate the intrinsics, or give the right ones)");
      result.model_warnings.push_back({cr.name, "", what.str()});
    }
  }
  return result;
}

namespace {

// Searches a few images without the target for markers of other dictionaries; the one that finds
// the most markers (with their ids) goes into the summary, named by the smallest predefined
// dictionary of its family that holds every id seen.
void ProbeOtherDictionaries(const std::vector<std::filesystem::path>& images, const std::string& dictionary,
                            const DetectOptions& detect, CameraDetectionSummary* summary) {
  static const char* const kCandidates[] = {"DICT_4X4_1000", "DICT_5X5_1000", "DICT_6X6_1000", "DICT_7X7_1000",
                                            "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_36h11", "DICT_APRILTAG_25h9",
                                            "DICT_APRILTAG_16h5"};
  constexpr size_t kProbeImages = 3;
  std::vector<cv::Mat> gray;
  for (size_t k = 0; k < kProbeImages && k < images.size(); ++k) {
    try {
      gray.push_back(io::ReadGrayImage(images[images.size() * k / kProbeImages]));
    } catch (const Error&) {
    }
  }
  // ArUco families first: the small AprilTag families (16h5 above all) decode texture as tags,
  // so they are asked only when no ArUco family finds anything, and then without bit errors.
  DetectOptions exact = detect;
  exact.max_hamming = 0;
  size_t best = 0;
  for (const char* candidate : kCandidates) {
    if (Family(candidate) == Family(dictionary)) continue;
    const bool apriltag = std::string(candidate).rfind("DICT_APRILTAG", 0) == 0;
    if (apriltag && best > 0) break;
    std::set<int> ids;
    size_t found = 0;
    for (const auto& g : gray)
      for (const auto& m : DetectMarkers(g, candidate, apriltag ? exact : detect)) ids.insert(m.id), ++found;
    if (found <= best) continue;
    best = found;
    summary->other_ids = ids;
    summary->other_dictionary = candidate;
    const std::string family = Family(candidate);
    if (family != candidate)
      for (const int size : {50, 100, 250, 1000})
        if (*ids.rbegin() < size) {
          summary->other_dictionary = family + "_" + std::to_string(size);
          break;
        }
  }
}

}  // namespace

DetectedSet DetectCalibrationSet(const io::LogDir& log, const std::vector<std::string>& cameras,
                                 const io::TargetSpec& target, const DetectSetOptions& options) {
  options.Validate();
  DetectedSet set;
  std::vector<std::pair<std::string, std::vector<io::ImageRecord>>> streams;
  for (const auto& cam : cameras) {
    if (!log.HasStream(cam))
      throw InputError(log.StreamDir(cam).string() + ": camera stream '" + cam + "' is missing (no data.csv)");
    streams.emplace_back(cam, io::ReadImageStream(log.StreamDir(cam)));
    set.images += static_cast<int>(streams.back().second.size());
  }
  Progress progress("calibrate: detecting", static_cast<size_t>(set.images),
                    options.show_progress && Progress::StderrIsTerminal());
  size_t done = 0;
  // One detector for the whole set: an AprilTag decoder costs ~150 ms to build.
  const TargetDetector detector(target, options.detect);
  const std::set<int> listed_ids(target.ids.begin(), target.ids.end());
  for (const auto& [cam, records] : streams) {
    CameraDetectionSummary summary;
    summary.camera = cam;
    summary.images = static_cast<int>(records.size());
    std::vector<std::filesystem::path> probe;  // non-blank images without the target
    for (const auto& rec : records) {
      progress.Update(++done);
      const std::filesystem::path path = log.ImagePath(cam, rec.filename);
      auto warn = [&](const std::string& what) {
        set.warnings.push_back({cam, path.string(), what});
        ++summary.skipped[what];
      };
      if (!std::filesystem::exists(path)) {
        warn("missing file");
        continue;
      }
      cv::Mat gray;
      try {
        gray = io::ReadGrayImage(path);
      } catch (const Error&) {
        warn("does not decode");
        continue;
      }
      cv::Scalar mean, stddev;
      cv::meanStdDev(gray, mean, stddev);
      if (stddev[0] < options.blank_frame_max_stddev) {
        warn("black frame");
        continue;
      }
      DetectionResult det = detector.Detect(gray);
      if (target.type == io::TargetType::kArucoMarkers && !listed_ids.empty())
        for (const auto& m : det.markers)
          if (!listed_ids.count(m.id)) summary.ignored_ids.insert(m.id);
      if (det.targets.empty()) {
        warn("no target detected");
        probe.push_back(path);
        continue;
      }
      ++summary.with_target;
      ImageObservation obs;
      obs.camera = cam;
      obs.t_ns = rec.t_ns;
      obs.image_path = path.string();
      obs.targets = std::move(det.targets);
      set.observations.push_back(std::move(obs));
    }
    if (summary.with_target == 0 && !target.dictionary.empty() && !probe.empty())
      ProbeOtherDictionaries(probe, target.dictionary, options.detect, &summary);
    set.cameras.push_back(std::move(summary));
  }
  progress.Finish();
  return set;
}

std::string CameraDetectionSummary::OneLine() const {
  std::string line = camera + ": target in " + std::to_string(with_target) + " of " + std::to_string(images) + " images";
  std::string rest;
  for (const auto& [what, n] : skipped) rest += (rest.empty() ? "" : ", ") + std::to_string(n) + " " + what;
  if (!rest.empty()) line += " (skipped: " + rest + ")";
  return line;
}

std::string CameraDetectionSummary::WhyNoTarget(const io::TargetSpec& target) const {
  auto ids = [](const std::set<int>& s) {
    std::string out;
    int n = 0;
    for (int id : s) {
      if (++n > 12) return out + ", ...";
      out += (out.empty() ? "" : ", ") + std::to_string(id);
    }
    return out;
  };
  std::string why = "camera " + camera + " never sees the calibration target (" + io::ToString(target.type) +
                    (target.dictionary.empty() ? "" : " of " + target.dictionary) + ") in its " +
                    std::to_string(images) + " images";
  if (!other_dictionary.empty()) {
    const std::string family = Family(other_dictionary);
    why += ": its images hold markers of " + other_dictionary + " (ids " + ids(other_ids) +
           (family != other_dictionary ? "; any larger " + family + " dictionary holds them too" : std::string()) +
           "), not of " + target.dictionary + ": is target.yaml's dictionary wrong?";
  }
  else if (!ignored_ids.empty())
    why += ": it sees markers " + ids(ignored_ids) + " of " + target.dictionary +
           ", which target.yaml's ids do not list: are its ids wrong?";
  else if (!skipped.empty() && skipped.count("no target detected") == 0)
    why += ": every image was skipped (" + OneLine().substr(camera.size() + 2) + ")";
  else
    why += ": no marker of any dictionary in the images searched (out of view, too small, or blurred?)";
  return why;
}

void RequireTargetSeen(const DetectedSet& set, const io::TargetSpec& target) {
  for (const auto& c : set.cameras)
    if (c.with_target == 0) throw UnsolvableError(c.WhyNoTarget(target) + ": no extrinsics");
}

void BoardScanSetOptions::Validate() const {
  detect.Validate();
  pnp.Validate();
  if (sync_tolerance_ns < 0) throw InputError("BoardScanSetOptions.sync_tolerance_ns must be >= 0");
  if (!(board_border_m >= 0.0)) throw InputError("BoardScanSetOptions.board_border_m must be >= 0");
  if (!(max_pnp_rms_px > 0.0)) throw InputError("BoardScanSetOptions.max_pnp_rms_px must be > 0");
}

BoardScanSet CollectBoardScans(const io::LogDir& log, const std::string& camera, const std::string& laser,
                               const io::TargetSpec& target, const CameraModel& model,
                               const BoardScanSetOptions& options) {
  options.Validate();
  if (!log.HasStream(laser))
    throw InputError(log.StreamDir(laser).string() + ": scan stream '" + laser + "' is missing (no data.csv)");
  const std::vector<io::ScanRecord> scans = io::ReadScanStream(log.StreamDir(laser));
  const std::vector<TimeNs> scan_times = io::Timestamps(scans);
  DetectedSet detected = DetectCalibrationSet(log, {camera}, target, options.detect);
  BoardScanSet set;
  set.warnings = detected.warnings;
  set.detection = detected.cameras.front();

  const TargetPoints layout = TargetLayout(target);
  Vec2 lo(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  Vec2 hi = -lo;
  for (const Vec3& p : layout.points_target_m) lo = lo.cwiseMin(p.head<2>()), hi = hi.cwiseMax(p.head<2>());
  if (layout.points_target_m.empty()) throw InputError("target: the board has no points");
  lo.array() -= options.board_border_m;
  hi.array() += options.board_border_m;

  for (const ImageObservation& obs : detected.observations) {
    const auto k = NearestWithin(scan_times, obs.t_ns, options.sync_tolerance_ns);
    if (!k) {
      set.warnings.push_back({camera, obs.image_path, "no scan within the sync tolerance"});
      continue;
    }
    // The board is the observation with the most points (markers of one board share its frame
    // only for board targets; for independent markers the largest one is used).
    const TargetObservation* best = nullptr;
    for (const auto& t : obs.targets)
      if (!best || t.pixels.size() > best->pixels.size()) best = &t;
    const PnpResult pnp = SolvePnp(*best, model, options.pnp);
    if (!pnp.ok || pnp.best().rms_px > options.max_pnp_rms_px) {
      set.warnings.push_back({camera, obs.image_path, "board pose not solvable or RMS above max_pnp_rms_px"});
      continue;
    }
    BoardScan b;
    b.t_ns = obs.t_ns;
    b.T_cam_board = pnp.best().T_cam_target;
    // The corners' noise from this fit's own residuals (2n residuals, 6 parameters).
    const double n_px = static_cast<double>(best->pixels.size());
    if (2.0 * n_px > 6.0) {
      const double sigma_px = pnp.best().rms_px * std::sqrt(n_px / (2.0 * n_px - 6.0));
      b.cov_T_cam_board = PoseCovariance(*best, model, b.T_cam_board, sigma_px);
    }
    b.board_min_m = lo;
    b.board_max_m = hi;
    const io::ScanRecord& scan = scans[*k];
    for (size_t i = 0; i < scan.ranges_m.size(); ++i) {
      if (!scan.IsReturn(i)) continue;
      const double a = scan.Angle(i), r = scan.ranges_m[i];
      b.scan_points_laser_m.emplace_back(r * std::cos(a), r * std::sin(a));
    }
    set.boards.push_back(std::move(b));
  }
  return set;
}

}  // namespace fusion::calib
