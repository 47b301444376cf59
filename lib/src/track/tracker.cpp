#include "fusion/track/tracker.hpp"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "fusion/core/error.hpp"
#include "track/assignment.hpp"

namespace fusion::track {
namespace {

using Mat4 = Eigen::Matrix4d;

void RequirePositive(double v, const char* field) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw InputError(std::string("tracking.") + field + " must be positive and finite");
}

// The constant-velocity transition and its white-acceleration process noise over dt seconds.
void Transition(double dt, double q, Mat4* F, Mat4* Q) {
  F->setIdentity();
  (*F)(0, 2) = dt;
  (*F)(1, 3) = dt;
  Q->setZero();
  const double a = q * dt * dt * dt / 3.0, b = q * dt * dt / 2.0, c = q * dt;
  for (int i = 0; i < 2; ++i) {
    (*Q)(i, i) = a;
    (*Q)(i, i + 2) = b;
    (*Q)(i + 2, i) = b;
    (*Q)(i + 2, i + 2) = c;
  }
}

Vec4 StateOf(const Track& t) { return Vec4(t.position_m.x(), t.position_m.y(), t.velocity_mps.x(), t.velocity_mps.y()); }

void SetState(Track* t, const Vec4& x) {
  t->position_m = x.head<2>();
  t->velocity_mps = x.tail<2>();
}

double LargestSigma(const Mat2& cov) {
  const Eigen::SelfAdjointEigenSolver<Mat2> eig(cov, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
}

}  // namespace

void TrackerOptions::Validate() const {
  detection.Validate();
  RequirePositive(accel_density, "accel_density");
  RequirePositive(measurement_sigma_m, "measurement_sigma_m");
  RequirePositive(initial_speed_sigma_mps, "initial_speed_sigma_mps");
  RequirePositive(gate_chi2, "gate_chi2");
  RequirePositive(max_association_distance_m, "max_association_distance_m");
  if (!(min_birth_separation_m >= 0.0)) throw InputError("tracking.min_birth_separation_m must be >= 0");
  if (confirm_hits < 1) throw InputError("tracking.confirm_hits must be >= 1");
  if (confirm_window < confirm_hits || confirm_window > 32)
    throw InputError("tracking.confirm_window must be in [confirm_hits, 32]");
  RequirePositive(max_coast_tentative_s, "max_coast_tentative_s");
  RequirePositive(max_coast_confirmed_s, "max_coast_confirmed_s");
  if (!(max_coast_unseen_s >= max_coast_confirmed_s))
    throw InputError("tracking.max_coast_unseen_s must be >= max_coast_confirmed_s");
  RequirePositive(max_position_sigma_m, "max_position_sigma_m");
  if (!(merge_distance_m >= 0.0)) throw InputError("tracking.merge_distance_m must be >= 0");
  if (!(merge_speed_difference_mps >= 0.0))
    throw InputError("tracking.merge_speed_difference_mps must be >= 0");
  RequirePositive(moving_on_speed_mps, "moving_on_speed_mps");
  if (!(moving_off_speed_mps >= 0.0 && moving_off_speed_mps <= moving_on_speed_mps))
    throw InputError("tracking.moving_off_speed_mps must be in [0, moving_on_speed_mps] (the hysteresis)");
  RequirePositive(moving_window_s, "moving_window_s");
  if (!(moving_min_age_s >= 0.0)) throw InputError("tracking.moving_min_age_s must be >= 0");
  if (!(moving_on_duration_s >= 0.0)) throw InputError("tracking.moving_on_duration_s must be >= 0");
  if (!(max_radius_jump_m > 0.0) || !std::isfinite(max_radius_jump_m))
    throw InputError("tracking.max_radius_jump_m must be a finite number of metres > 0");
  if (!(moving_max_hit_gap_s > 0.0) || !std::isfinite(moving_max_hit_gap_s))
    throw InputError("tracking.moving_max_hit_gap_s must be a finite number of seconds > 0");
  if (!(moving_min_displacement_m >= 0.0))
    throw InputError("tracking.moving_min_displacement_m must be >= 0");
  if (!(early_min_displacement_m >= 0.0 && early_min_displacement_m <= moving_min_displacement_m))
    throw InputError("tracking.early_min_displacement_m must be in [0, moving_min_displacement_m]");
  if (!(maybe_moving_coast_s >= 0.0) || !std::isfinite(maybe_moving_coast_s))
    throw InputError("tracking.maybe_moving_coast_s must be a finite number of seconds >= 0");
  RequirePositive(persistence_cell_m, "persistence_cell_m");
  RequirePositive(persistence_rise_s, "persistence_rise_s");
  RequirePositive(persistence_decay_s, "persistence_decay_s");
  if (!(persistent_level > 0.0 && persistent_level < 1.0))
    throw InputError("tracking.persistent_level must be in (0, 1)");
  if (!(max_persistent_fraction >= 0.0 && max_persistent_fraction <= 1.0))
    throw InputError("tracking.max_persistent_fraction must be in [0, 1]");
  if (!(radius_smoothing > 0.0 && radius_smoothing <= 1.0))
    throw InputError("tracking.radius_smoothing must be in (0, 1]");
}

TrackPrediction PredictAt(const Track& track, TimeNs t_ns, double accel_density) {
  FUSION_CHECK(t_ns >= track.t_ns, "PredictAt: a time before the track's");
  FUSION_CHECK(accel_density >= 0.0, "PredictAt: accel_density must be >= 0");
  const double dt = NsToSeconds(t_ns - track.t_ns);
  Mat4 F, Q;
  Transition(dt, accel_density, &F, &Q);
  const Vec4 x = F * StateOf(track);
  const Mat4 P = F * track.covariance * F.transpose() + Q;
  TrackPrediction p;
  p.t_ns = t_ns;
  p.position_m = x.head<2>();
  p.covariance_m2 = 0.5 * (P.topLeftCorner<2, 2>() + P.topLeftCorner<2, 2>().transpose());
  return p;
}

std::vector<Track> TrackerResult::Confirmed(bool moving_only) const {
  std::vector<Track> out;
  for (const Track& t : tracks)
    if (t.confirmed() && (!moving_only || t.moving)) out.push_back(t);
  return out;
}

std::vector<Track> TrackerResult::ConfirmedMaybeMoving() const {
  std::vector<Track> out;
  for (const Track& t : tracks)
    if (t.confirmed() && t.maybe_moving) out.push_back(t);
  return out;
}

Tracker::Tracker(const TrackerOptions& options) : options_(options) { options_.Validate(); }

TrackPrediction Tracker::PredictAt(const Track& track, TimeNs t_ns) const {
  return track::PredictAt(track, t_ns, options_.accel_density);
}

TrackerResult Tracker::Update(const TrackerInput& input) {
  if (any_update_ && input.t_ns <= last_t_ns_)
    throw InputError("track: update at " + std::to_string(input.t_ns) + " ns is not after the previous one (" +
                     std::to_string(last_t_ns_) + " ns): scans must come in increasing time");
  const TrackerOptions& o = options_;
  TrackerResult result;
  result.t_ns = input.t_ns;

  DetectionInput din;
  din.viewpoint_m = input.robot_pose.translation();
  din.laser_points_m = &input.laser_points_m;
  din.camera_points_m = &input.camera_points_m;
  din.is_static = input.is_static;
  DetectionResult det = DetectPeople(din, o.detection);
  result.segments = static_cast<int>(det.segments.size());
  for (const Segment& s : det.segments) result.rejected_segments += s.rejected ? 1 : 0;
  result.static_points = det.static_points;
  result.detections = det.detections;
  const std::vector<Detection>& dets = result.detections;
  const std::vector<double> persistent = Persistence(input, dets);
  std::vector<int> detection_of_slot;

  // Prediction of every track to the scan's time.
  for (Slot& s : slots_) {
    const double dt = NsToSeconds(input.t_ns - s.track.t_ns);
    Mat4 F, Q;
    Transition(dt, o.accel_density, &F, &Q);
    SetState(&s.track, F * StateOf(s.track));
    s.track.covariance = F * s.track.covariance * F.transpose() + Q;
    s.track.t_ns = input.t_ns;
  }

  // Gated global nearest neighbour.
  const double r2 = o.measurement_sigma_m * o.measurement_sigma_m;
  const Mat2 R = r2 * Mat2::Identity();
  const int nt = static_cast<int>(slots_.size()), nd = static_cast<int>(dets.size());
  const double forbidden = std::numeric_limits<double>::infinity();
  std::vector<double> cost(static_cast<size_t>(nt) * static_cast<size_t>(nd), forbidden);
  for (int i = 0; i < nt; ++i) {
    const Track& t = slots_[static_cast<size_t>(i)].track;
    const Mat2 S = t.position_covariance() + R;
    const Eigen::LLT<Mat2> llt(S);
    for (int j = 0; j < nd; ++j) {
      const Vec2 nu = dets[static_cast<size_t>(j)].position_m - t.position_m;
      if (nu.norm() > o.max_association_distance_m) continue;
      const double d2 = nu.dot(llt.solve(nu));
      if (d2 <= o.gate_chi2) cost[static_cast<size_t>(i) * static_cast<size_t>(nd) + static_cast<size_t>(j)] = d2;
    }
  }
  const std::vector<int> assigned = internal::MinCostAssignment(cost, nt, nd, forbidden);
  detection_of_slot = assigned;
  std::vector<char> det_used(static_cast<size_t>(nd), 0);
  for (int i = 0; i < nt; ++i) {
    Slot& s = slots_[static_cast<size_t>(i)];
    s.hit_history <<= 1;
    ++s.updates;
    const int j = assigned[static_cast<size_t>(i)];
    if (j < 0) {
      ++s.track.misses;
      continue;
    }
    const Detection& d = dets[static_cast<size_t>(j)];
    det_used[static_cast<size_t>(j)] = 1;
    ++result.associated;
    // A detection much larger or smaller than the track is another composition of the object
    // (a table leg alone, then with the table top's edge the camera sees beside it): its centre
    // moved, the object did not. The track takes the new centre without a velocity from the jump
    // and its displacement history starts there; the hit is no moving evidence.
    const bool recomposed = std::abs(d.radius_m - s.track.radius_m) > o.max_radius_jump_m;
    s.reacquired = recomposed || NsToSeconds(input.t_ns - s.last_hit_ns) > o.moving_max_hit_gap_s;
    if (recomposed) {
      s.track.position_m = d.position_m;
      s.track.radius_m = d.radius_m;
      s.track.covariance.topLeftCorner<2, 2>() = Mat2::Identity() * r2;
      s.track.covariance.topRightCorner<2, 2>().setZero();
      s.track.covariance.bottomLeftCorner<2, 2>().setZero();
      s.recent_positions.clear();
    }
    // Kalman update, Joseph form (stays symmetric positive definite).
    Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
    H(0, 0) = 1.0;
    H(1, 1) = 1.0;
    const Mat4& P = s.track.covariance;
    const Mat2 S = H * P * H.transpose() + R;
    const Eigen::Matrix<double, 4, 2> K = P * H.transpose() * S.inverse();
    const Vec4 x = StateOf(s.track) + K * (d.position_m - s.track.position_m);
    const Mat4 IKH = Mat4::Identity() - K * H;
    Mat4 Pn = IKH * P * IKH.transpose() + K * R * K.transpose();
    s.track.covariance = 0.5 * (Pn + Pn.transpose());
    SetState(&s.track, x);
    s.track.radius_m += o.radius_smoothing * (d.radius_m - s.track.radius_m);
    s.track.sources = d.sources;
    s.track.misses = 0;
    ++s.track.hits;
    s.hit_history |= 1u;
    s.last_hit_ns = input.t_ns;
  }

  // Births at unassigned detections away from live tracks.
  for (int j = 0; j < nd; ++j) {
    if (det_used[static_cast<size_t>(j)]) continue;
    const Detection& d = dets[static_cast<size_t>(j)];
    bool near = false;
    for (const Slot& s : slots_)
      if ((s.track.position_m - d.position_m).norm() < o.min_birth_separation_m) near = true;
    if (near) continue;
    Slot s;
    s.track.id = next_id_++;
    s.track.t_ns = input.t_ns;
    s.track.position_m = d.position_m;
    s.track.velocity_mps = Vec2::Zero();
    s.track.covariance = Mat4::Zero();
    s.track.covariance(0, 0) = s.track.covariance(1, 1) = r2;
    s.track.covariance(2, 2) = s.track.covariance(3, 3) = o.initial_speed_sigma_mps * o.initial_speed_sigma_mps;
    s.track.radius_m = d.radius_m;
    s.track.sources = d.sources;
    s.track.hits = 1;
    s.hit_history = 1u;
    s.updates = 1;
    s.birth_ns = s.last_hit_ns = input.t_ns;
    slots_.push_back(std::move(s));
    detection_of_slot.push_back(j);
    ++result.born;
  }

  Manage(input, result, persistent, detection_of_slot);
  last_t_ns_ = input.t_ns;
  any_update_ = true;
  for (const Slot& s : slots_) result.tracks.push_back(s.track);
  return result;
}

std::vector<double> Tracker::Persistence(const TrackerInput& input, const std::vector<Detection>& dets) {
  const TrackerOptions& o = options_;
  const double cell = o.persistence_cell_m;
  const auto key = [cell](const Vec2& p) {
    const auto cx = static_cast<std::int64_t>(std::floor(p.x() / cell)), cy = static_cast<std::int64_t>(std::floor(p.y() / cell));
    // The shift on the unsigned pattern: a negative index shifted left is undefined before C++20.
    return static_cast<std::int64_t>((static_cast<std::uint64_t>(cx) << 32) ^
                                     (static_cast<std::uint64_t>(cy) & 0xffffffffULL));
  };
  const auto decayed = [&](const Cell& c) {
    return static_cast<double>(c.p) * std::exp(-NsToSeconds(input.t_ns - c.t_ns) / o.persistence_decay_s);
  };
  // The fraction first (the memory before this scan), then the update.
  std::vector<double> fraction(dets.size(), 0.0);
  std::vector<int> near(dets.size(), 0);
  for (const std::vector<Vec2>* list : {&input.laser_points_m, &input.camera_points_m}) {
    for (const Vec2& p : *list) {
      if (!p.allFinite()) continue;
      for (size_t j = 0; j < dets.size(); ++j) {
        if ((p - dets[j].position_m).squaredNorm() > std::pow(dets[j].radius_m + cell, 2)) continue;
        ++near[j];
        const auto it = persistence_.find(key(p));
        if (it != persistence_.end() && decayed(it->second) > o.persistent_level) fraction[j] += 1.0;
      }
    }
  }
  for (size_t j = 0; j < dets.size(); ++j) fraction[j] = near[j] > 0 ? fraction[j] / near[j] : 0.0;
  // A cell is raised once per scan, however many points fell in it.
  const double dt = any_update_ ? NsToSeconds(input.t_ns - last_t_ns_) : 0.0;
  const double rise = 1.0 - std::exp(-dt / o.persistence_rise_s);
  for (const std::vector<Vec2>* list : {&input.laser_points_m, &input.camera_points_m}) {
    for (const Vec2& p : *list) {
      if (!p.allFinite()) continue;
      Cell& c = persistence_[key(p)];
      if (c.t_ns == input.t_ns && c.p > 0.0f) continue;
      const double now = decayed(c);
      c.p = static_cast<float>(now + (1.0 - now) * rise);
      c.t_ns = input.t_ns;
    }
  }
  // Forget cells that have decayed away (bounded memory as the robot travels).
  if (++scans_since_prune_ >= 200) {
    scans_since_prune_ = 0;
    for (auto it = persistence_.begin(); it != persistence_.end();) {
      if (decayed(it->second) < 0.01) it = persistence_.erase(it);
      else ++it;
    }
  }
  return fraction;
}

void Tracker::Manage(const TrackerInput& input, TrackerResult& result,
                     const std::vector<double>& persistent_fraction,
                     const std::vector<int>& detection_of_slot) {
  FUSION_CHECK(detection_of_slot.size() == slots_.size(), "one detection index per slot");
  for (size_t i = 0; i < slots_.size(); ++i) {
    const int j = detection_of_slot[i];
    slots_[i].in_free_space = j >= 0 && persistent_fraction[static_cast<size_t>(j)] <= options_.max_persistent_fraction;
  }
  const TrackerOptions& o = options_;
  const std::uint32_t window_mask = o.confirm_window >= 32 ? 0xffffffffu : ((1u << o.confirm_window) - 1u);
  std::vector<char> dead(slots_.size(), 0);
  const TimeNs t_ns = input.t_ns;
  const TimeNs dt_ns = any_update_ ? t_ns - last_t_ns_ : 0;
  // Only a walker is kept unseen: a static track (furniture) is in the map anyway, and coasting it
  // lets its stale velocity drag the association of the legs it stands among.
  auto unseen_by_sensors = [&](const Track& t) {
    return t.maybe_moving && input.in_view && !input.in_view(t.position_m);
  };
  for (size_t i = 0; i < slots_.size(); ++i) {
    Slot& s = slots_[i];
    Track& t = s.track;
    if (!t.confirmed() && static_cast<int>(std::bitset<32>(s.hit_history & window_mask).count()) >= o.confirm_hits)
      t.state = TrackState::kConfirmed;
    const double coast_s = NsToSeconds(t_ns - s.last_hit_ns);
    const bool unseen = unseen_by_sensors(t);
    // Time missed while in view: a miss outside the view is not evidence of absence.
    if (t.misses == 0)
      s.missed_in_view_ns = 0;
    else if (!unseen)
      s.missed_in_view_ns += dt_ns;
    if (t.confirmed()) {
      if (NsToSeconds(s.missed_in_view_ns) > o.max_coast_confirmed_s || coast_s > o.max_coast_unseen_s)
        dead[i] = 1;
    } else if (coast_s > o.max_coast_tentative_s || t.misses > o.confirm_window - o.confirm_hits) {
      dead[i] = 1;  // can no longer reach confirm_hits in its window in time
    }
    // Unseen, the track's time is bounded by max_coast_unseen_s instead.
    if (LargestSigma(t.position_covariance()) > o.max_position_sigma_m && !(t.confirmed() && unseen))
      dead[i] = 1;
  }
  // Merged tracks: keep the confirmed one, else the older one.
  for (size_t a = 0; a < slots_.size(); ++a) {
    for (size_t b = a + 1; b < slots_.size(); ++b) {
      if (dead[a] || dead[b]) continue;
      const Track &ta = slots_[a].track, &tb = slots_[b].track;
      if ((ta.position_m - tb.position_m).norm() >= o.merge_distance_m ||
          (ta.velocity_mps - tb.velocity_mps).norm() >= o.merge_speed_difference_mps)
        continue;
      const bool drop_b = ta.confirmed() != tb.confirmed() ? ta.confirmed() : ta.id < tb.id;
      dead[drop_b ? b : a] = 1;
    }
  }
  std::vector<Slot> kept;
  kept.reserve(slots_.size());
  for (size_t i = 0; i < slots_.size(); ++i) {
    if (dead[i]) {
      ++result.deleted;
      continue;
    }
    kept.push_back(std::move(slots_[i]));
  }
  slots_ = std::move(kept);

  // Moving decision and ages.
  const TimeNs window_ns = SecondsToNs(o.moving_window_s);
  for (Slot& s : slots_) {
    Track& t = s.track;
    t.age_s = NsToSeconds(t_ns - s.birth_ns);
    // Only hits are evidence: a coasting track (its velocity extrapolated) never becomes moving.
    const bool hit = t.misses == 0;
    auto& hist = s.recent_positions;
    if (hit) hist.emplace_back(t_ns, t.position_m);
    while (hist.size() > 1 && hist.front().first < t_ns - window_ns) hist.erase(hist.begin());
    const double speed = t.velocity_mps.norm();
    const double displacement = hist.empty() ? 0.0 : (t.position_m - hist.front().second).norm();
    // The conditions for becoming moving, with the displacement it must have made.
    const auto moving_conditions = [&](double min_displacement_m) {
      return s.in_free_space && t.age_s >= o.moving_min_age_s && speed > o.moving_on_speed_mps &&
             displacement >= min_displacement_m;
    };
    // A re-acquiring hit is no evidence yet (it starts at the next hit).
    const bool reacquired = hit && s.reacquired;
    if (hit) s.early_evidence = !reacquired && moving_conditions(o.early_min_displacement_m);
    if (!t.moving) {
      const bool evidence = !reacquired && moving_conditions(o.moving_min_displacement_m);
      if (!hit) {
        // a coast neither adds nor breaks evidence (but never completes it)
      } else if (!evidence) {
        s.moving_evidence_since = -1;
      } else {
        if (s.moving_evidence_since < 0) s.moving_evidence_since = t_ns;
        if (NsToSeconds(t_ns - s.moving_evidence_since) >= o.moving_on_duration_s) t.moving = true;
      }
    } else if (speed < o.moving_off_speed_mps || (hit && !s.in_free_space)) {
      t.moving = false;
      s.moving_evidence_since = -1;
    }
    // The early evidence outlives the last hit by maybe_moving_coast_s only: coasting longer, its
    // velocity from a few hits (a static cylinder's centre shifting with the viewpoint gives as
    // much) would be extrapolated into a phantom walker.
    t.maybe_moving =
        t.moving || (s.early_evidence && NsToSeconds(t_ns - s.last_hit_ns) <= o.maybe_moving_coast_s);
  }
}

}  // namespace fusion::track
