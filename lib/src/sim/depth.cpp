// Depth rendering, exact per pixel centre. For a pinhole camera (the D435 depth stream is
// rectified) every box, and every prism seen from between its caps, is drawn as the polygons of
// its faces that face the camera: the projection of a planar polygon is the polygon of its
// projected corners, and over a plane 1 / z is affine in the pixel coordinates, so a face's pixels
// are the spans between its edges on each row and their depth one multiply-add each (kept in a
// buffer of 1 / z, nearest wins). The floor and the ceiling are closed form per pixel; cylinders
// are intersected per pixel over the span of each row whose rays meet the infinite cylinder,
// other prisms per pixel within the pixel rectangle of their projected bounding box. A distorted
// camera tests every solid per pixel (rays from the ray table, rectangles from its tile bounds).
// Noise, dropout and grazing cut follow per row, from counter-based draws (see Noise below).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>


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
constexpr int kBandRows = 8;     // rows rendered together (the unit of parallel work)

// ---- Noise -------------------------------------------------------------------------------------
//
// The draws are counter-based: pixel i of a frame (i = v * width + u) takes its random bits from
// a hash of i keyed by the frame's seed, so a pixel's draws are independent of the other pixels,
// of the order pixels are visited in and of the thread count, and a row's draws are computed
// many at a time (no generator state is carried from pixel to pixel).
//
// The standard normal is the inverse CDF of 31 uniform bits plus a sign bit: p = (m + 1/2) / 2^32
// in (0, 1/2] and |x| = -Phi^-1(p), which as a function of t = sqrt(-log2 p) in [1, sqrt(33)] is
// smooth enough for one polynomial of degree 8 (Chebyshev interpolant, max error 1.1e-4 sigma);
// log2 p is the float's exponent plus a degree-5 polynomial of its mantissa (error 1.7e-5).
// No tables (they would be gathers) and no branches: the tails reach 6.4 sigma (p = 2^-33) and
// the sign bit makes the distribution exactly symmetric (mean 0).

// log2(m) for m in [1, 2), in s = 2 m - 3 (Chebyshev interpolant at 6 nodes, error 1.7e-5).
constexpr float kLog2Poly[] = {0.584950745f, 0.480901718f, -0.079939425f, 0.017750686f, -0.00499851303f, 0.00134390488f};
// -Phi^-1(2^(-t^2)) for t in [1, sqrt(33)], in s = (2 t - 1 - sqrt(33)) / (sqrt(33) - 1)
// (Chebyshev interpolant at 9 nodes, error 1.1e-4).
constexpr float kHalfNormalPoly[] = {3.36898589f,    3.05649972f,    -0.134942323f, 0.0782263726f, -0.0446041599f,
                                     0.00962448958f, -0.00502689974f, 0.0245629065f, -0.0153914448f};
constexpr float kSqrt33 = 5.74456264653803f;

template <size_t N>
inline float Horner(const float (&c)[N], float s) {
  float r = c[N - 1];
  for (size_t j = N - 1; j-- > 0;) r = r * s + c[j];
  return r;
}

// Wellons' "lowbias32" integer hash: a bijection of 32 bits with near-ideal avalanche.
inline std::uint32_t Mix32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

// The keys of one frame's draws, from one 64-bit value of the caller's generator.
struct NoiseKeys {
  std::uint32_t k0 = 0, k1 = 0;
  std::uint32_t dropout_below = 0;  // a pixel drops out when its first 32 random bits are below this
  bool dropout = false;
};

// ---- Row kernels ----------------------------------------------------------------------------
//
// Written for the auto-vectoriser (restrict pointers, selects instead of branches; depth.cpp is
// compiled with -fno-trapping-math so that GCC may if-convert them) and cloned for AVX-512 /
// AVX2 / baseline x86-64, picked at load time; -ffp-contract=off keeps every clone bit-identical
// (no FMA contraction).
// Not under ThreadSanitizer / AddressSanitizer: the load-time resolvers of GCC's clones run
// before the sanitizer runtime is set up, and crash (instrumented code in the resolver).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
#define FUSION_SIM_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define FUSION_SIM_CLONES
#endif

