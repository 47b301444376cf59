// Depth rendering, exact per pixel centre. For a pinhole camera (the D435 depth stream is
// rectified) every box is drawn as the polygons of its faces that face the camera: the projection
// of a planar polygon is the polygon of its projected corners, and over a plane 1 / z is affine
// in the pixel coordinates, so a face's pixels are the spans between its edges on each row and
// their depth one multiply-add each (kept in a buffer of 1 / z, nearest wins). The floor and the
// ceiling are closed form per pixel; cylinders and prisms are intersected per pixel within the
// pixel rectangle of their projected bounding box, skipping pixels where something nearer than
// the box was found already. A distorted camera tests every solid per pixel (rays from the ray
// table, rectangles from its tile bounds). Noise, dropout and grazing cut follow per pixel.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "fusion/core/error.hpp"
#include "fusion/sim/sensors.hpp"
#include "sim/scene.hpp"

namespace fusion::sim {

CameraModel D435DepthCamera(int width, int height, double hfov_deg) {
  FUSION_CHECK(width > 0 && height > 0 && hfov_deg > 0 && hfov_deg < 180, "D435DepthCamera: bad size or FOV");
  return CameraModel::FromHorizontalFov(width, height, DegToRad(hfov_deg));
}

DepthNoiseOptions DepthNoiseOptions::Exact() {
  DepthNoiseOptions o;
  o.noise = false;
  o.dropout_rate = 0.0;
  o.max_incidence_deg = 90.0;
  return o;
}

void DepthNoiseOptions::Validate() const {
  if (!(subpixel_rms_px >= 0.0)) throw InputError("depth noise: subpixel_rms_px must be >= 0");
  if (!(baseline_m > 0.0)) throw InputError("depth noise: baseline_m must be positive");
  if (!(min_depth_m >= 0.0)) throw InputError("depth noise: min_depth_m must be >= 0");
  if (!(max_depth_m > min_depth_m) || !std::isfinite(max_depth_m))
    throw InputError("depth noise: max_depth_m must be finite and above min_depth_m");
  if (!(max_incidence_deg > 0.0)) throw InputError("depth noise: max_incidence_deg must be positive");
  if (!(dropout_rate >= 0.0 && dropout_rate <= 1.0)) throw InputError("depth noise: dropout_rate must be in [0, 1]");
}

CameraRays::CameraRays(const CameraModel& camera, int tile_px) : camera_(camera), tile_px_(tile_px) {
  FUSION_CHECK(camera.width > 0 && camera.height > 0, "CameraRays: camera without a size");
  FUSION_CHECK(tile_px >= 1, "CameraRays: tile_px must be >= 1");
  tiles_x_ = (camera.width + tile_px - 1) / tile_px;
  tiles_y_ = (camera.height + tile_px - 1) / tile_px;
  const size_t n = static_cast<size_t>(camera.width) * camera.height;
  rays_.assign(n, Vec3f::Zero());
  valid_.assign(n, 0);
  const float inf = std::numeric_limits<float>::infinity();
  tile_bounds_.assign(static_cast<size_t>(tiles_x_) * tiles_y_, Eigen::Vector4f(inf, inf, -inf, -inf));
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      std::optional<Vec3> ray;
      if (camera.distortion == DistortionModel::kNone) {
        ray = Vec3((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
      } else {
        ray = camera.Ray(Vec2(u, v));
      }
      if (!ray) continue;
      const size_t i = static_cast<size_t>(v) * camera.width + u;
      rays_[i] = ray->cast<float>();
      valid_[i] = 1;
      Eigen::Vector4f& b = tile_bounds_[static_cast<size_t>(v / tile_px) * tiles_x_ + u / tile_px];
      b[0] = std::min(b[0], rays_[i].x());
      b[1] = std::min(b[1], rays_[i].y());
      b[2] = std::max(b[2], rays_[i].x());
      b[3] = std::max(b[3], rays_[i].y());
    }
  }
}

namespace {

constexpr double kNearZ = 1e-6;  // metres: surfaces are clipped to z >= this in the camera frame
constexpr double kMinS = 1e-9;   // ray parameter: a ray does not hit the surface it starts on
constexpr int kBandRows = 16;    // rows rendered together (the unit of parallel work)

// ---- Noise -------------------------------------------------------------------------------------

// The ziggurat method for the standard normal (Marsaglia & Tsang, "The ziggurat method for
// generating random variables", J. Stat. Softw. 5(8), 2000; 128 layers): exact, and in 98.8 % of
// draws one table lookup, one compare and one multiply on 32 random bits.
struct ZigguratTables {
  std::uint32_t kn[128];
  double wn[128], fn[128];
  ZigguratTables() {
    const double m1 = 2147483648.0;
    double dn = 3.442619855899, tn = dn;
    const double vn = 9.91256303526217e-3;
    const double q = vn / std::exp(-0.5 * dn * dn);
    kn[0] = static_cast<std::uint32_t>((dn / q) * m1);
    kn[1] = 0;
    wn[0] = q / m1;
    wn[127] = dn / m1;
    fn[0] = 1.0;
    fn[127] = std::exp(-0.5 * dn * dn);
    for (int i = 126; i >= 1; --i) {
      dn = std::sqrt(-2.0 * std::log(vn / dn + std::exp(-0.5 * dn * dn)));
      kn[i + 1] = static_cast<std::uint32_t>((dn / tn) * m1);
      tn = dn;
      fn[i] = std::exp(-0.5 * dn * dn);
      wn[i] = dn / m1;
    }
  }
};

const ZigguratTables& Ziggurat() {
  static const ZigguratTables tables;  // immutable constants, built once
  return tables;
}

// Uniform in (0, 1), never 0 (its log is taken).
inline double OpenUniform(internal::Rng& gen) { return (static_cast<double>(gen.Next() >> 11) + 0.5) * 0x1.0p-53; }

// A standard normal from the 32 random bits `bits` (more are drawn from gen in the rare slow path).
inline double ZigguratNormal(const ZigguratTables& z, std::uint32_t bits, internal::Rng& gen) {
  constexpr double kR = 3.442620;  // start of the tail
  for (;;) {
    const auto hz = static_cast<std::int32_t>(bits);
    const int iz = static_cast<int>(bits & 127u);
    const std::uint32_t mag = hz < 0 ? 0u - static_cast<std::uint32_t>(hz) : static_cast<std::uint32_t>(hz);
    const double x = hz * z.wn[iz];
    if (mag < z.kn[iz]) return x;
    if (iz == 0) {  // the tail beyond kR (Marsaglia's method)
      double xt, yt;
      do {
        xt = -std::log(OpenUniform(gen)) / kR;
        yt = -std::log(OpenUniform(gen));
      } while (yt + yt < xt * xt);
      return hz > 0 ? kR + xt : -kR - xt;
    }
    if (z.fn[iz] + OpenUniform(gen) * (z.fn[iz - 1] - z.fn[iz]) < std::exp(-0.5 * x * x)) return x;
    bits = static_cast<std::uint32_t>(gen.Next());
  }
}

// ---- Visibility buffers ----------------------------------------------------------------------
//
// Per pixel of a band of rows: w = 1 / z of the nearest surface found so far (0: none; the
// nearest surface has the largest w), and q such that the cosine of the incidence angle is
// |w q| / |ray| with ray = (x, y, 1): for a plane, q is its distance from the camera centre
// (n . ray = w * (n . p0) for unit n), for a curved surface (n . ray) / w at the hit.
struct BandBuffers {
  std::vector<double> w, q;
  std::vector<double> ray2;  // one row: |ray|^2 per column
};

// One planar face of a box in the camera frame, clipped to z >= kNearZ and projected to pixel
// coordinates: a convex polygon, and w = a_u u + a_v v + a_0 over it (1 / z is affine in the
// pixel coordinates of a plane seen by a pinhole camera).
struct FacePolygon {
  struct Edge {
    double u0, v0, v1, du_dv;  // from (u0, v0) to the vertex at v1 >= v0; du_dv = 0 when horizontal
    double u1;                 // the other end's u (used when the edge is horizontal)
  };
  Edge edges[8];
  int n_edges = 0;
  double v_min = 0, v_max = 0;
  double a_u = 0, a_v = 0, a_0 = 0;
  double q = 0;  // distance of the face's plane from the camera centre, metres
};

struct PixelVertex {
  double u, v;
};

// Projects a point of the camera frame with z >= kNearZ to pixel coordinates.
inline PixelVertex Project(const CameraModel& cam, const Vec3& p) {
  return {cam.cx + cam.fx * (p.x() / p.z()), cam.cy + cam.fy * (p.y() / p.z())};
}

// The face of corners P[idx[0..3]] (cyclic order) with unit outward normal n (camera frame).
// Clip points are computed from the edge's lower corner index, so that the two faces sharing an
// edge get bit-identical vertices and edges (no cracks, no gaps: both cover the pixels exactly on
// their common edge). Returns false when nothing of the face is in front of the camera, in the
// image or within max_z.
bool MakeFace(const CameraModel& cam, const Vec3 P[8], const PixelVertex pix[8], const int idx[4], const Vec3& n,
              double max_z, FacePolygon& f) {
  PixelVertex poly[8];
  int m = 0;
  double min_z = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k) {
    const int a = idx[k], b = idx[(k + 1) % 4];
    const bool in_a = P[a].z() >= kNearZ, in_b = P[b].z() >= kNearZ;
    if (in_a) {
      poly[m++] = pix[a];
      min_z = std::min(min_z, P[a].z());
    }
    if (in_a != in_b) {
      const int lo = std::min(a, b), hi = std::max(a, b);
      const double f_lo = (kNearZ - P[lo].z()) / (P[hi].z() - P[lo].z());
      Vec3 c = P[lo] + f_lo * (P[hi] - P[lo]);
      c.z() = kNearZ;
      poly[m++] = Project(cam, c);
      min_z = kNearZ;
    }
  }
  if (m < 3 || min_z > max_z) return false;
  double u_min = poly[0].u, u_max = poly[0].u;
  f.v_min = f.v_max = poly[0].v;
  for (int k = 1; k < m; ++k) {
    u_min = std::min(u_min, poly[k].u);
    u_max = std::max(u_max, poly[k].u);
    f.v_min = std::min(f.v_min, poly[k].v);
    f.v_max = std::max(f.v_max, poly[k].v);
  }
  if (u_max < 0.0 || u_min > cam.width - 1.0 || f.v_max < 0.0 || f.v_min > cam.height - 1.0) return false;
  f.n_edges = 0;
  for (int k = 0; k < m; ++k) {
    PixelVertex a = poly[k], b = poly[(k + 1) % m];
    if (b.v < a.v || (b.v == a.v && b.u < a.u)) std::swap(a, b);  // canonical direction
    FacePolygon::Edge& e = f.edges[f.n_edges++];
    e.u0 = a.u;
    e.v0 = a.v;
    e.v1 = b.v;
    e.u1 = b.u;
    e.du_dv = b.v > a.v ? (b.u - a.u) / (b.v - a.v) : 0.0;
  }
  // The plane n . p = d through a corner (d < 0 seen from outside, > 0 from inside); the ray
  // (x, y, 1) meets it at z = d / (n . ray), so w = (n . ray) / d.
  const double d = n.dot(P[idx[0]]);
  f.q = d;
  f.a_u = n.x() / (cam.fx * d);
  f.a_v = n.y() / (cam.fy * d);
  f.a_0 = (n.z() - n.x() * cam.cx / cam.fx - n.y() * cam.cy / cam.fy) / d;
  return true;
}

// Fills the face into rows [r0, r1) of the band buffers (row r0 at offset 0).
void FillFace(const FacePolygon& f, int width, int r0, int r1, BandBuffers& band) {
  // Clamped as doubles first: clipped vertices can lie far outside the int range.
  const int v_first = static_cast<int>(std::max<double>(r0, std::ceil(f.v_min)));
  const int v_last = static_cast<int>(std::min<double>(r1 - 1, std::floor(f.v_max)));
  for (int v = v_first; v <= v_last; ++v) {
    const double vv = v;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int k = 0; k < f.n_edges; ++k) {
      const FacePolygon::Edge& e = f.edges[k];
      if (vv < e.v0 || vv > e.v1) continue;
      if (e.v1 == e.v0) {
        lo = std::min(lo, std::min(e.u0, e.u1));
        hi = std::max(hi, std::max(e.u0, e.u1));
      } else {
        const double u = e.u0 + (vv - e.v0) * e.du_dv;
        lo = std::min(lo, u);
        hi = std::max(hi, u);
      }
    }
    const double u_lo = std::max(0.0, std::ceil(lo)), u_hi = std::min(width - 1.0, std::floor(hi));
    if (!(u_lo <= u_hi)) continue;
    const int u0 = static_cast<int>(u_lo), u1 = static_cast<int>(u_hi);
    double* __restrict wr = band.w.data() + static_cast<size_t>(v - r0) * width;
    double* __restrict qr = band.q.data() + static_cast<size_t>(v - r0) * width;
    const double base = f.a_v * vv + f.a_0, a_u = f.a_u, q = f.q;
    int u = u0;
#ifdef __SSE2__
    // Two pixels at a time (the same arithmetic as the scalar loop below, bit for bit).
    const __m128d vq = _mm_set1_pd(q), va = _mm_set1_pd(a_u), vb = _mm_set1_pd(base), two = _mm_set1_pd(2.0);
    __m128d vu = _mm_set_pd(u0 + 1.0, u0);
    for (; u + 1 <= u1; u += 2) {
      const __m128d wv = _mm_add_pd(vb, _mm_mul_pd(va, vu));
      const __m128d wo = _mm_loadu_pd(wr + u), qo = _mm_loadu_pd(qr + u);
      const __m128d m = _mm_cmpgt_pd(wv, wo);
      _mm_storeu_pd(wr + u, _mm_or_pd(_mm_and_pd(m, wv), _mm_andnot_pd(m, wo)));
      _mm_storeu_pd(qr + u, _mm_or_pd(_mm_and_pd(m, vq), _mm_andnot_pd(m, qo)));
      vu = _mm_add_pd(vu, two);
    }
#endif
    for (; u <= u1; ++u) {
      const double wv = base + a_u * u;
      const bool nearer = wv > wr[u];
      wr[u] = nearer ? wv : wr[u];
      qr[u] = nearer ? q : qr[u];
    }
  }
}

