#pragma once
// Accuracy and completeness of a reconstructed surface (the global model's points, a mesh's vertices) against a
// reference surface built from a dataset's depth images and ground-truth poses (issue 17, item 5):
//   - the reference: the depth image of every frame_stride-th frame, back-projected with the dataset's camera,
//     placed with its ground-truth pose and voxel-downsampled (one point per occupied voxel: the mean of its
//     points);
//   - accuracy: for each evaluated point, the distance to the nearest reference point (shares within 2 / 5 /
//     10 cm, median, 90th percentile, maximum, share further than 1 m);
//   - completeness: the share of reference points with an evaluated point within 5 cm.
// The points must already be in the ground-truth frame (a run's model: moved by the Sim(3) alignment of its
// trajectory, AlignmentTransform from ate.h).
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "cnnslam/eval/ate.h"

namespace cnnslam::io {
class Dataset;
}

namespace cnnslam::eval {

// Exact nearest-neighbour search over a fixed point set: a k-d tree (median splits on the widest axis, small
// leaves, children visited nearer box first and skipped when their box is no closer than the best so far). A
// uniform grid searched ring by ring costs (distance / cell)^3 cell visits for a point far from the surface, the
// very points the "> 1 m" figure counts; the tree's cost barely depends on the distance.
// Queries allocate nothing and may run concurrently.
class PointIndex {
 public:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  struct Neighbour {
    std::uint32_t index = kNone;  // into the points given to the constructor; kNone when none within the cap
    float distance_m = std::numeric_limits<float>::infinity();
  };

  explicit PointIndex(const std::vector<Eigen::Vector3f>& points);

  // The nearest point closer than max_distance_m (infinity: any), or {kNone, inf}.
  Neighbour nearest(const Eigen::Vector3f& query, float max_distance_m = std::numeric_limits<float>::infinity()) const;
  std::size_t size() const { return points_.size(); }

 private:
  struct Node {
    Eigen::Vector3f lo, hi;            // the tight box of the node's points: it prunes points far off a flat
                                       // surface, where the split planes alone would not (they bound two axes)
    std::uint32_t begin = 0, end = 0;  // the node's points in points_
    std::int32_t left = -1, right = -1;  // -1: a leaf
  };
  std::int32_t build(std::uint32_t begin, std::uint32_t end);
  void search(std::int32_t node, const Eigen::Vector3f& q, float& best_sq, std::uint32_t& best) const;

  std::vector<Eigen::Vector3f> points_;  // reordered so that every node's points are contiguous
  std::vector<std::uint32_t> original_;  // original index of points_[i]
  std::vector<Node> nodes_;
};

// The nearest-point distance of every query (infinity beyond max_distance_m), in parallel (cv::parallel_for_).
std::vector<float> nearestDistances(const PointIndex& index, const std::vector<Eigen::Vector3f>& queries,
                                    float max_distance_m);

// One point per occupied voxel of size voxel_m (cells at multiples of voxel_m): the mean of its points, in
// voxel order (deterministic). Throws cnnslam::Error for a non-positive voxel size.
std::vector<Eigen::Vector3f> voxelDownsample(const std::vector<Eigen::Vector3f>& points, double voxel_m);

struct SurfaceReferenceSettings {
  int frame_stride = 5;       // every frame_stride-th frame, from frame 0
  double voxel_m = 0.02;      // downsampling voxel
  double min_depth_m = 0.1;
  double max_depth_m = 4.0;   // a Kinect's depth beyond ~4 m is coarse (quantisation of several cm) and sparse
  int pixel_stride = 1;       // every pixel_stride-th row and column of each depth image
  // Frames with timestamps outside [from_s, to_s] are left out (a run over part of the dataset).
  double from_s = -std::numeric_limits<double>::infinity();
  double to_s = std::numeric_limits<double>::infinity();
};

struct SurfaceReference {
  std::vector<Eigen::Vector3f> points_w;   // ground-truth world frame
  std::size_t frames_used = 0;             // frames taken that had depth and a ground-truth pose
  std::size_t frames_without_pose = 0;     // taken but without ground truth (7-Scenes marks some): left out
  std::size_t frames_without_depth = 0;
  std::size_t frames_outside_window = 0;   // taken but outside [from_s, to_s]
  std::size_t depth_samples = 0;           // back-projected pixels before downsampling
  SurfaceReferenceSettings settings;

  nlohmann::json toJson() const;
};

// Reads the depth of the selected frames (undistorting the rays when the camera has distortion) and builds the
// reference. Throws cnnslam::Error naming `name` (the dataset's folder) when the dataset has no depth or no
// ground truth, the settings are invalid, or no frame gives a point; a depth image whose size is not the
// camera's is an error naming its frame.
SurfaceReference buildSurfaceReference(const io::Dataset& dataset, const SurfaceReferenceSettings& settings = {},
                                       const std::string& name = "dataset");

struct SurfaceMetricsOptions {
  std::vector<double> within_m = {0.02, 0.05, 0.10};  // accuracy thresholds
  double far_m = 1.0;                                 // "points further than this"
  double completeness_m = 0.05;
  // Nearest-reference distances are searched up to this; a point with none closer counts as ">= cap" (its
  // distance is taken as the cap in the median / percentile / maximum). Must be at least far_m and every
  // threshold.
  double search_cap_m = 2.0;
};

struct SurfaceMetrics {
  std::size_t points = 0;            // evaluated points (the model's, a mesh's vertices)
  std::size_t reference_points = 0;
  std::vector<double> within_m;      // the thresholds, as in the options
  std::vector<double> within_share;  // share of points with a reference point within within_m[i]
  double median_m = 0, p90_m = 0, max_m = 0;  // nearest-reference distance; == search_cap_m means ">= cap"
  double far_m = 1.0;
  double far_share = 0;              // share of points further than far_m from the reference
  std::size_t beyond_cap = 0;        // points with no reference point within search_cap_m
  double search_cap_m = 2.0;
  double completeness_m = 0.05;
  double completeness_share = 0;     // share of reference points with a point within completeness_m
  double seconds = 0;                // time taken (index building and searches)

  bool atCap(double distance_m) const { return distance_m >= search_cap_m; }
  nlohmann::json toJson() const;
};

// Both sets in the same frame, metres. Throws cnnslam::Error (naming points_name / reference_name) when either
// is empty or holds a non-finite point, or the options are inconsistent.
SurfaceMetrics compareToSurface(const std::vector<Eigen::Vector3f>& points_w,
                                const std::vector<Eigen::Vector3f>& reference_w,
                                const SurfaceMetricsOptions& options = {}, const std::string& points_name = "model",
                                const std::string& reference_name = "reference");

// p_gt = scale * R * p + t for every point (a run's model into the ground-truth frame).
std::vector<Eigen::Vector3f> transformPoints(const std::vector<Eigen::Vector3f>& points,
                                             const AlignmentTransform& transform);

// A few lines for the terminal: counts, then the accuracy and completeness figures (">= " marks capped values).
std::string formatSurfaceTable(const SurfaceMetrics& m);

}  // namespace cnnslam::eval