// The floor (w = -dz / h) and the ceiling (w = dz / (ceiling - h)) of one pinhole row: the world
// z of the ray (x, y, 1) is dz = dz_0 + dz_u u. inv_h / inv_c are 0 where there is no such plane.
FUSION_SIM_CLONES
void PlanesRow(double dz_0, double dz_u, double inv_h, double inv_c, double q_floor, double q_ceiling, int n,
               double* __restrict w, double* __restrict q) {
  for (int u = 0; u < n; ++u) {
    const double dz = dz_0 + dz_u * static_cast<double>(u);
    const bool down = dz < 0.0;
    w[u] = down ? (0.0 - dz) * inv_h : dz * inv_c;
    q[u] = down ? q_floor : q_ceiling;
  }
}

// Pixels u0 .. u1 of one row of a face: w = base + a_u u where nearer than what is there.
FUSION_SIM_CLONES
void FaceSpan(double base, double a_u, double q_face, int u0, int u1, double* __restrict w, double* __restrict q) {
  for (int u = u0; u <= u1; ++u) {
    const double wv = base + a_u * static_cast<double>(u);
    const bool nearer = wv > w[u];
    w[u] = nearer ? wv : w[u];
    q[u] = nearer ? q_face : q[u];
  }
}

struct QuantiseConstants {
  double min_z, max_z;     // metres
  double cos2_max;         // squared cosine of the largest incidence kept (0: none cut)
  double sigma_per_z2;     // noise sigma / z^2, 1 / metres
  double inv_scale;        // depth units per metre
};

// One row: z = 1 / w where valid (in range, not grazing: cos = |w q| / |ray|, |ray|^2 = x2[u] +
// y2_1), plus sigma(z) times the standard normal g[u] (NaN: dropped out), rounded to depth units.
FUSION_SIM_CLONES
void QuantiseRow(const QuantiseConstants& k, const double* __restrict w, const double* __restrict q,
                 const double* __restrict x2, double y2_1, const float* __restrict g, int n,
                 std::uint16_t* __restrict out) {
  const double min_z = k.min_z, max_z = k.max_z, cos2 = k.cos2_max, s = k.sigma_per_z2, inv_scale = k.inv_scale;
  for (int u = 0; u < n; ++u) {
    const double wv = w[u];
    const double z = 1.0 / wv;
    const double c = wv * q[u];
    const bool ok = (wv > 0.0) & (z >= min_z) & (z <= max_z) & (c * c >= cos2 * (x2[u] + y2_1));
    const double zn = z + s * z * z * static_cast<double>(g[u]);
    const double qz = zn * inv_scale + 0.5;  // round half up (z > 0 here)
    const bool keep = ok & (qz >= 1.0) & (qz < 65536.0);
    out[u] = static_cast<std::uint16_t>(static_cast<std::int32_t>(keep ? qz : 0.0));
  }
}

// The standard normal of pixels first .. first + n - 1 into g[0 .. n), NaN where the pixel drops
// out. Pixel i's first 32 random bits y = Mix32(i + k0) ^ k1 decide its dropout; the normal is
// drawn from Mix32(y), which is as unrelated to y < dropout_below as to any other property of y.
FUSION_SIM_CLONES
void NormalRow(const NoiseKeys& keys, std::uint32_t first, int n, float* __restrict g) {
  const std::uint32_t k0 = keys.k0, k1 = keys.k1, below = keys.dropout_below;
  const bool dropout = keys.dropout;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float t_scale = 2.0f / (kSqrt33 - 1.0f), t_offset = (1.0f + kSqrt33) / (kSqrt33 - 1.0f);
  for (int u = 0; u < n; ++u) {
    const std::uint32_t y = Mix32(first + static_cast<std::uint32_t>(u) + k0) ^ k1;
    const std::uint32_t h = Mix32(y);
    const float p = static_cast<float>(static_cast<std::int32_t>(h & 0x7fffffffU)) * 0x1p-32f + 0x1p-33f;
    const std::uint32_t bits = __builtin_bit_cast(std::uint32_t, p);
    const float e = static_cast<float>(static_cast<std::int32_t>(bits >> 23) - 127);  // floor(log2 p)
    const float m = __builtin_bit_cast(float, (bits & 0x007fffffU) | 0x3f800000U);      // p / 2^e in [1, 2)
    const float minus_log2_p = 0.0f - (e + Horner(kLog2Poly, 2.0f * m - 3.0f));        // in [1, 33]
    const float t = std::sqrt(minus_log2_p);
    const float mag = std::max(Horner(kHalfNormalPoly, t * t_scale - t_offset), 0.0f);
    const float x = __builtin_bit_cast(float, __builtin_bit_cast(std::uint32_t, mag) | (h & 0x80000000U));
    g[u] = dropout && y < below ? nan : x;
  }
}