// The faces of a box that can be seen from the camera (all six from inside it).
void BoxFaces(const internal::Solid& b, const Mat3& R_cam_world, const Vec3& o, const CameraModel& cam, double max_z,
              std::vector<FacePolygon>& faces) {
  // Corner k: bit 0 local x (-hx, +hx), bit 1 local y, bit 2 z (z0, z1).
  Vec3 P[8];
  double z_max = -std::numeric_limits<double>::infinity(), z_min = -z_max;
  for (int k = 0; k < 8; ++k) {
    const double lx = (k & 1) ? b.hx : -b.hx, ly = (k & 2) ? b.hy : -b.hy;
    const Vec3 p_world(b.cx + b.c * lx - b.s * ly, b.cy + b.s * lx + b.c * ly, (k & 4) ? b.z1 : b.z0);
    P[k] = R_cam_world * (p_world - o);
    z_max = std::max(z_max, P[k].z());
    z_min = std::min(z_min, P[k].z());
  }
  if (z_max < kNearZ || z_min > max_z) return;
  PixelVertex pix[8];
  for (int k = 0; k < 8; ++k)
    if (P[k].z() >= kNearZ) pix[k] = Project(cam, P[k]);
  // The camera in the box frame decides which faces it can see.
  const double px = o.x() - b.cx, py = o.y() - b.cy;
  const double lx = b.c * px + b.s * py, ly = -b.s * px + b.c * py;
  const bool out[6] = {lx < -b.hx, lx > b.hx, ly < -b.hy, ly > b.hy, o.z() < b.z0, o.z() > b.z1};
  const bool inside = !(out[0] || out[1] || out[2] || out[3] || out[4] || out[5]);
  static constexpr int kIdx[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  const Vec3 n_world[6] = {Vec3(-b.c, -b.s, 0), Vec3(b.c, b.s, 0), Vec3(b.s, -b.c, 0),
                           Vec3(-b.s, b.c, 0), Vec3(0, 0, -1),     Vec3(0, 0, 1)};
  for (int k = 0; k < 6; ++k) {
    if (!inside && !out[k]) continue;
    FacePolygon f;
    if (MakeFace(cam, P, pix, kIdx[k], R_cam_world * n_world[k], max_z, f)) faces.push_back(f);
  }
}

// A solid tested per pixel (cylinders, prisms): pixel rectangle and distance bound.
struct PixelRect {
  int solid;
  int u0, u1, v0, v1;  // inclusive
  double min_range;    // metres from the camera centre to the solid's bounding box
};

// Bounds of a solid's bounding box clipped to z >= kNearZ in the camera frame, in normalised
// image coordinates (x/z, y/z); false when it is entirely behind the camera or beyond max_z.
bool ProjectedBounds(const internal::Aabb& box, const Mat3& R_cam_world, const Vec3& o_world, double max_z,
                     Eigen::Vector4d& bounds) {
  std::array<Vec3, 8> p;
  for (int k = 0; k < 8; ++k) p[k] = R_cam_world * (box.Corner(k) - o_world);
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x, min_z = min_x;
  bool any = false;
  auto add = [&](const Vec3& q) {
    const double x = q.x() / q.z(), y = q.y() / q.z();
    min_x = std::min(min_x, x);
    max_x = std::max(max_x, x);
    min_y = std::min(min_y, y);
    max_y = std::max(max_y, y);
    min_z = std::min(min_z, q.z());
    any = true;
  };
  for (int k = 0; k < 8; ++k)
    if (p[k].z() >= kNearZ) add(p[k]);
  // The 12 edges: corners differing in one bit.
  for (int a = 0; a < 8; ++a) {
    for (int bit = 1; bit < 8; bit <<= 1) {
      const int b = a | bit;
      if (b == a) continue;
      const double za = p[a].z() - kNearZ, zb = p[b].z() - kNearZ;
      if ((za < 0) == (zb < 0)) continue;
      const double f = za / (za - zb);
      Vec3 q = p[a] + f * (p[b] - p[a]);
      q.z() = kNearZ;
      add(q);
    }
  }
  if (!any || min_z > max_z) return false;
  constexpr double kBig = 1e30;
  bounds = Eigen::Vector4d(std::max(min_x, -kBig), std::max(min_y, -kBig), std::min(max_x, kBig), std::min(max_y, kBig));
  return true;
}

// Per-pixel exact intersection of a solid over its rectangle, rows [r0, r1) of the band.
// `ray_of(u, v)` gives the pixel's ray (x, y, 1) in the camera frame (nullopt: no ray).
template <typename RayOf>
void FillSolid(const internal::Solid& solid, const PixelRect& rect, const Mat3& R_world_cam, const Vec3& o, int width,
               int r0, int r1, const RayOf& ray_of, BandBuffers& band) {
  const int v0 = std::max(r0, rect.v0), v1 = std::min(r1 - 1, rect.v1);
  const double min_range2 = rect.min_range * rect.min_range;
  for (int v = v0; v <= v1; ++v) {
    double* wr = band.w.data() + static_cast<size_t>(v - r0) * width;
    double* qr = band.q.data() + static_cast<size_t>(v - r0) * width;
    for (int u = rect.u0; u <= rect.u1; ++u) {
      Vec3 ray;
      if (!ray_of(u, v, ray)) continue;
      double s = wr[u] > 0.0 ? 1.0 / wr[u] : std::numeric_limits<double>::infinity();
      if (min_range2 > s * s * ray.squaredNorm()) continue;  // cannot be nearer than what is there
      const Vec3 d = R_world_cam * ray;
      Vec3 n;
      if (!internal::Intersect(solid, o, d, kMinS, s, n)) continue;
      wr[u] = 1.0 / s;
      qr[u] = n.dot(d) * s;
    }
  }
}

// The same for a vertical cylinder, inlined (the bulk of the per-pixel work: pillars, people).
template <typename RayOf>
void FillCylinder(const internal::Solid& c, const PixelRect& rect, const Mat3& R_world_cam, const Vec3& o,
                  const CameraModel& cam, bool pinhole, int r0, int r1, const RayOf& ray_of, BandBuffers& band) {
  const int width = cam.width;
  const int v0 = std::max(r0, rect.v0), v1 = std::min(r1 - 1, rect.v1);
  const double min_range2 = rect.min_range * rect.min_range;
  const double px = o.x() - c.cx, py = o.y() - c.cy, r2 = c.r * c.r;
  const double cc = px * px + py * py - r2;
  // Caps are seen only from above the top or below the bottom.
  const bool top = o.z() > c.z1, bottom = o.z() < c.z0;
  for (int v = v0; v <= v1; ++v) {
    double* wr = band.w.data() + static_cast<size_t>(v - r0) * width;
    double* qr = band.q.data() + static_cast<size_t>(v - r0) * width;
    // Pinhole: the world direction of the ray (x, y, 1) is affine in u along the row.
    Vec3 d_row = Vec3::Zero(), d_col = Vec3::Zero();
    if (pinhole) {
      d_col = R_world_cam.col(0) / cam.fx;
      d_row = R_world_cam * Vec3(-cam.cx / cam.fx, (v - cam.cy) / cam.fy, 1.0);
    }
    for (int u = rect.u0; u <= rect.u1; ++u) {
      Vec3 d;
      if (pinhole) {
        d = d_row + static_cast<double>(u) * d_col;
        // Misses of the infinite cylinder first: nothing else is needed for them.
        const double a = d.x() * d.x() + d.y() * d.y(), bh = px * d.x() + py * d.y();
        if (bh * bh - a * cc < 0.0 && !(top || bottom)) continue;
      } else {
        Vec3 ray;
        if (!ray_of(u, v, ray)) continue;
        d = R_world_cam * ray;
      }
      double s = wr[u] > 0.0 ? 1.0 / wr[u] : std::numeric_limits<double>::infinity();
      if (min_range2 > s * s * d.squaredNorm()) continue;  // cannot be nearer than what is there
      bool hit = false;
      double n_dot_d = 0.0;
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 0.0) {
        const double bh = px * d.x() + py * d.y();
        const double disc = bh * bh - a * cc;
        if (disc >= 0.0) {
          const double sq = std::sqrt(disc);
          const double q = bh >= 0 ? -(bh + sq) : -(bh - sq);  // numerically stable roots
          double s0 = q / a, s1 = q != 0.0 ? cc / q : s0;
          if (s0 > s1) std::swap(s0, s1);
          for (const double sr : {s0, s1}) {
            if (sr <= kMinS || sr >= s) continue;
            const double z = o.z() + sr * d.z();
            if (z < c.z0 || z > c.z1) continue;
            n_dot_d = ((px + sr * d.x()) * d.x() + (py + sr * d.y()) * d.y()) / c.r;
            s = sr;
            hit = true;
            break;
          }
        }
      }
      if ((top || bottom) && d.z() != 0.0) {
        const double sc = ((top ? c.z1 : c.z0) - o.z()) / d.z();
        if (sc > kMinS && sc < s) {
          const double hx = px + sc * d.x(), hy = py + sc * d.y();
          if (hx * hx + hy * hy <= r2) {
            s = sc;
            n_dot_d = d.z();
            hit = true;
          }
        }
      }
      if (!hit) continue;
      wr[u] = 1.0 / s;
      qr[u] = n_dot_d * s;
    }
  }
}

}  // namespace

