#pragma once
// A procedural indoor scene in the spirit of ICL-NUIM: one closed room (walls, floor, ceiling) with
// furniture-like boxes standing on the floor. Everything is analytic, so ray casting is exact and a
// scene is a pure function of its seed and options.
//
// World frame: z up, the floor is z = 0, the room is centred on x = y = 0.
// Appearance is view-independent (albedo times a fixed Lambert term), so brightness constancy holds
// exactly between views; textures are functions of 2D surface coordinates in metres.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace cnnslam::synth {

enum class PatternKind : int {
  Tiles = 0,    // rectangular tiles, each its own shade, with grout lines: many edges and corners
  Checker = 1,  // two colours alternating
  Stripes = 2,  // square-wave stripes at an angle
  Panels = 3,   // rectangles ("posters", "doors") of random colours on a base colour
};

struct Material {
  bool textured = false;
  Eigen::Vector3f base_rgb{0.6f, 0.6f, 0.6f};    // in [0, 1]; the only colour of a plain material
  Eigen::Vector3f second_rgb{0.3f, 0.3f, 0.3f};  // the pattern's other colour
  PatternKind pattern = PatternKind::Tiles;
  double scale_m = 0.25;         // pattern cell size / stripe period
  double aspect = 1.0;           // cell height / width
  double angle_rad = 0.0;        // pattern rotation in the surface plane
  double noise_scale_m = 0.3;    // size of the smooth brightness blobs
  double noise_amplitude = 0.3;  // blob modulation strength (fraction of brightness)
  uint64_t seed = 0;             // hash seed for per-cell colours and noise
};

// A box standing on the floor, rotated by `yaw_rad` about the world z axis.
struct Box {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_size = Eigen::Vector3d::Constant(0.5);  // in the box's own (yawed) axes
  double yaw_rad = 0.0;
  Material material;
};

struct SceneOptions {
  double textured_fraction = 1.0;  // probability that a surface is textured: 1 = all, 0 = none (texture-less)
  int min_boxes = 4;
  int max_boxes = 8;
};

struct Hit {
  double t = 0.0;  // ray parameter: the hit is origin + t * dir (z-depth when dir has unit camera z)
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, facing the ray origin's side
  Eigen::Vector3f rgb = Eigen::Vector3f::Zero();     // shaded colour in [0, 1]
  int surface_id = -1;  // 0..5 room faces (see Scene::surfaceName), 6 + 6 * box + face for boxes
};

class Scene {
 public:
  // Deterministic in (seed, options). Throws cnnslam::Error for options out of range.
  static Scene generate(uint64_t seed, const SceneOptions& options = {});

  // Closest surface hit along origin + t * dir, t > 0 (dir need not be unit). The origin must be inside the
  // room for the closed room to guarantee a hit; returns false otherwise when nothing is hit.
  bool intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, Hit& hit) const;
  // Same, without the shading work (only t, point, normal, surface_id).
  bool intersectGeometry(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, Hit& hit) const;

  // Euclidean distance from p (inside the room) to the nearest surface; negative inside a box or outside the room.
  double clearance(const Eigen::Vector3d& p) const;
  bool insideRoom(const Eigen::Vector3d& p) const;

  // Room interior: x in [-half.x, half.x], y in [-half.y, half.y], z in [0, height].
  const Eigen::Vector3d& roomHalfSize() const { return room_half_; }  // (x half, y half, height / 2)
  double roomHeight() const { return 2.0 * room_half_.z(); }
  Eigen::Vector3d roomMin() const { return {-room_half_.x(), -room_half_.y(), 0.0}; }
  Eigen::Vector3d roomMax() const { return {room_half_.x(), room_half_.y(), 2.0 * room_half_.z()}; }
  const std::vector<Box>& boxes() const { return boxes_; }
  // Room faces in surface-id order: 0 wall x-, 1 wall x+, 2 wall y-, 3 wall y+, 4 floor, 5 ceiling.
  const Material& roomMaterial(int face) const { return room_materials_[face]; }
  const Material& material(int surface_id) const;
  int numSurfaces() const { return 6 + 6 * static_cast<int>(boxes_.size()); }
  std::string surfaceName(int surface_id) const;
  // The box used as an orbit target (a "table" near the room centre).
  int centrePieceIndex() const { return centre_piece_; }
  uint64_t seed() const { return seed_; }

  // Shaded colour of a surface at a point on it (exposed for tests).
  Eigen::Vector3f shade(int surface_id, const Eigen::Vector3d& point, const Eigen::Vector3d& normal) const;

 private:
  Eigen::Vector3d room_half_ = {2.5, 2.0, 1.4};
  Material room_materials_[6];
  std::vector<Box> boxes_;
  std::vector<Eigen::Matrix3d> box_rot_;  // R_w_b for each box (yaw)
  std::vector<double> box_cos_, box_sin_;  // of each box's yaw
  int centre_piece_ = -1;
  uint64_t seed_ = 0;
};

}  // namespace cnnslam::synth