// ---- Visibility buffers ----------------------------------------------------------------------
//
// Per pixel of a band of rows: w = 1 / z of the nearest surface found so far (0: none; the
// nearest surface has the largest w), and q such that the cosine of the incidence angle is
// |w q| / |ray| with ray = (x, y, 1): for a plane, q is its distance from the camera centre
// (n . ray = w * (n . p0) for unit n), for a curved surface (n . ray) / w at the hit.
struct BandBuffers {
  // w and q of the band's pixels, left uninitialised when allocated (for a pinhole camera with a
  // floor or ceiling every pixel is written before it is read: clearing 16 bytes per pixel first
  // was a quarter of a frame's instructions).
  std::unique_ptr<double[]> w, q;
  size_t capacity = 0;
  void Reserve(size_t n) {
    if (n <= capacity) return;
    w.reset(new double[n]);
    q.reset(new double[n]);
    capacity = n;
  }
  std::vector<double> ray2;  // one row: |ray|^2 per column (distorted cameras)
  std::vector<float> normal;  // one row: the pixels' standard normal draws (NaN: dropped out)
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
    const size_t row = static_cast<size_t>(v - r0) * width;
    FaceSpan(f.a_v * vv + f.a_0, f.a_u, f.q, u0, u1, band.w.get() + row, band.q.get() + row);
  }
}

// Corners of a face or a solid in the camera frame (P) and, those in front of the near plane, in
// pixels (pix); false when they all lie behind the near plane or beyond max_z.
bool CornersInView(const Vec3* corners_world, int n, const Mat3& R_cam_world, const Vec3& o, const CameraModel& cam,
                   double max_z, Vec3* P, PixelVertex* pix) {
  double z_max = -std::numeric_limits<double>::infinity(), z_min = -z_max;
  for (int k = 0; k < n; ++k) {
    P[k] = R_cam_world * (corners_world[k] - o);
    z_max = std::max(z_max, P[k].z());
    z_min = std::min(z_min, P[k].z());
  }
  if (z_max < kNearZ || z_min > max_z) return false;
  for (int k = 0; k < n; ++k)
    if (P[k].z() >= kNearZ) pix[k] = Project(cam, P[k]);
  return true;
}

