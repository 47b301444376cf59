#include "fusion/calib/graph.hpp"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <set>

#include "fusion/core/error.hpp"
#include "solve_internal.hpp"

namespace fusion::calib {

void RobustMeanOptions::Validate() const {
  if (!(outlier_sigmas > 0.0)) throw InputError("RobustMeanOptions.outlier_sigmas must be > 0");
  if (!(min_rotation_gate_deg >= 0.0)) throw InputError("RobustMeanOptions.min_rotation_gate_deg must be >= 0");
  if (!(min_translation_gate_m >= 0.0)) throw InputError("RobustMeanOptions.min_translation_gate_m must be >= 0");
  if (max_iterations < 1) throw InputError("RobustMeanOptions.max_iterations must be >= 1");
}

void GraphOptions::Validate() const {
  if (!(consensus_rotation_deg > 0.0)) throw InputError("GraphOptions.consensus_rotation_deg must be > 0");
  if (!(consensus_translation_m > 0.0)) throw InputError("GraphOptions.consensus_translation_m must be > 0");
  if (min_shared_targets < 1) throw InputError("GraphOptions.min_shared_targets must be >= 1");
  if (!(rotation_floor_deg > 0.0)) throw InputError("GraphOptions.rotation_floor_deg must be > 0");
  if (!(translation_floor_m > 0.0)) throw InputError("GraphOptions.translation_floor_m must be > 0");
  if (!(score_cap_px > 0.0)) throw InputError("GraphOptions.score_cap_px must be > 0");
  mean.Validate();
}

namespace {

double RotationDistanceDeg(const Isometry3& a, const Isometry3& b) {
  return RadToDeg(RotationAngle(a.linear().transpose() * b.linear()));
}
double TranslationDistance(const Isometry3& a, const Isometry3& b) {
  return (a.translation() - b.translation()).norm();
}

Mat3 ProjectToSo3(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) D(2, 2) = -1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace

RobustMeanResult RobustMeanSe3(const std::vector<Isometry3>& samples, const RobustMeanOptions& options) {
  using internal::Median;
  options.Validate();
  FUSION_CHECK(!samples.empty(), "RobustMeanSe3 needs at least one sample");
  RobustMeanResult r;
  const size_t n = samples.size();
  r.inlier.assign(n, true);
  // Start from the geodesic-median-like sample (the one closest to all others), robust to a
  // minority of outliers before the first mean.
  size_t start = 0;
  double best_score = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    std::vector<double> d;
    for (size_t j = 0; j < n; ++j)
      d.push_back(DegToRad(RotationDistanceDeg(samples[i], samples[j])) + TranslationDistance(samples[i], samples[j]));
    const double s = Median(d);
    if (s < best_score) best_score = s, start = i;
  }
  Isometry3 mean = samples[start];
  for (int it = 0; it < options.max_iterations; ++it) {
    std::vector<double> dr(n), dt(n);
    for (size_t i = 0; i < n; ++i) {
      dr[i] = RotationDistanceDeg(mean, samples[i]);
      dt[i] = TranslationDistance(mean, samples[i]);
    }
    const double gate_r = std::max(options.min_rotation_gate_deg, options.outlier_sigmas * 1.4826 * Median(dr));
    const double gate_t = std::max(options.min_translation_gate_m, options.outlier_sigmas * 1.4826 * Median(dt));
    std::vector<bool> inlier(n);
    for (size_t i = 0; i < n; ++i) inlier[i] = dr[i] <= gate_r && dt[i] <= gate_t;
    if (std::none_of(inlier.begin(), inlier.end(), [](bool b) { return b; })) inlier[start] = true;
    Mat3 sumR = Mat3::Zero();
    Vec3 sumt = Vec3::Zero();
    int count = 0;
    for (size_t i = 0; i < n; ++i) {
      if (!inlier[i]) continue;
      sumR += samples[i].linear();
      sumt += samples[i].translation();
      ++count;
    }
    Isometry3 next = Isometry3::Identity();
    next.linear() = ProjectToSo3(sumR);
    next.translation() = sumt / count;
    const bool same = inlier == r.inlier && it > 0;
    mean = next;
    r.inlier = inlier;
    r.inliers = count;
    if (same) break;
  }
  double s2r = 0.0, s2t = 0.0;
  for (size_t i = 0; i < n; ++i) {
    if (!r.inlier[i]) continue;
    s2r += std::pow(RotationDistanceDeg(mean, samples[i]), 2);
    s2t += std::pow(TranslationDistance(mean, samples[i]), 2);
  }
  r.rms_rotation_deg = std::sqrt(s2r / r.inliers);
  r.rms_translation_m = std::sqrt(s2t / r.inliers);
  r.mean = mean;
  r.ok = true;
  return r;
}

namespace {

struct Detection {
  int view = -1;
  int target = -1;  // index into the view's targets
};

}  // namespace

GraphResult InitializeGraph(const std::vector<std::string>& camera_names, const std::vector<CameraModel>& models,
                            int reference, const std::vector<CalibView>& views, const GraphOptions& options) {
  options.Validate();
  const int n_cam = static_cast<int>(camera_names.size());
  FUSION_CHECK(static_cast<int>(models.size()) == n_cam, "InitializeGraph: one model per camera");
  FUSION_CHECK(reference >= 0 && reference < n_cam, "InitializeGraph: reference index out of range");

  // Target nodes and their detections.
  std::map<TargetKey, std::vector<Detection>> nodes;
  for (int v = 0; v < static_cast<int>(views.size()); ++v) {
    const CalibView& view = views[v];
    FUSION_CHECK(view.camera >= 0 && view.camera < n_cam, "CalibView.camera out of range");
    FUSION_CHECK(view.pnp.size() == view.image.targets.size(), "CalibView: one PnP result per target");
    for (int t = 0; t < static_cast<int>(view.pnp.size()); ++t) {
      if (!view.pnp[t].ok) continue;
      nodes[{view.instant, view.image.targets[t].target_id}].push_back({v, t});
    }
  }

  // Candidate relative poses per camera pair, grouped by target node.
  std::map<std::pair<int, int>, std::vector<std::vector<Isometry3>>> pair_candidates;
  for (const auto& [key, dets] : nodes) {
    (void)key;
    for (size_t i = 0; i < dets.size(); ++i) {
      for (size_t j = 0; j < dets.size(); ++j) {
        const CalibView& va = views[dets[i].view];
        const CalibView& vb = views[dets[j].view];
        if (va.camera >= vb.camera) continue;
        std::vector<Isometry3> candidates;
        for (const auto& ha : va.pnp[dets[i].target].hypotheses)
          for (const auto& hb : vb.pnp[dets[j].target].hypotheses)
            candidates.push_back(ha.T_cam_target * hb.T_cam_target.inverse());  // T_a_b
        pair_candidates[{va.camera, vb.camera}].push_back(std::move(candidates));
      }
    }
  }

  GraphResult result;
  auto within = [&](const Isometry3& a, const Isometry3& b) {
    return RotationDistanceDeg(a, b) <= options.consensus_rotation_deg &&
           TranslationDistance(a, b) <= options.consensus_translation_m;
  };
  for (const auto& [pair, per_node] : pair_candidates) {
    // Consensus: the candidate supported by most target nodes (any of their hypotheses).
    const Isometry3* best = nullptr;
    int best_support = -1;
    double best_spread = std::numeric_limits<double>::infinity();
    for (const auto& node_c : per_node) {
      for (const auto& c : node_c) {
        int support = 0;
        double spread = 0.0;
        for (const auto& other : per_node) {
          double closest = std::numeric_limits<double>::infinity();
          for (const auto& o : other)
            if (within(c, o)) closest = std::min(closest, RotationDistanceDeg(c, o));
          if (std::isfinite(closest)) ++support, spread += closest;
        }
        if (support > best_support || (support == best_support && spread < best_spread)) {
          best = &c, best_support = support, best_spread = spread;
        }
      }
    }
    if (best == nullptr || best_support < options.min_shared_targets) continue;
    std::vector<Isometry3> chosen;
    for (const auto& other : per_node) {
      const Isometry3* pick = nullptr;
      double closest = std::numeric_limits<double>::infinity();
      for (const auto& o : other) {
        const double d = RotationDistanceDeg(*best, o);
        if (within(*best, o) && d < closest) closest = d, pick = &o;
      }
      if (pick) chosen.push_back(*pick);
    }
    const RobustMeanResult mean = RobustMeanSe3(chosen, options.mean);
    CameraEdge edge;
    edge.from = pair.first;
    edge.to = pair.second;
    edge.T_from_to = mean.mean;
    edge.shared_targets = static_cast<int>(per_node.size());
    edge.inliers = mean.inliers;
    edge.rms_rotation_deg = mean.rms_rotation_deg;
    edge.rms_translation_m = mean.rms_translation_m;
    const double sr = DegToRad(std::max(mean.rms_rotation_deg, options.rotation_floor_deg));
    const double st = std::max(mean.rms_translation_m, options.translation_floor_m);
    edge.variance = (sr * sr + st * st) / mean.inliers;
    if (edge.inliers >= options.min_shared_targets) result.edges.push_back(edge);
  }

  // Best-conditioned chains: Dijkstra from the reference, path cost = summed edge variances.
  std::vector<double> cost(n_cam, std::numeric_limits<double>::infinity());
  std::vector<int> prev(n_cam, -1);
  result.T_ref_cam.assign(n_cam, Isometry3::Identity());
  cost[reference] = 0.0;
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  queue.push({0.0, reference});
  std::vector<bool> done(n_cam, false);
  while (!queue.empty()) {
    const int a = queue.top().second;
    queue.pop();
    if (done[a]) continue;
    done[a] = true;
    for (const CameraEdge& e : result.edges) {
      int b = -1;
      Isometry3 T_a_b;
      if (e.from == a) b = e.to, T_a_b = e.T_from_to;
      else if (e.to == a) b = e.from, T_a_b = e.T_from_to.inverse();
      else continue;
      if (done[b] || cost[a] + e.variance >= cost[b]) continue;
      cost[b] = cost[a] + e.variance;
      prev[b] = a;
      result.T_ref_cam[b] = result.T_ref_cam[a] * T_a_b;
      queue.push({cost[b], b});
    }
  }
  std::string missing;
  for (int c = 0; c < n_cam; ++c) {
    if (std::isfinite(cost[c])) continue;
    missing += (missing.empty() ? "" : ", ") + camera_names[c];
  }
  if (!missing.empty()) {
    throw UnsolvableError("camera " + missing + " is never seen at the same instant as a target that the reference '" +
                          camera_names[reference] + "' sees (directly or through other cameras): no extrinsics");
  }
  result.chain.assign(n_cam, {});
  for (int c = 0; c < n_cam; ++c) {
    for (int x = c; x != -1; x = prev[x]) result.chain[c].insert(result.chain[c].begin(), x);
  }

  // Target nodes: the hypothesis (over all detections) that best explains every detection.
  result.chosen_hypothesis.assign(views.size(), {});
  for (size_t v = 0; v < views.size(); ++v) result.chosen_hypothesis[v].assign(views[v].pnp.size(), -1);
  for (const auto& [key, dets] : nodes) {
    double best_score = std::numeric_limits<double>::infinity();
    Isometry3 best_T = Isometry3::Identity();
    for (const Detection& d : dets) {
      const CalibView& view = views[d.view];
      for (const auto& h : view.pnp[d.target].hypotheses) {
        const Isometry3 T_ref_target = result.T_ref_cam[view.camera] * h.T_cam_target;
        double score = 0.0;
        for (const Detection& e : dets) {
          const CalibView& ve = views[e.view];
          const TargetObservation& obs = ve.image.targets[e.target];
          const double rms = ReprojectionRms(obs, models[ve.camera],
                                             result.T_ref_cam[ve.camera].inverse() * T_ref_target);
          const double capped = std::min(rms, options.score_cap_px);
          score += capped * capped * static_cast<double>(obs.pixels.size());
        }
        if (score < best_score) best_score = score, best_T = T_ref_target;
      }
    }
    result.T_ref_target[key] = best_T;
    for (const Detection& d : dets) {
      const CalibView& view = views[d.view];
      const Isometry3 expected = result.T_ref_cam[view.camera].inverse() * best_T;
      double closest = std::numeric_limits<double>::infinity();
      const auto& hyps = view.pnp[d.target].hypotheses;
      for (int h = 0; h < static_cast<int>(hyps.size()); ++h) {
        const double dist = RotationDistanceDeg(expected, hyps[h].T_cam_target);
        if (dist < closest) closest = dist, result.chosen_hypothesis[d.view][d.target] = h;
      }
    }
  }
  result.ok = true;
  return result;
}

}  // namespace fusion::calib
