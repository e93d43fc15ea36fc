#include "cnnslam/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <Eigen/Geometry>

#include "cnnslam/synth/texture.h"
#include "cnnslam/util/error.h"

namespace cnnslam::synth {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
// Hits closer than this are ignored (no self-intersection; the camera is always >= 0.4 m from surfaces).
constexpr double kMinT = 1e-9;

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", x);
  return buf;
}

Eigen::Vector3f hsv(double h, double s, double v) {
  h = h - std::floor(h);
  const double c = v * s;
  const double hp = h * 6.0;
  const double x = c * (1.0 - std::abs(std::fmod(hp, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  if (hp < 1) r = c, g = x;
  else if (hp < 2) r = x, g = c;
  else if (hp < 3) g = c, b = x;
  else if (hp < 4) g = x, b = c;
  else if (hp < 5) r = x, b = c;
  else r = c, b = x;
  const double m = v - c;
  return Eigen::Vector3f(static_cast<float>(r + m), static_cast<float>(g + m), static_cast<float>(b + m));
}

// Fixed, view-independent lighting: an ambient term plus two directional lights (Lambert).
float lambert(const Eigen::Vector3d& n) {
  static const Eigen::Vector3d l1 = Eigen::Vector3d(0.4, 0.25, 1.0).normalized();
  static const Eigen::Vector3d l2 = Eigen::Vector3d(-0.6, -0.8, 0.3).normalized();
  return static_cast<float>(0.45 + 0.35 * std::max(0.0, n.dot(l1)) + 0.25 * std::max(0.0, n.dot(l2)));
}

struct Rng {
  std::mt19937_64 engine;
  explicit Rng(uint64_t seed) : engine(seed) {}
  // Own mapping from 64-bit draws (std::uniform_real_distribution differs between standard libraries).
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(engine() >> 11) * (1.0 / 9007199254740992.0));
  }
  int integer(int lo, int hi) {  // inclusive
    return lo + static_cast<int>(engine() % static_cast<uint64_t>(hi - lo + 1));
  }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
};

Material makeMaterial(Rng& rng, bool textured, int role) {
  // role: 0 wall, 1 floor, 2 ceiling, 3 box
  Material m;
  m.textured = textured;
  m.seed = rng.engine();
  const double hue = rng.uniform(0.0, 1.0);
  const double sat = role == 2 ? rng.uniform(0.0, 0.1) : rng.uniform(0.1, 0.55);
  const double val = role == 2 ? rng.uniform(0.8, 0.95) : rng.uniform(0.45, 0.9);
  m.base_rgb = hsv(hue, sat, val);
  m.second_rgb = hsv(hue + rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.7), rng.uniform(0.15, 0.6));
  switch (role) {
    case 0: {
      const int k = rng.integer(0, 2);
      m.pattern = k == 0 ? PatternKind::Panels : (k == 1 ? PatternKind::Stripes : PatternKind::Tiles);
      m.scale_m = m.pattern == PatternKind::Panels ? rng.uniform(0.25, 0.4) : rng.uniform(0.12, 0.4);
      break;
    }
    case 1:
      m.pattern = rng.chance(0.6) ? PatternKind::Tiles : PatternKind::Checker;
      m.scale_m = rng.uniform(0.2, 0.5);
      break;
    case 2:
      m.pattern = PatternKind::Tiles;
      m.scale_m = rng.uniform(0.5, 0.7);
      break;
    default: {
      const int k = rng.integer(0, 3);
      m.pattern = static_cast<PatternKind>(k);
      m.scale_m = m.pattern == PatternKind::Panels ? rng.uniform(0.08, 0.15) : rng.uniform(0.08, 0.2);
      break;
    }
  }
  m.aspect = rng.chance(0.5) ? 1.0 : rng.uniform(0.4, 2.5);
  // Walls and boxes sometimes get a rotated pattern; floor and ceiling stay axis-aligned like real tiles.
  m.angle_rad = (role == 0 || role == 3) && rng.chance(0.3) ? rng.uniform(-kPi / 4, kPi / 4) : 0.0;
  m.noise_scale_m = rng.uniform(0.15, 0.6);
  m.noise_amplitude = rng.uniform(0.15, 0.4);
  return m;
}

// Footprint of a box on the floor as an axis-aligned rectangle (conservative for yawed boxes).
Eigen::Vector4d footprint(const Box& b, double margin) {
  const double c = std::abs(std::cos(b.yaw_rad)), s = std::abs(std::sin(b.yaw_rad));
  const double ex = c * b.half_size.x() + s * b.half_size.y() + margin;
  const double ey = s * b.half_size.x() + c * b.half_size.y() + margin;
  return {b.centre.x() - ex, b.centre.y() - ey, b.centre.x() + ex, b.centre.y() + ey};
}

bool overlaps(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  return a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3];
}

}  // namespace