// The faces of a box that can be seen from the camera (all six from inside it).
void BoxFaces(const internal::Solid& b, const Mat3& R_cam_world, const Vec3& o, const CameraModel& cam, double max_z,
              std::vector<FacePolygon>& faces) {
  // Corner k: bit 0 local x (-hx, +hx), bit 1 local y, bit 2 z (z0, z1).
  Vec3 corners[8];
  for (int k = 0; k < 8; ++k) {
    const double lx = (k & 1) ? b.hx : -b.hx, ly = (k & 2) ? b.hy : -b.hy;
    corners[k] = Vec3(b.cx + b.c * lx - b.s * ly, b.cy + b.s * lx + b.c * ly, (k & 4) ? b.z1 : b.z0);
  }
  Vec3 P[8];
  PixelVertex pix[8];
  if (!CornersInView(corners, 8, R_cam_world, o, cam, max_z, P, pix)) return;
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

// The side faces of a prism that face the camera, when its caps cannot be seen (the camera is
// between its bottom and top): each side is a vertical planar quad, drawn like a box's face.
// Side i, from vertex a = polygon[i] to b = polygon[i + 1], has corners 0: (a, z0), 1: (b, z0),
// 2: (b, z1), 3: (a, z1); a vertical edge shared by two sides has the same lower corner index in
// both (0 = a of side i, 1 = b of side i - 1), so both get bit-identical clip points.
void PrismSideFaces(const internal::Solid& p, const Mat3& R_cam_world, const Vec3& o, const CameraModel& cam,
                    double max_z, std::vector<FacePolygon>& faces) {
  const std::vector<Vec2>& poly = *p.polygon;
  const size_t m = poly.size();
  double area2 = 0.0;  // twice the signed area: > 0 counter-clockwise
  for (size_t i = 0; i < m; ++i) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[(i + 1) % m];
    area2 += a.x() * b.y() - b.x() * a.y();
  }
  const double outward = area2 > 0.0 ? 1.0 : -1.0;
  static constexpr int kIdx[4] = {0, 1, 2, 3};
  for (size_t i = 0; i < m; ++i) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[(i + 1) % m];
    const Vec2 e = b - a;
    const double len = e.norm();
    if (!(len > 0.0)) continue;
    const Vec3 n_world(outward * e.y() / len, -outward * e.x() / len, 0.0);
    if (n_world.x() * (o.x() - a.x()) + n_world.y() * (o.y() - a.y()) <= 0.0) continue;  // back or edge-on
    const Vec3 corners[4] = {Vec3(a.x(), a.y(), p.z0), Vec3(b.x(), b.y(), p.z0), Vec3(b.x(), b.y(), p.z1),
                             Vec3(a.x(), a.y(), p.z1)};
    Vec3 P[8];
    PixelVertex pix[8];
    if (!CornersInView(corners, 4, R_cam_world, o, cam, max_z, P, pix)) continue;
    FacePolygon f;
    if (MakeFace(cam, P, pix, kIdx, R_cam_world * n_world, max_z, f)) faces.push_back(f);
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
    double* wr = band.w.get() + static_cast<size_t>(v - r0) * width;
    double* qr = band.q.get() + static_cast<size_t>(v - r0) * width;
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

// A vertical cylinder seen by a pinhole camera (the bulk of the per-pixel work: pillars,
// people). Along a row the world direction of the ray (x, y, 1) is affine in u, d = d0 + u du.
struct CylinderRowConstants {
  double d0[3], du[3];  // world ray direction at u = 0, and per pixel
  double px, py, oz;    // camera centre relative to the axis (x, y), and its world z
  double cc;            // px^2 + py^2 - r^2 (> 0: the camera is outside)
  double r, r2, z0, z1;
  bool cap;             // the camera is above the top or below the bottom: that cap can be seen
  double cap_z;         // its height
};

// Pixels u0 .. u1 of one row: the exact ray-cylinder intersection (side: nearest root in
// (kMinS, current) within [z0, z1]; cap: inside the disc), kept where nearer than what is there.
// Branch-free for the auto-vectoriser (see the row kernels above); the same arithmetic as
// internal::Intersect's cylinder, with n . d computed without normalising.
FUSION_SIM_CLONES
void CylinderRow(const CylinderRowConstants& k, int u0, int u1, double* __restrict w, double* __restrict q) {
  const double d0x = k.d0[0], d0y = k.d0[1], d0z = k.d0[2], dux = k.du[0], duy = k.du[1], duz = k.du[2];
  const double px = k.px, py = k.py, oz = k.oz, cc = k.cc, r = k.r, r2 = k.r2, z0 = k.z0, z1 = k.z1;
  const bool cap = k.cap;
  const double cap_z = k.cap_z;
  for (int u = u0; u <= u1; ++u) {
    const double fu = static_cast<double>(u);
    const double dx = d0x + fu * dux, dy = d0y + fu * duy, dz = d0z + fu * duz;
    const double wv = w[u];
    const double s_now = 1.0 / wv;  // +inf where nothing was found yet
    // Side: a s^2 + 2 bh s + cc = 0, numerically stable roots.
    const double a = dx * dx + dy * dy, bh = px * dx + py * dy;
    const double disc = bh * bh - a * cc;
    const double sq = std::sqrt(std::max(disc, 0.0));
    const double qr = bh >= 0.0 ? -(bh + sq) : -(bh - sq);
    const double s0 = qr / a, s1 = qr != 0.0 ? cc / qr : s0;
    const double lo = std::min(s0, s1), hi = std::max(s0, s1);
    const bool real = (a > 0.0) & (disc >= 0.0);
    const double z_lo = oz + lo * dz, z_hi = oz + hi * dz;
    const bool ok_lo = real & (lo > kMinS) & (lo < s_now) & (z_lo >= z0) & (z_lo <= z1);
    const bool ok_hi = real & !ok_lo & (hi > kMinS) & (hi < s_now) & (z_hi >= z0) & (z_hi <= z1);
    const bool side = ok_lo | ok_hi;
    const double s_side = ok_lo ? lo : hi;
    const double nd_side = ((px + s_side * dx) * dx + (py + s_side * dy) * dy) / r;
    const double s1_now = side ? s_side : s_now;
    // Cap.
    const double sc = (cap_z - oz) / dz;
    const double hx = px + sc * dx, hy = py + sc * dy;
    const bool ok_cap = cap & (dz != 0.0) & (sc > kMinS) & (sc < s1_now) & (hx * hx + hy * hy <= r2);
    const double s = ok_cap ? sc : s1_now;
    const double nd = ok_cap ? dz : nd_side;
    const bool hit = side | ok_cap;
    w[u] = hit ? 1.0 / s : wv;
    q[u] = hit ? nd * s : q[u];
  }
}

void FillCylinder(const internal::Solid& c, const PixelRect& rect, const Mat3& R_world_cam, const Vec3& o,
                  const CameraModel& cam, int r0, int r1, BandBuffers& band) {
  const int width = cam.width;
  const int v0 = std::max(r0, rect.v0), v1 = std::min(r1 - 1, rect.v1);
  CylinderRowConstants k;
  k.px = o.x() - c.cx;
  k.py = o.y() - c.cy;
  k.oz = o.z();
  k.r = c.r;
  k.r2 = c.r * c.r;
  k.cc = k.px * k.px + k.py * k.py - k.r2;
  k.z0 = c.z0;
  k.z1 = c.z1;
  // Caps are seen only from above the top or below the bottom.
  k.cap = o.z() > c.z1 || o.z() < c.z0;
  k.cap_z = o.z() > c.z1 ? c.z1 : c.z0;
  const Vec3 d_col = R_world_cam.col(0) / cam.fx;
  for (int i = 0; i < 3; ++i) k.du[i] = d_col[i];
  for (int v = v0; v <= v1; ++v) {
    const Vec3 d_row = R_world_cam * Vec3(-cam.cx / cam.fx, (v - cam.cy) / cam.fy, 1.0);
    for (int i = 0; i < 3; ++i) k.d0[i] = d_row[i];
    int u0 = rect.u0, u1 = rect.u1;
    if (!k.cap && k.cc > 0.0) {
      // From outside, without a cap, only rays with a real root can hit: the root's
      // discriminant along the row is the quadratic K2 u^2 + K1 u + K0 (>= 0 between its roots
      // when K2 < 0). Its roots, widened by a margin for rounding, bound the pixels to test.
      constexpr double kMarginPx = 2.0;
      const double A2 = k.du[0] * k.du[0] + k.du[1] * k.du[1];
      const double A1 = 2.0 * (k.d0[0] * k.du[0] + k.d0[1] * k.du[1]);
      const double A0 = k.d0[0] * k.d0[0] + k.d0[1] * k.d0[1];
      const double B1 = k.px * k.du[0] + k.py * k.du[1], B0 = k.px * k.d0[0] + k.py * k.d0[1];
      const double K2 = B1 * B1 - k.cc * A2, K1 = 2.0 * B0 * B1 - k.cc * A1, K0 = B0 * B0 - k.cc * A0;
      const double D = K1 * K1 - 4.0 * K2 * K0;
      if (K2 < 0.0 && D < 0.0) continue;  // no ray of this row meets the infinite cylinder
      if (K2 < 0.0) {
        const double sq = std::sqrt(D);
        const double ua = (-K1 + sq) / (2.0 * K2), ub = (-K1 - sq) / (2.0 * K2);
        const double lo = std::min(ua, ub) - kMarginPx, hi = std::max(ua, ub) + kMarginPx;
        if (hi < u0 || lo > u1) continue;
        u0 = static_cast<int>(std::max<double>(u0, std::floor(lo)));
        u1 = static_cast<int>(std::min<double>(u1, std::ceil(hi)));
      }
    }
    const size_t row = static_cast<size_t>(v - r0) * width;
    CylinderRow(k, u0, u1, band.w.get() + row, band.q.get() + row);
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
    if (pinhole && solid.kind == internal::Solid::kPrism && o.z() >= solid.z0 && o.z() <= solid.z1) {
      PrismSideFaces(solid, R_cam_world, o, cam, max_z, faces);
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
  const double cos_max_incidence = noise.max_incidence_deg >= 90.0 ? -1.0 : std::cos(DegToRad(noise.max_incidence_deg));
  QuantiseConstants qk;
  qk.min_z = noise.min_depth_m;
  qk.max_z = noise.max_depth_m;
  qk.cos2_max = cos_max_incidence > 0.0 ? cos_max_incidence * cos_max_incidence : 0.0;
  qk.sigma_per_z2 = noise.noise ? noise.subpixel_rms_px / (cam.fx * noise.baseline_m) : 0.0;
  qk.inv_scale = 1.0 / depth_scale;
  if (noise.dropout_rate >= 1.0) return image;  // every pixel drops out
  NoiseKeys keys;
  {
    // SplitMix64's finaliser spreads the caller's draw over both keys.
    std::uint64_t z = frame_seed + 0x9E3779B97F4A7C15ULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    keys.k0 = static_cast<std::uint32_t>(z);
    keys.k1 = static_cast<std::uint32_t>(z >> 32);
    // Probability dropout_rate, rounded to a multiple of 2^-32.
    keys.dropout_below = static_cast<std::uint32_t>(std::min<long long>(std::llround(noise.dropout_rate * 0x1.0p32), 0xFFFFFFFFLL));
    keys.dropout = keys.dropout_below > 0;
  }
  const bool draws = keys.dropout || qk.sigma_per_z2 > 0.0;
  // World z of the ray (x, y, 1): the floor and ceiling need only this row of R_world_cam.
  const Vec3 Rz = R_world_cam.row(2).transpose();
  const bool floor = scene.floor && o.z() > 0.0;
  const bool ceiling = scene.has_ceiling && o.z() < scene.ceiling_z;

  std::vector<double> x2(static_cast<size_t>(W));  // (x / z)^2 of the pinhole's columns
  for (int u = 0; u < W; ++u) x2[static_cast<size_t>(u)] = ((u - cam.cx) * inv_fx) * ((u - cam.cx) * inv_fx);

  auto render_band = [&](int band_index, BandBuffers& band) {
    const int r0 = band_index * kBandRows, r1 = std::min(H, r0 + kBandRows);
    const size_t n = static_cast<size_t>(r1 - r0) * W;
    // The floor and ceiling of a pinhole camera set every pixel: no need to clear first.
    const bool planes_cover = (floor || ceiling) && pinhole;
    band.Reserve(n);
    if (!planes_cover) {
      std::fill_n(band.w.get(), n, 0.0);
      std::fill_n(band.q.get(), n, 0.0);
    }
    // The floor (w = -dz / h) and the ceiling (w = dz / (ceiling - h)), dz = world z of the ray.
    if (planes_cover) {
      // dz is affine in u along a row: one multiply-add per pixel.
      const double dz_u = Rz.x() * inv_fx;
      const double inv_h = floor ? 1.0 / o.z() : 0.0;
      const double inv_c = ceiling ? 1.0 / (scene.ceiling_z - o.z()) : 0.0;
      const double q_floor = o.z(), q_ceiling = scene.ceiling_z - o.z();
      for (int v = r0; v < r1; ++v) {
        const size_t row = static_cast<size_t>(v - r0) * W;
        const double dz_0 = Rz.y() * ((v - cam.cy) * inv_fy) + Rz.z() - Rz.x() * (cam.cx * inv_fx);
        PlanesRow(dz_0, dz_u, inv_h, inv_c, q_floor, q_ceiling, W, band.w.get() + row, band.q.get() + row);
      }
    } else if (floor || ceiling) {
      for (int v = r0; v < r1; ++v) {
        double* wr = band.w.get() + static_cast<size_t>(v - r0) * W;
        double* qr = band.q.get() + static_cast<size_t>(v - r0) * W;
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
        if (pinhole && solid.kind == internal::Solid::kCylinder) {
          FillCylinder(solid, r, R_world_cam, o, cam, r0, r1, band);
        } else {
          FillSolid(solid, r, R_world_cam, o, W, r0, r1, ray_of, band);
        }
      }

    // Per row: the draws, then valid z (range, grazing), noise, dropout and quantisation.
    band.normal.resize(static_cast<size_t>(W));
    if (!draws) std::fill(band.normal.begin(), band.normal.end(), 0.0f);
    if (!pinhole) band.ray2.resize(static_cast<size_t>(W));
    for (int v = r0; v < r1; ++v) {
      const size_t row = static_cast<size_t>(v - r0) * W;
      if (draws) NormalRow(keys, static_cast<std::uint32_t>(v) * static_cast<std::uint32_t>(W), W, band.normal.data());
      const double* r2 = x2.data();
      double y2_1 = 0.0;
      if (pinhole) {
        const double y = (v - cam.cy) * inv_fy;
        y2_1 = y * y + 1.0;
      } else {
        for (int u = 0; u < W; ++u) band.ray2[static_cast<size_t>(u)] = rays.valid(u, v) ? rays.ray(u, v).cast<double>().squaredNorm() : 1.0;
        r2 = band.ray2.data();
      }
      QuantiseRow(qk, band.w.get() + row, band.q.get() + row, r2, y2_1, band.normal.data(), W,
                  image.data.data() + static_cast<size_t>(v) * W);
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