DepthImage RenderDepth(const World& world, TimeNs t, const CameraRays& rays, const Isometry3& T_world_cam,
                       double depth_scale, const DepthNoiseOptions& noise, std::mt19937_64& rng) {
  noise.Validate();
  if (!(depth_scale > 0.0) || !std::isfinite(depth_scale)) throw InputError("RenderDepth: depth_scale must be positive");
  const CameraModel& cam = rays.camera();
  const int W = cam.width, H = cam.height;
  DepthImage image;
  image.width = W;
  image.height = H;
  image.depth_scale = depth_scale;
  image.data.assign(static_cast<size_t>(W) * H, 0);

  const internal::Scene scene = internal::BuildScene(world, t);
  const Mat3 R_world_cam = T_world_cam.linear();
  const Mat3 R_cam_world = R_world_cam.transpose();
  const Vec3 o = T_world_cam.translation();
  const double max_z = noise.max_depth_m;
  // A pinhole camera's rays are affine in the pixel coordinates: its boxes are drawn as exact
  // polygons (1 / z is affine over a plane). A distorted camera's boxes are tested per pixel.
  const bool pinhole = cam.distortion == DistortionModel::kNone;
  const double inv_fx = 1.0 / cam.fx, inv_fy = 1.0 / cam.fy;
  auto ray_of = [&](int u, int v, Vec3& ray) {
    if (pinhole) {
      ray = Vec3((u - cam.cx) * inv_fx, (v - cam.cy) * inv_fy, 1.0);
      return true;
    }
    if (!rays.valid(u, v)) return false;
    ray = rays.ray(u, v).cast<double>();
    return true;
  };

  // ---- Per frame: the polygons of the boxes, the rectangles of the other solids ----
  std::vector<FacePolygon> faces;
  std::vector<PixelRect> rects;
  for (size_t i = 0; i < scene.solids.size(); ++i) {
    const internal::Solid& solid = scene.solids[i];
    if (pinhole && solid.kind == internal::Solid::kBox) {
      BoxFaces(solid, R_cam_world, o, cam, max_z, faces);
      continue;
    }
    Eigen::Vector4d b;
    if (!ProjectedBounds(solid.aabb, R_cam_world, o, max_z, b)) continue;
    PixelRect r{static_cast<int>(i), 0, W - 1, 0, H - 1, solid.aabb.Distance(o)};
    if (pinhole) {
      // Conservative pixel bounds of the normalised-coordinate bounds.
      const double u_lo = cam.cx + cam.fx * b[0], u_hi = cam.cx + cam.fx * b[2];
      const double v_lo = cam.cy + cam.fy * b[1], v_hi = cam.cy + cam.fy * b[3];
      if (u_hi < 0.0 || v_hi < 0.0 || u_lo > W - 1.0 || v_lo > H - 1.0) continue;
      r.u0 = static_cast<int>(std::max(0.0, std::floor(u_lo)));
      r.u1 = static_cast<int>(std::min(W - 1.0, std::ceil(u_hi)));
      r.v0 = static_cast<int>(std::max(0.0, std::floor(v_lo)));
      r.v1 = static_cast<int>(std::min(H - 1.0, std::ceil(v_hi)));
    } else {
      // The tiles whose ray bounds overlap (undistortion is not affine).
      int tu0 = rays.tiles_x(), tu1 = -1, tv0 = rays.tiles_y(), tv1 = -1;
      for (int ty = 0; ty < rays.tiles_y(); ++ty)
        for (int tx = 0; tx < rays.tiles_x(); ++tx) {
          const Eigen::Vector4f& tb = rays.tile_bounds(tx, ty);
          if (b[2] < tb[0] || b[0] > tb[2] || b[3] < tb[1] || b[1] > tb[3]) continue;
          tu0 = std::min(tu0, tx);
          tu1 = std::max(tu1, tx);
          tv0 = std::min(tv0, ty);
          tv1 = std::max(tv1, ty);
        }
      if (tu1 < 0) continue;
      r.u0 = tu0 * rays.tile_px();
      r.u1 = std::min(W - 1, (tu1 + 1) * rays.tile_px() - 1);
      r.v0 = tv0 * rays.tile_px();
      r.v1 = std::min(H - 1, (tv1 + 1) * rays.tile_px() - 1);
    }
    rects.push_back(r);
  }

  // ---- Per pixel: noise and invalid pixels ----
  const std::uint64_t frame_seed = rng();
  const double sigma_per_z2 = noise.noise ? noise.subpixel_rms_px / (cam.fx * noise.baseline_m) : 0.0;
  const double cos_max_incidence = noise.max_incidence_deg >= 90.0 ? -1.0 : std::cos(DegToRad(noise.max_incidence_deg));
  const double cos2_max = cos_max_incidence > 0.0 ? cos_max_incidence * cos_max_incidence : 0.0;
  const bool dropout = noise.dropout_rate > 0.0;
  // The top 32 bits of a draw below this: probability dropout_rate.
  const double dropout_threshold = noise.dropout_rate * 0x1.0p32;
  const bool draws = dropout || sigma_per_z2 > 0.0;
  const double inv_scale = 1.0 / depth_scale;
  const ZigguratTables& zig = Ziggurat();
  // World z of the ray (x, y, 1): the floor and ceiling need only this row of R_world_cam.
  const Vec3 Rz = R_world_cam.row(2).transpose();
  const bool floor = scene.floor && o.z() > 0.0;
  const bool ceiling = scene.has_ceiling && o.z() < scene.ceiling_z;

  std::vector<double> x2(static_cast<size_t>(W));  // (x / z)^2 of the pinhole's columns
  for (int u = 0; u < W; ++u) x2[static_cast<size_t>(u)] = ((u - cam.cx) * inv_fx) * ((u - cam.cx) * inv_fx);

  auto render_band = [&](int band_index, BandBuffers& band) {
    const int r0 = band_index * kBandRows, r1 = std::min(H, r0 + kBandRows);
    const size_t n = static_cast<size_t>(r1 - r0) * W;
    band.w.assign(n, 0.0);
    band.q.assign(n, 0.0);
    band.ray2.resize(static_cast<size_t>(W));
    // The floor (w = -dz / h) and the ceiling (w = dz / (ceiling - h)), dz = world z of the ray.
    if ((floor || ceiling) && pinhole) {
      // dz is affine in u along a row: one multiply-add per pixel.
      const double dz_u = Rz.x() * inv_fx;
      const double inv_h = floor ? 1.0 / o.z() : 0.0;
      const double inv_c = ceiling ? 1.0 / (scene.ceiling_z - o.z()) : 0.0;
      const double q_floor = o.z(), q_ceiling = scene.ceiling_z - o.z();
      for (int v = r0; v < r1; ++v) {
        double* __restrict wr = band.w.data() + static_cast<size_t>(v - r0) * W;
        double* __restrict qr = band.q.data() + static_cast<size_t>(v - r0) * W;
        const double dz_0 = Rz.y() * ((v - cam.cy) * inv_fy) + Rz.z() - Rz.x() * (cam.cx * inv_fx);
        int u = 0;
#ifdef __SSE2__
        const __m128d vdz0 = _mm_set1_pd(dz_0), vdzu = _mm_set1_pd(dz_u), two = _mm_set1_pd(2.0);
        const __m128d vih = _mm_set1_pd(inv_h), vic = _mm_set1_pd(inv_c), zero = _mm_setzero_pd();
        const __m128d vqf = _mm_set1_pd(q_floor), vqc = _mm_set1_pd(q_ceiling);
        __m128d vu = _mm_set_pd(1.0, 0.0);
        for (; u + 1 < W; u += 2) {
          const __m128d dz = _mm_add_pd(vdz0, _mm_mul_pd(vdzu, vu));
          const __m128d down = _mm_cmplt_pd(dz, zero);
          const __m128d w_down = _mm_mul_pd(_mm_sub_pd(zero, dz), vih), w_up = _mm_mul_pd(dz, vic);
          _mm_storeu_pd(wr + u, _mm_or_pd(_mm_and_pd(down, w_down), _mm_andnot_pd(down, w_up)));
          _mm_storeu_pd(qr + u, _mm_or_pd(_mm_and_pd(down, vqf), _mm_andnot_pd(down, vqc)));
          vu = _mm_add_pd(vu, two);
        }
#endif
        for (; u < W; ++u) {
          const double dz = dz_0 + dz_u * u;
          const bool down = dz < 0.0;
          const double w = down ? (0.0 - dz) * inv_h : dz * inv_c;  // 0 where there is no such plane
          wr[u] = w;
          qr[u] = down ? q_floor : q_ceiling;
        }
      }
    } else if (floor || ceiling) {
      for (int v = r0; v < r1; ++v) {
        double* wr = band.w.data() + static_cast<size_t>(v - r0) * W;
        double* qr = band.q.data() + static_cast<size_t>(v - r0) * W;
        for (int u = 0; u < W; ++u) {
          Vec3 ray;
          if (!ray_of(u, v, ray)) continue;
          const double dz = Rz.dot(ray);
          if (floor && dz < 0.0) {
            wr[u] = -dz / o.z();
            qr[u] = o.z();
          } else if (ceiling && dz > 0.0) {
            wr[u] = dz / (scene.ceiling_z - o.z());
            qr[u] = scene.ceiling_z - o.z();
          }
        }
      }
    }
    for (const FacePolygon& f : faces)
      if (f.v_max >= r0 && f.v_min <= r1 - 1) FillFace(f, W, r0, r1, band);
    for (const PixelRect& r : rects)
      if (r.v1 >= r0 && r.v0 <= r1 - 1) {
        const internal::Solid& solid = scene.solids[static_cast<size_t>(r.solid)];
        if (solid.kind == internal::Solid::kCylinder) {
          FillCylinder(solid, r, R_world_cam, o, cam, pinhole, r0, r1, ray_of, band);
        } else {
          FillSolid(solid, r, R_world_cam, o, W, r0, r1, ray_of, band);
        }
      }

    // Valid z per pixel (0: none, out of range or grazing) in place of w, two at a time.
    for (int v = r0; v < r1; ++v) {
      double* __restrict wr = band.w.data() + static_cast<size_t>(v - r0) * W;
      const double* __restrict qr = band.q.data() + static_cast<size_t>(v - r0) * W;
      double* __restrict r2 = band.ray2.data();  // |ray|^2 per column
      if (pinhole) {
        const double y = (v - cam.cy) * inv_fy, y2_1 = y * y + 1.0;
        for (int u = 0; u < W; ++u) r2[u] = x2[static_cast<size_t>(u)] + y2_1;
      } else {
        for (int u = 0; u < W; ++u) r2[u] = rays.valid(u, v) ? rays.ray(u, v).cast<double>().squaredNorm() : 1.0;
      }
      int u = 0;
#ifdef __SSE2__
      const __m128d one = _mm_set1_pd(1.0), zero = _mm_setzero_pd();
      const __m128d zmin = _mm_set1_pd(noise.min_depth_m), zmax = _mm_set1_pd(noise.max_depth_m);
      const __m128d vcos2 = _mm_set1_pd(cos2_max);
      for (; u + 1 < W; u += 2) {
        const __m128d w = _mm_loadu_pd(wr + u);
        const __m128d z = _mm_div_pd(one, w);
        const __m128d c = _mm_mul_pd(w, _mm_loadu_pd(qr + u));
        __m128d ok = _mm_and_pd(_mm_cmpgt_pd(w, zero), _mm_and_pd(_mm_cmpge_pd(z, zmin), _mm_cmple_pd(z, zmax)));
        ok = _mm_and_pd(ok, _mm_cmpge_pd(_mm_mul_pd(c, c), _mm_mul_pd(vcos2, _mm_loadu_pd(r2 + u))));
        _mm_storeu_pd(wr + u, _mm_and_pd(ok, z));
      }
#endif
      for (; u < W; ++u) {
        const double w = wr[u];
        const double z = 1.0 / w;
        const double c = w * qr[u];  // cosine of the incidence times |ray|
        const bool ok = w > 0.0 && z >= noise.min_depth_m && z <= noise.max_depth_m && c * c >= cos2_max * r2[u];
        wr[u] = ok ? z : 0.0;
      }
    }
    // Dropout, noise and quantisation, with a generator per image row.
    for (int v = r0; v < r1; ++v) {
      std::uint16_t* out = image.data.data() + static_cast<size_t>(v) * W;
      const double* zr = band.w.data() + static_cast<size_t>(v - r0) * W;
      if (!draws) {
        for (int u = 0; u < W; ++u) {
          const double qz = zr[u] * inv_scale + 0.5;  // round half up (z > 0 here)
          out[u] = qz >= 1.0 && qz < 65536.0 ? static_cast<std::uint16_t>(qz) : 0;
        }
        continue;
      }
      internal::Rng gen(frame_seed + 0xD1B54A32D192ED03ULL * static_cast<std::uint64_t>(v + 1));
      for (int u = 0; u < W; ++u) {
        double z = zr[u];
        if (z == 0.0) continue;
        const std::uint64_t bits = gen.Next();
        if (dropout && static_cast<double>(bits >> 32) < dropout_threshold) continue;
        if (sigma_per_z2 > 0.0) z += sigma_per_z2 * z * z * ZigguratNormal(zig, static_cast<std::uint32_t>(bits), gen);
        const double qz = z * inv_scale + 0.5;
        if (qz >= 1.0 && qz < 65536.0) out[u] = static_cast<std::uint16_t>(qz);
      }
    }
  };
  const int n_bands = (H + kBandRows - 1) / kBandRows;
  tbb::parallel_for(tbb::blocked_range<int>(0, n_bands, 1), [&](const tbb::blocked_range<int>& range) {
    BandBuffers band;
    for (int b = range.begin(); b != range.end(); ++b) render_band(b, band);
  });
  return image;
}

DepthImage RenderDepth(const World& world, TimeNs t, const CameraModel& camera, const Isometry3& T_world_cam,
                       double depth_scale, const DepthNoiseOptions& noise, std::mt19937_64& rng) {
  return RenderDepth(world, t, CameraRays(camera), T_world_cam, depth_scale, noise, rng);
}

}  // namespace fusion::sim
