#pragma once
// Point-based fusion of key-frames into surfels (Keller et al., 3DV 2013, as the paper's Sec. 3.5 uses it
// after Tateno et al., IROS 2015), one key-frame at a time in the order they were made:
//  - every surfel is projected into the new key-frame; a key-frame sample whose ray meets a surfel within
//    the two depths' combined uncertainty (and whose normals agree) is averaged into it, weighted by the
//    inverse variance of its depth;
//  - a sample that meets none starts a surfel;
//  - a surfel that lies in front of a sample, further than their combined uncertainty, is seen through by
//    it: at the end a surfel seen through by more key-frames than saw it is removed (ghost layers of a
//    surface placed twice, points in free space);
//  - at the end, surfels with too few neighbours for a surface are removed (points flung away by a bad
//    depth).
// Each surfel's class histogram sums the class probabilities of the samples fused into it, once per
// key-frame; its label is the arg-max (the paper's semantic fusion).
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "cnnslam/geometry/sim3.h"

namespace cnnslam::map {

struct ModelPoint;

// One sampled key-frame pixel, in the key-frame's camera frame (its depth units).
struct KeyframeSample {
  Eigen::Vector3f p_kf, n_kf;  // n_kf: unit, towards the camera
  cv::Vec3b colour;
  float weight;                // confidence of the pixel in [0, 1] (its sigma against the model's limit)
  float relative_sigma;        // the depth's standard deviation over the depth
};

// How a key-frame's samples map to its image: the sample grid is the image sampled every stride-th pixel.
struct KeyframeGeometry {
  geometry::Sim3 S_w_kf;
  Eigen::Vector4f uv_from_ray;  // (fx / w, fy / h, (cx + 0.5) / w, (cy + 0.5) / h): image position in [0, 1]^2
  // The sample grid as a camera: (fx, fy, cx, cy) / stride, so that sample (i, j) (pixel (stride i,
  // stride j)) is at grid coordinates (i, j) and its cell is [i - 0.5, i + 0.5).
  Eigen::Vector4f grid_intrinsics = Eigen::Vector4f::Zero();
  int grid_width = 0, grid_height = 0;  // samples per row and column
  float spacing_per_depth = 0;          // distance between neighbouring samples over their depth (stride / f)

  // The grid cell (u, v) that q (in the key-frame's frame) projects into; false outside the grid or behind.
  bool cellOf(const Eigen::Vector3f& q, int& u, int& v) const {
    if (!(q.z() > 0)) return false;
    const float uf = grid_intrinsics[0] * q.x() / q.z() + grid_intrinsics[2] + 0.5f;
    const float vf = grid_intrinsics[1] * q.y() / q.z() + grid_intrinsics[3] + 0.5f;
    if (!(uf >= 0 && vf >= 0 && uf < static_cast<float>(grid_width) && vf < static_cast<float>(grid_height))) return false;
    u = static_cast<int>(uf);
    v = static_cast<int>(vf);
    return true;
  }
};

// A 64-bit key of the cubic cell of edge `cell` that p lies in, offset by (dx, dy, dz) cells: 21 bits an axis,
// the cell index clamped first so that no finite coordinate overflows the integer (far cells alias, which
// only adds candidates that a distance test then rejects).
std::uint64_t gridCellKey(const Eigen::Vector3f& p, float cell, int dx = 0, int dy = 0, int dz = 0);

struct SurfelSettings {
  // A sample and a surfel are one surface when their depths along the sample's ray differ by at most this
  // many standard deviations of the difference (a chi-square gate) ...
  double association_sigmas = 3.0;
  // ... and their normals by at most this angle.
  double max_normal_angle_deg = 45.0;
  // Free-space evidence: a surfel in front of a sample by more than the gate is seen through by it.
  bool free_space = true;
  // A surfel is removed at the end when fewer than min_neighbours other surfels lie within
  // neighbour_radii times its radius (a surface sampled at about its radius has dozens there).
  int min_neighbours = 4;
  double neighbour_radii = 4.0;
  int min_observations = 1;  // key-frames that must have seen a surfel for it to stay
  // The measured spread of a key-frame's depths against the model (relative to the depth): differences
  // within this share of the depth are taken, and at least this many are needed to measure one.
  double registration_gate = 0.15;
  int registration_min_samples = 50;
};

struct SurfelStats {
  std::size_t fused_samples = 0, new_surfels = 0;
  std::size_t empty_keyframes = 0;  // key-frames that added nothing (no valid, finite depth)
  std::size_t removed_seen_through = 0, removed_isolated = 0, removed_unobserved = 0;
  double seconds = 0;  // fusion and clean-up, in all
  std::vector<float> registration_spread;  // per key-frame in order: measured spread over depth (0: none)
};

// Clears keep[i] for each kept point with fewer than min_neighbours other kept points within reach[i]
// (points flung away by a bad depth have no surface around them); returns how many.
std::size_t markIsolated(std::span<const Eigen::Vector3f> positions, std::span<const float> reach, int min_neighbours,
                         std::vector<char>& keep);

class SurfelFusion {
 public:
  explicit SurfelFusion(SurfelSettings settings = {}, int num_classes = 0);
  // `probabilities`: num_classes per sample, in sample order (empty: no vote from this key-frame).
  void addKeyframe(int id, const KeyframeGeometry& kf, std::span<const KeyframeSample> samples,
                   std::span<const float> probabilities = {});
  // The surviving surfels as model points (creation order: identical run to run).
  std::vector<ModelPoint> finish(SurfelStats* stats = nullptr);
  std::size_t size() const { return surfels_.size(); }

 private:
  struct Surfel {
    Eigen::Vector3f position_w, normal_w;
    Eigen::Vector3f colour_sum;  // weighted by the samples' confidence
    float radius_w;
    float inverse_variance;      // sum of the fused samples' 1 / sigma^2 (world units)
    float confidence;            // sum of the fused samples' weights
    float seen_through;          // key-frames that saw through it
    int observations;            // key-frames fused into it
    int last_keyframe;
    int first_label;
    bool consistent_label;
  };
  void removeIsolated(std::vector<char>& keep, SurfelStats& stats) const;

  SurfelSettings settings_;
  int num_classes_;
  std::vector<Surfel> surfels_;
  std::vector<float> histograms_;  // num_classes_ per surfel
  SurfelStats stats_;
  // Reused per key-frame: the surfels that project into each grid cell, with their depth there.
  std::vector<int> cell_start_, cell_surfels_, cell_of_, fill_;
  std::vector<float> diffs_;
  std::vector<Eigen::Vector3f> positions_kf_;
};

}  // namespace cnnslam::map
