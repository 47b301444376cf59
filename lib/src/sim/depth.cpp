// Depth rendering: exact ray casting per pixel with a per-frame, per-tile broad phase.
//
// Why tiles in normalised image coordinates: the rays of a camera are fixed in its frame, so each
// tile of pixels has fixed bounds of x/z and y/z (computed once in CameraRays, whatever the lens
// distortion). Per frame, every solid's bounding box is clipped to the half-space in front of the
// camera and projected to the same coordinates; a solid is tested only in tiles whose bounds it
// overlaps. Within a tile the candidates are sorted by their distance from the camera, so a pixel
// stops as soon as the nearest hit so far is closer than the next candidate can be.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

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

constexpr double kNearZ = 1e-6;  // metres: the clipping plane of the broad phase, in front of the centre

struct Candidate {
  float min_x, min_y, max_x, max_y;  // bounds in normalised image coordinates
  double min_range2;                 // squared distance (m^2) from the camera centre to the solid's bounding box
  int solid;
  // Boxes (the bulk of a furnished world) take a fast path in camera-ray space: the box-local
  // direction of the ray (x, y, 1) is M * ray, and the slabs relative to the camera centre are
  // [lo[i], hi[i]]; the ray parameter is then the z-depth directly.
  bool is_box = false;
  double M[6];  // rows 0 and 1 of R_box_world * R_world_cam (row 2 is shared by all boxes)
  double lo[3], hi[3];
};

// A box in camera-ray space. The z slab direction dz and 1 / dz are shared by every box (boxes
// rotate about z only) and come from the caller. On a hit nearer than s, updates s and the
// normal's component along the ray (unnormalised) in n_dot_d.
inline bool HitBox(const Candidate& c, double x, double y, double dz, double inv_dz, double s_min, double& s,
                   double& n_dot_d) {
  const double ld[3] = {c.M[0] * x + c.M[1] * y + c.M[2], c.M[3] * x + c.M[4] * y + c.M[5], dz};
  const double inv[3] = {1.0 / ld[0], 1.0 / ld[1], inv_dz};
  int axis = -1;
  if (!internal::SlabHit(c.lo, c.hi, ld, inv, s_min, s, axis)) return false;
  n_dot_d = ld[axis];
  return true;
}

// Bounds of a solid's bounding box clipped to z >= kNearZ in the camera frame; false when it is
// entirely behind the camera or beyond max_z.
bool ProjectedBounds(const internal::Aabb& box, const Mat3& R_cam_world, const Vec3& o_world, double max_z,
                     Candidate& c) {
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
  c.min_x = static_cast<float>(std::max(min_x, -kBig));
  c.min_y = static_cast<float>(std::max(min_y, -kBig));
  c.max_x = static_cast<float>(std::min(max_x, kBig));
  c.max_y = static_cast<float>(std::min(max_y, kBig));
  return true;
}

}  // namespace

