// Marker corner refinement by fitting the marker's outer border.
//
// Why not cv::cornerSubPix: a marker corner is not a saddle point. Its subpixel window
// (OpenCV's default 5 px) reaches the inner bits of a 25-40 px marker, whose edges pull the
// corner inwards by up to a few pixels. The outer border, in contrast, is a long straight
// dark-to-bright step (black border, white quiet zone) on every marker: sampling that step
// across each edge and fitting the edge gives corners whose error shrinks with the edge length
// instead of growing as the marker gets small. Only the dark-to-bright part of the gradient is
// used, so the bright-to-dark steps of inner bits (one cell inside) never contribute.
#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "fusion/calib/detect.hpp"

namespace fusion::calib {
namespace {

// Bilinear sample of an 8-bit image at OpenCV pixel coordinates; false outside.
inline bool Sample(const cv::Mat& img, double x, double y, double& value) {
  if (x < 0.0 || y < 0.0 || x > img.cols - 1.001 || y > img.rows - 1.001) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double ax = x - x0, ay = y - y0;
  const uint8_t* r0 = img.ptr<uint8_t>(y0);
  const uint8_t* r1 = img.ptr<uint8_t>(y0 + 1);
  value = (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
          ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
  return true;
}

// Strong blur merges the outer edge of the one-cell black border with the edge of the inner
// bit next to it (bright-to-dark, one cell inwards): the centroid of the dark-to-bright
// derivative then moves outwards (0.3-0.4 px for sigma 1.5 px on a 25 px marker). Here the
// signed derivative across the border is fitted with the model of both edges blurred by the
// same Gaussian, A [N(d - e) - r N(d - e + w)] (r: how bright the inner cell is, w: the
// cell width), by Levenberg-Marquardt, starting at the centroid estimate e0. Only used when
// the profile is wide (sigma > kMinSigmaPx), where the bias matters. False: keep e0.
bool FitBlurredBorder(const cv::Mat& gray, const Vec2& base, const Vec2& nrm, double e0,
                      double cell_px, double& e_out) {
  constexpr double kStep = 0.25;
  constexpr double kMinSigmaPx = 1.0;
  const double lo = e0 - cell_px - 3.5, hi = e0 + 3.5;
  std::vector<double> d, g;
  double prev = 0.0;
  for (double t = lo; t <= hi + 1e-9; t += kStep) {
    const Vec2 q = base + t * nrm;
    double val = 0.0;
    if (!Sample(gray, q.x(), q.y(), val)) return false;
    if (t > lo) {
      d.push_back(t - 0.5 * kStep);
      g.push_back((val - prev) / kStep);
    }
    prev = val;
  }
  // Width of the positive lobe around e0.
  double sw = 0.0, s2 = 0.0, amax = 0.0;
  for (size_t k = 0; k < d.size(); ++k) {
    if (g[k] <= 0.0 || std::abs(d[k] - e0) > 3.0) continue;
    sw += g[k];
    s2 += g[k] * (d[k] - e0) * (d[k] - e0);
    amax = std::max(amax, g[k]);
  }
  if (sw <= 0.0) return false;
  const double sigma0 = std::sqrt(s2 / sw);
  if (sigma0 < kMinSigmaPx) return false;
  // Parameters: e, A, s, r, w.
  Eigen::Matrix<double, 5, 1> p;
  p << e0, amax, sigma0, 0.5, cell_px;
  const auto cost_of = [&](const Eigen::Matrix<double, 5, 1>& q) {
    double c = 0.0;
    for (size_t k = 0; k < d.size(); ++k) {
      const double u1 = d[k] - q[0], u2 = u1 + q[4], is2 = 1.0 / (2 * q[2] * q[2]);
      const double m = q[1] * (std::exp(-u1 * u1 * is2) - q[3] * std::exp(-u2 * u2 * is2));
      c += (g[k] - m) * (g[k] - m);
    }
    return c;
  };
  double cost = cost_of(p), lambda = 1e-3;
  for (int it = 0; it < 15; ++it) {
    Eigen::Matrix<double, 5, 5> H = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::Zero();
    const double s = p[2], A = p[1], r = p[3], w = p[4];
    for (size_t k = 0; k < d.size(); ++k) {
      const double u1 = d[k] - p[0], u2 = u1 + w;
      const double E1 = std::exp(-u1 * u1 / (2 * s * s)), E2 = std::exp(-u2 * u2 / (2 * s * s));
      const double m = A * (E1 - r * E2);
      Eigen::Matrix<double, 5, 1> J;
      J << A * (E1 * u1 - r * E2 * u2) / (s * s), E1 - r * E2,
          A * (E1 * u1 * u1 - r * E2 * u2 * u2) / (s * s * s), -A * E2, A * r * E2 * u2 / (s * s);
      H += J * J.transpose();
      b += J * (g[k] - m);
    }
    Eigen::Matrix<double, 5, 5> Hd = H;
    Hd.diagonal() *= (1.0 + lambda);
    const Eigen::Matrix<double, 5, 1> step = Hd.ldlt().solve(b);
    if (!step.allFinite()) return false;
    Eigen::Matrix<double, 5, 1> q = p + step;
    q[2] = std::clamp(q[2], 0.3, 5.0);
    q[3] = std::clamp(q[3], -0.2, 1.3);
    q[4] = std::clamp(q[4], 0.5 * cell_px, 2.0 * cell_px);
    const double c = cost_of(q);
    if (c < cost) {
      p = q;
      cost = c;
      lambda *= 0.3;
      if (step.head<1>().norm() < 1e-4) break;
    } else {
      lambda *= 10.0;
    }
  }
  if (!(std::abs(p[0] - e0) < 1.0) || p[1] <= 0.0) return false;
  e_out = p[0];
  return true;
}

// One edge of the marker as a curve v = a + b u + c u^2 in the frame of the chord from
// `origin` along `dir` (u along the chord, v along `normal`, pointing outwards).
struct EdgeFit {
  Vec2 origin, dir, normal;
  double a = 0, b = 0, c = 0;
  Vec2 Point(double u) const { return origin + u * dir + (a + b * u + c * u * u) * normal; }
  Vec2 Tangent(double u) const { return dir + (b + 2 * c * u) * normal; }
  double ParamOf(const Vec2& p) const { return (p - origin).dot(dir); }
};

// Samples the outward dark-to-bright step across the edge p0 -> p1 and fits it.
// Returns false when too few edge samples were found.
bool FitEdge(const cv::Mat& gray, const Vec2& p0, const Vec2& p1, const Vec2& centre,
             const DetectOptions& opt, bool quadratic, EdgeFit& fit) {
  const double len = (p1 - p0).norm();
  if (len < 4.0) return false;
  fit.origin = p0;
  fit.dir = (p1 - p0) / len;
  fit.normal = Vec2(fit.dir.y(), -fit.dir.x());
  if (fit.normal.dot(0.5 * (p0 + p1) - centre) < 0) fit.normal = -fit.normal;
  // The band must stay within the black border (one cell = side/8 for 6x6 markers; side/10
  // for 8-bit families), inwards; outwards the quiet zone is at least one cell too.
  const double cell = len / 10.0;
  const double band = std::max(1.0, std::min(opt.edge_band_px, 1.6 * cell));
  const double step = 0.25;
  const int n_prof = static_cast<int>(std::ceil(band / step));
  const int n_samples = std::clamp(static_cast<int>(len), 6, 80);

  std::vector<double> us, vs, ws;
  us.reserve(n_samples);
  for (int s = 0; s < n_samples; ++s) {
    const double t = opt.edge_trim_fraction +
                     (1.0 - 2.0 * opt.edge_trim_fraction) * (s + 0.5) / n_samples;
    const double u = t * len;
    const Vec2 base = fit.Point(u);
    const Vec2 nrm = Vec2(-fit.Tangent(u).y(), fit.Tangent(u).x()).normalized() *
                     (Vec2(-fit.Tangent(u).y(), fit.Tangent(u).x()).dot(fit.normal) > 0 ? 1 : -1);
    // Mean-shift of the centroid of the positive directional derivative: start at the
    // current estimate, recentre the window twice.
    double offset = 0.0;
    double wsum = 0.0;
    bool ok = true;
    for (int it = 0; it < 3 && ok; ++it) {
      double prev = 0.0;
      double sum = 0.0, sum_w = 0.0;
      for (int k = -n_prof; k <= n_prof + 1; ++k) {
        const double d = offset + (k - 0.5) * step;
        const Vec2 q = base + d * nrm;
        double val = 0.0;
        if (!Sample(gray, q.x(), q.y(), val)) {
          ok = false;
          break;
        }
        if (k > -n_prof) {
          const double g = std::max(0.0, val - prev);  // dark (inside) to bright (outside)
          const double mid = offset + (k - 1.0) * step;
          sum += g * mid;
          sum_w += g;
        }
        prev = val;
      }
      if (!ok || sum_w <= 1e-9) {
        ok = false;
        break;
      }
      offset = sum / sum_w;
      wsum = sum_w;
    }
    if (!ok || std::abs(offset) > band) continue;
    if (opt.edge_blur_model) {
      double e_model = 0.0;
      if (FitBlurredBorder(gray, base, nrm, offset, len / 8.0, e_model)) offset = e_model;
    }
    const Vec2 e = base + offset * nrm;
    us.push_back((e - fit.origin).dot(fit.dir));
    vs.push_back((e - fit.origin).dot(fit.normal));
    ws.push_back(wsum);
  }
  const int n = static_cast<int>(us.size());
  if (n < std::max(4, n_samples / 2)) return false;
  const int n_par = quadratic ? 3 : 2;
  // Weighted least squares, then one reweighting pass that drops gross outliers (an
  // occluding object, a neighbouring marker's edge).
  Eigen::VectorXd w = Eigen::Map<Eigen::VectorXd>(ws.data(), n);
  Eigen::Vector3d par = Eigen::Vector3d::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::MatrixXd A(n, n_par);
    Eigen::VectorXd rhs(n);
    for (int i = 0; i < n; ++i) {
      const double sw = std::sqrt(w[i]);
      A(i, 0) = sw;
      A(i, 1) = sw * us[i];
      if (quadratic) A(i, 2) = sw * us[i] * us[i];
      rhs[i] = sw * vs[i];
    }
    const Eigen::VectorXd x = A.colPivHouseholderQr().solve(rhs);
    par.head(n_par) = x;
    if (pass == 1) break;
    std::vector<double> res(n);
    for (int i = 0; i < n; ++i)
      res[i] = std::abs(vs[i] - (par[0] + par[1] * us[i] + par[2] * us[i] * us[i]));
    std::vector<double> sorted = res;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    const double thr = std::max(0.3, 4.0 * 1.4826 * sorted[n / 2]);
    int kept = 0;
    for (int i = 0; i < n; ++i) {
      if (res[i] > thr) w[i] = 0.0;
      else ++kept;
    }
    if (kept < std::max(4, n_samples / 2)) return false;
  }
  fit.a = par[0];
  fit.b = par[1];
  fit.c = par[2];
  return true;
}

// Intersection of two fitted edge curves, by Newton on their tangent lines.
bool Intersect(const EdgeFit& e1, const EdgeFit& e2, const Vec2& guess, Vec2& out) {
  Vec2 x = guess;
  for (int it = 0; it < 8; ++it) {
    const double u1 = e1.ParamOf(x), u2 = e2.ParamOf(x);
    const Vec2 p1 = e1.Point(u1), t1 = e1.Tangent(u1);
    const Vec2 p2 = e2.Point(u2), t2 = e2.Tangent(u2);
    Eigen::Matrix2d M;
    M << t1.x(), -t2.x(), t1.y(), -t2.y();
    if (std::abs(M.determinant()) < 1e-6) return false;
    const Eigen::Vector2d st = M.inverse() * (p2 - p1);
    const Vec2 next = p1 + st[0] * t1;
    const double move = (next - x).norm();
    x = next;
    if (move < 1e-6) break;
  }
  out = x;
  return std::isfinite(x.x()) && std::isfinite(x.y());
}

bool RefineEdgeLines(const cv::Mat& gray, std::array<Vec2, 4>& corners,
                     const DetectOptions& opt) {
  std::array<Vec2, 4> c = corners;
  const Vec2 centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  // Curvature (lens distortion) matters only over long edges; a parabola over a short edge
  // would only add noise.
  constexpr double kQuadraticMinEdgePx = 60.0;
  for (int iter = 0; iter < 2; ++iter) {
    std::array<EdgeFit, 4> edges;
    for (int i = 0; i < 4; ++i) {
      const Vec2& a = c[i];
      const Vec2& b = c[(i + 1) % 4];
      const bool quadratic = iter > 0 && (b - a).norm() > kQuadraticMinEdgePx;
      if (!FitEdge(gray, a, b, centre, opt, quadratic, edges[i])) return false;
    }
    std::array<Vec2, 4> next;
    for (int i = 0; i < 4; ++i) {
      // Corner i lies on edge i-1 (c[i-1] -> c[i]) and edge i (c[i] -> c[i+1]).
      if (!Intersect(edges[(i + 3) % 4], edges[i], c[i], next[i])) return false;
    }
    c = next;
  }
  for (int i = 0; i < 4; ++i)
    if ((c[i] - corners[i]).norm() > opt.max_refine_shift_px) return false;
  corners = c;
  return true;
}

bool RefineScaledSubPix(const cv::Mat& gray, std::array<Vec2, 4>& corners,
                        const DetectOptions& opt) {
  double side = 0.0;
  for (int i = 0; i < 4; ++i) side += (corners[(i + 1) % 4] - corners[i]).norm() / 4.0;
  const int half = std::clamp(static_cast<int>(side / 8.0), 2, 7);
  std::vector<cv::Point2f> pts(4);
  for (int i = 0; i < 4; ++i)
    pts[i] = cv::Point2f(static_cast<float>(corners[i].x()), static_cast<float>(corners[i].y()));
  cv::cornerSubPix(gray, pts, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
  std::array<Vec2, 4> c;
  for (int i = 0; i < 4; ++i) {
    c[i] = Vec2(pts[i].x, pts[i].y);
    if ((c[i] - corners[i]).norm() > opt.max_refine_shift_px) return false;
  }
  corners = c;
  return true;
}

}  // namespace

bool RefineMarkerCorners(const cv::Mat& gray, std::array<Vec2, 4>& corners_px,
                         const DetectOptions& options) {
  switch (options.refinement) {
    case CornerRefinement::kEdgeLines:
      return RefineEdgeLines(gray, corners_px, options);
    case CornerRefinement::kScaledSubPix:
      return RefineScaledSubPix(gray, corners_px, options);
    case CornerRefinement::kNone:
      return true;
  }
  return false;
}

}  // namespace fusion::calib