Scene Scene::generate(uint64_t seed, const SceneOptions& options) {
  if (!(options.textured_fraction >= 0.0 && options.textured_fraction <= 1.0))
    throw Error("synth: textured fraction must be in [0, 1], got " + num(options.textured_fraction));
  if (options.min_boxes < 1 || options.max_boxes < options.min_boxes || options.max_boxes > 32)
    throw Error("synth: box count range must satisfy 1 <= min <= max <= 32");

  Scene scene;
  scene.seed_ = seed;
  Rng rng(hashMix(seed ^ 0x5c3e5eedULL));
  const double hx = rng.uniform(2.3, 2.7), hy = rng.uniform(1.8, 2.2), height = rng.uniform(2.6, 3.0);
  scene.room_half_ = {hx, hy, 0.5 * height};

  // Surfaces are textured independently with the given probability; 0 and 1 are exact (uniform() < 1 always,
  // never < 0).
  auto textured = [&] { return rng.uniform(0.0, 1.0) < options.textured_fraction; };
  for (int f = 0; f < 4; ++f) scene.room_materials_[f] = makeMaterial(rng, textured(), 0);
  scene.room_materials_[4] = makeMaterial(rng, textured(), 1);
  scene.room_materials_[5] = makeMaterial(rng, textured(), 2);

  const int num_boxes = rng.integer(options.min_boxes, options.max_boxes);
  std::vector<Eigen::Vector4d> used;
  // The centre piece: a low table near the middle, what orbits circle around.
  {
    Box b;
    b.half_size = {rng.uniform(0.3, 0.5), rng.uniform(0.25, 0.4), rng.uniform(0.2, 0.4)};
    b.centre = {rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), b.half_size.z()};
    b.yaw_rad = rng.uniform(-0.6, 0.6);
    b.material = makeMaterial(rng, textured(), 3);
    used.push_back(footprint(b, 0.05));
    scene.boxes_.push_back(b);
    scene.centre_piece_ = 0;
  }
  for (int attempt = 0; attempt < 400 && static_cast<int>(scene.boxes_.size()) < num_boxes; ++attempt) {
    Box b;
    if (rng.chance(0.6)) {
      // Against a wall: cabinets, shelves, desks; the back face 1 cm off the wall.
      const int wall = rng.integer(0, 3);
      const double along = rng.uniform(0.25, 0.7), depth = rng.uniform(0.15, 0.3), half_h = rng.uniform(0.2, 0.95);
      b.half_size = {along, depth, half_h};
      const bool x_wall = wall < 2;  // walls x = -hx, +hx run along y
      const double span = (x_wall ? hy : hx) - along - 0.02;
      const double pos = rng.uniform(-span, span);
      const double off = (x_wall ? hx : hy) - depth - 0.01;
      const double sign = (wall % 2 == 0) ? -1.0 : 1.0;
      if (x_wall) {
        b.centre = {sign * off, pos, half_h};
        b.yaw_rad = kPi / 2;  // box x (its length) along the world y
      } else {
        b.centre = {pos, sign * off, half_h};
        b.yaw_rad = 0.0;
      }
    } else {
      // Free-standing: chairs, crates, low tables, away from the walls.
      b.half_size = {rng.uniform(0.15, 0.45), rng.uniform(0.15, 0.45), rng.uniform(0.15, 0.45)};
      b.centre = {rng.uniform(-hx + 0.6, hx - 0.6), rng.uniform(-hy + 0.6, hy - 0.6), b.half_size.z()};
      b.yaw_rad = rng.uniform(-kPi, kPi);
    }
    const Eigen::Vector4d fp = footprint(b, 0.05);
    if (fp[0] < -hx - 1e-9 || fp[2] > hx + 1e-9 || fp[1] < -hy - 1e-9 || fp[3] > hy + 1e-9) {
      // Wall boxes touch their wall through the margin; only reject ones that poke out of the room.
      const Eigen::Vector4d tight = footprint(b, 0.0);
      if (tight[0] < -hx || tight[2] > hx || tight[1] < -hy || tight[3] > hy) continue;
    }
    bool clash = false;
    for (const auto& u : used) clash = clash || overlaps(fp, u);
    if (clash) continue;
    b.material = makeMaterial(rng, textured(), 3);
    used.push_back(fp);
    scene.boxes_.push_back(b);
  }
  for (const Box& b : scene.boxes_) {
    scene.box_rot_.push_back(Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix());
    scene.box_cos_.push_back(std::cos(b.yaw_rad));
    scene.box_sin_.push_back(std::sin(b.yaw_rad));
  }
  return scene;
}

const Material& Scene::material(int surface_id) const {
  if (surface_id < 6) return room_materials_[surface_id];
  return boxes_[static_cast<size_t>((surface_id - 6) / 6)].material;
}

std::string Scene::surfaceName(int surface_id) const {
  static const char* kRoom[6] = {"wall x-", "wall x+", "wall y-", "wall y+", "floor", "ceiling"};
  static const char* kFace[6] = {"-x", "+x", "-y", "+y", "bottom", "top"};
  if (surface_id < 0 || surface_id >= numSurfaces()) return "none";
  if (surface_id < 6) return kRoom[surface_id];
  return "box " + std::to_string((surface_id - 6) / 6) + " " + kFace[(surface_id - 6) % 6];
}