DepthImage RenderDepth(const World& world, TimeNs t, const CameraRays& rays, const Isometry3& T_world_cam,
                       double depth_scale, const DepthNoiseOptions& noise, std::mt19937_64& rng) {
  noise.Validate();
  if (!(depth_scale > 0.0) || !std::isfinite(depth_scale)) throw InputError("RenderDepth: depth_scale must be positive");
  const CameraModel& cam = rays.camera();
  DepthImage image;
  image.width = cam.width;
  image.height = cam.height;
  image.depth_scale = depth_scale;
  image.data.assign(static_cast<size_t>(cam.width) * cam.height, 0);

  const internal::Scene scene = internal::BuildScene(world, t);
  const Mat3 R_world_cam = T_world_cam.linear();
  const Mat3 R_cam_world = R_world_cam.transpose();
  const Vec3 o = T_world_cam.translation();

  // Broad phase: candidates sorted by distance, then per-tile lists (CSR layout).
  std::vector<Candidate> cands;
  cands.reserve(scene.solids.size());
  for (size_t i = 0; i < scene.solids.size(); ++i) {
    const internal::Solid& solid = scene.solids[i];
    Candidate c;
    if (!ProjectedBounds(solid.aabb, R_cam_world, o, noise.max_depth_m, c)) continue;
    const double dist = solid.aabb.Distance(o);
    c.min_range2 = dist * dist;
    c.solid = static_cast<int>(i);
    if (solid.kind == internal::Solid::kBox) {
      Mat3 R_box_world;
      R_box_world << solid.c, solid.s, 0, -solid.s, solid.c, 0, 0, 0, 1;
      const Mat3 M = R_box_world * R_world_cam;
      for (int r = 0; r < 2; ++r)
        for (int k = 0; k < 3; ++k) c.M[3 * r + k] = M(r, k);
      const Vec3 centre(solid.cx, solid.cy, 0.0);
      const Vec3 o_box = R_box_world * (o - centre);
      const double bmin[3] = {-solid.hx, -solid.hy, solid.z0}, bmax[3] = {solid.hx, solid.hy, solid.z1};
      for (int k = 0; k < 3; ++k) {
        c.lo[k] = bmin[k] - o_box[k];
        c.hi[k] = bmax[k] - o_box[k];
      }
      c.is_box = true;
    }
    cands.push_back(c);
  }
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
    return a.min_range2 < b.min_range2 || (a.min_range2 == b.min_range2 && a.solid < b.solid);
  });
  const int n_tiles = rays.tiles_x() * rays.tiles_y();
  std::vector<int> offsets(static_cast<size_t>(n_tiles) + 1, 0);
  std::vector<int> lists;
  for (int ti = 0; ti < n_tiles; ++ti) {
    const Eigen::Vector4f& b = rays.tile_bounds(ti % rays.tiles_x(), ti / rays.tiles_x());
    for (size_t k = 0; k < cands.size(); ++k) {
      const Candidate& c = cands[k];
      if (c.max_x < b[0] || c.min_x > b[2] || c.max_y < b[1] || c.min_y > b[3]) continue;
      lists.push_back(static_cast<int>(k));
    }
    offsets[static_cast<size_t>(ti) + 1] = static_cast<int>(lists.size());
  }

  const std::uint64_t frame_seed = rng();
  const double sigma_per_z2 = noise.noise ? noise.subpixel_rms_px / (cam.fx * noise.baseline_m) : 0.0;
  const double cos_max_incidence = noise.max_incidence_deg >= 90.0 ? -1.0 : std::cos(DegToRad(noise.max_incidence_deg));
  const double cos2_max = cos_max_incidence > 0.0 ? cos_max_incidence * cos_max_incidence : 0.0;
  const double s_limit = std::nextafter(noise.max_depth_m, std::numeric_limits<double>::infinity());
  const double inv_scale = 1.0 / depth_scale;
  constexpr double kMinS = 1e-9;
  // World z of the ray (x, y, 1): the floor and ceiling need only this row of R_world_cam.
  const Vec3 Rz = R_world_cam.row(2).transpose();

  auto render_rows = [&](const tbb::blocked_range<int>& range) {
    for (int v = range.begin(); v != range.end(); ++v) {
      internal::Rng gen(frame_seed + 0xD1B54A32D192ED03ULL * static_cast<std::uint64_t>(v + 1));
      std::uint16_t* out = image.data.data() + static_cast<size_t>(v) * cam.width;
      const int ty = v / rays.tile_px();
      for (int u = 0; u < cam.width; ++u) {
        if (!rays.valid(u, v)) continue;
        const Vec3f& rf = rays.ray(u, v);
        const double x = rf.x(), y = rf.y();
        const double d2 = x * x + y * y + 1.0;  // |ray|^2 (rotations keep it)
        double s = s_limit;
        double n_dot_d = 0.0;                   // normal . ray of the nearest hit so far
        bool hit = false;
        const double dz = Rz.x() * x + Rz.y() * y + Rz.z();
        const double inv_dz = 1.0 / dz;  // inf when level: the slab code tests dz == 0 first
        if (scene.floor && dz < 0.0 && o.z() > 0.0) {
          const double t = -o.z() / dz;
          if (t > kMinS && t < s) {
            s = t;
            n_dot_d = dz;
            hit = true;
          }
        }
        if (scene.has_ceiling && dz > 0.0 && o.z() < scene.ceiling_z) {
          const double t = (scene.ceiling_z - o.z()) / dz;
          if (t > kMinS && t < s) {
            s = t;
            n_dot_d = dz;
            hit = true;
          }
        }
        const int ti = ty * rays.tiles_x() + u / rays.tile_px();
        for (int k = offsets[static_cast<size_t>(ti)]; k < offsets[static_cast<size_t>(ti) + 1]; ++k) {
          const Candidate& c = cands[static_cast<size_t>(lists[static_cast<size_t>(k)])];
          if (c.min_range2 > s * s * d2) break;  // sorted: nothing further can be nearer
          if (c.is_box) {
            hit |= HitBox(c, x, y, dz, inv_dz, kMinS, s, n_dot_d);
          } else {
            Vec3 n;
            const Vec3 d = R_world_cam * Vec3(x, y, 1.0);
            if (internal::Intersect(scene.solids[static_cast<size_t>(c.solid)], o, d, kMinS, s, n)) {
              n_dot_d = n.dot(d);
              hit = true;
            }
          }
        }
        if (!hit || s < noise.min_depth_m || s > noise.max_depth_m) continue;
        if (n_dot_d * n_dot_d < cos2_max * d2) continue;  // grazing
        if (noise.dropout_rate > 0.0 && gen.Uniform() < noise.dropout_rate) continue;
        double z = s;
        if (sigma_per_z2 > 0.0) z += sigma_per_z2 * z * z * gen.Normal();
        const double q = z * inv_scale + 0.5;  // round half up (z > 0 here)
        if (q >= 1.0 && q < 65536.0) out[u] = static_cast<std::uint16_t>(q);
      }
    }
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, cam.height, 8), render_rows);
  return image;
}

DepthImage RenderDepth(const World& world, TimeNs t, const CameraModel& camera, const Isometry3& T_world_cam,
                       double depth_scale, const DepthNoiseOptions& noise, std::mt19937_64& rng) {
  return RenderDepth(world, t, CameraRays(camera), T_world_cam, depth_scale, noise, rng);
}

}  // namespace fusion::sim