bool Scene::insideRoom(const Eigen::Vector3d& p) const {
  return std::abs(p.x()) < room_half_.x() && std::abs(p.y()) < room_half_.y() && p.z() > 0.0 &&
         p.z() < 2.0 * room_half_.z();
}

double Scene::clearance(const Eigen::Vector3d& p) const {
  double d = std::min({room_half_.x() - std::abs(p.x()), room_half_.y() - std::abs(p.y()), p.z(),
                       2.0 * room_half_.z() - p.z()});
  for (size_t i = 0; i < boxes_.size(); ++i) {
    const Eigen::Vector3d q = (box_rot_[i].transpose() * (p - boxes_[i].centre)).cwiseAbs() - boxes_[i].half_size;
    const double outside = q.cwiseMax(0.0).norm();
    const double inside = std::min(q.maxCoeff(), 0.0);
    d = std::min(d, outside + inside);
  }
  return d;
}

bool Scene::intersectGeometry(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit) const {
  double best = kInf;
  int best_id = -1;
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();

  // The room seen from inside: the nearest exit plane along each axis.
  const Eigen::Vector3d lo = roomMin(), hi = roomMax();
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) continue;
    const bool positive = d[a] > 0.0;
    const double t = ((positive ? hi[a] : lo[a]) - o[a]) / d[a];
    if (t > kMinT && t < best) {
      best = t;
      // Faces: axis 0 -> 0 (x-), 1 (x+); axis 1 -> 2, 3; axis 2 -> 4 (floor), 5 (ceiling).
      best_id = 2 * a + (positive ? 1 : 0);
      best_n = Eigen::Vector3d::Zero();
      best_n[a] = positive ? -1.0 : 1.0;
    }
  }

  for (size_t i = 0; i < boxes_.size(); ++i) {
    // Boxes only yaw: rotating into the box frame is a 2D rotation.
    const double c = box_cos_[i], s = box_sin_[i];
    const Eigen::Vector3d q = o - boxes_[i].centre;
    const Eigen::Vector3d ol(c * q.x() + s * q.y(), -s * q.x() + c * q.y(), q.z());
    const Eigen::Vector3d dl(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
    const Eigen::Vector3d& h = boxes_[i].half_size;
    double t_near = -kInf, t_far = kInf;
    int axis = -1;
    bool miss = false;
    for (int a = 0; a < 3 && !miss; ++a) {
      if (dl[a] == 0.0) {
        miss = std::abs(ol[a]) > h[a];
        continue;
      }
      const double inv = 1.0 / dl[a];
      double t0 = (-h[a] - ol[a]) * inv, t1 = (h[a] - ol[a]) * inv;
      if (t0 > t1) std::swap(t0, t1);
      if (t0 > t_near) {
        t_near = t0;
        axis = a;
      }
      t_far = std::min(t_far, t1);
      miss = t_near > t_far;
    }
    if (miss || axis < 0 || t_near <= kMinT || t_near >= best) continue;
    best = t_near;
    // The face the ray enters is the one facing against the ray direction.
    const bool positive_face = dl[axis] < 0.0;
    best_id = 6 + 6 * static_cast<int>(i) + 2 * axis + (positive_face ? 1 : 0);
    Eigen::Vector3d nl = Eigen::Vector3d::Zero();
    nl[axis] = positive_face ? 1.0 : -1.0;
    best_n = box_rot_[i] * nl;
  }

  if (best_id < 0) return false;
  hit.t = best;
  hit.point = o + best * d;
  hit.normal = best_n;
  hit.surface_id = best_id;
  return true;
}

Eigen::Vector3f Scene::shade(int surface_id, const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  double s, t;
  if (surface_id < 6) {
    const int axis = surface_id / 2;
    if (axis == 0) s = p.y(), t = p.z();
    else if (axis == 1) s = p.x(), t = p.z();
    else s = p.x(), t = p.y();
  } else {
    const size_t i = static_cast<size_t>((surface_id - 6) / 6);
    const int face = (surface_id - 6) % 6;
    const Eigen::Vector3d pl = box_rot_[i].transpose() * (p - boxes_[i].centre);
    const int axis = face / 2;
    // Each face gets its own offset so the faces of one box do not repeat each other.
    const double off = 1.7 * face;
    if (axis == 0) s = pl.y() + off, t = pl.z();
    else if (axis == 1) s = pl.x() + off, t = pl.z();
    else s = pl.x() + off, t = pl.y();
  }
  const Eigen::Vector3f albedo = evaluateTexture(material(surface_id), s, t);
  return (albedo * lambert(n)).cwiseMin(1.0f);
}

bool Scene::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit) const {
  if (!intersectGeometry(o, d, hit)) return false;
  hit.rgb = shade(hit.surface_id, hit.point, hit.normal);
  return true;
}

}  // namespace cnnslam::synth
