#pragma once
// The global model of paper Sec. 3.5: the key-frames' depth maps fused into one set of surfels with
// confidence, colour and a class-probability histogram (map/surfel_fusion.h: Keller et al.'s point-based
// fusion; each element's label is the average over the key-frames that saw it, so single-frame mistakes
// are voted away).
//
// Each key-frame's samples are kept in its own camera frame, so a key-frame moved by the pose graph is
// re-placed by setting its pose; fuse() fuses all key-frames, in the order of their ids, at their current
// poses: the model follows every loop closure and depth correction.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <map>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"
#include "cnnslam/geometry/sim3.h"
#include "cnnslam/map/surfel_fusion.h"

namespace cnnslam::map {

struct ModelPoint {
  Eigen::Vector3f position_w = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal_w = Eigen::Vector3f::Zero();  // unit, towards the cameras
  float radius = 0;       // the surfel's disc radius (map units)
  cv::Vec3b colour_bgr{0, 0, 0};
  float confidence = 0;   // sum over fused pixels of min(1, (max_relative_sigma / (sigma / depth))^2)
  int observations = 0;   // key-frames that saw the element
  int label = -1;         // argmax of the averaged class histogram; -1 without semantics
  float label_probability = 0;
  bool label_consistent = true;  // every observing key-frame's own argmax agreed
};

struct GlobalModelSettings {
  int stride = 2;                   // key-frame pixels taken every stride-th row and column
  double max_relative_sigma = 0.15; // pixels whose sigma / depth is above this are left out (too uncertain)
  // "voxels": the samples of all key-frames averaged per voxel of voxel_pixels sample spacings at the median
  // depth (every key-frame's version of a surface stays where they disagree by more than a voxel);
  // "surfels": fused into surfels (map/surfel_fusion.h): one layer, ghost layers and isolated points removed.
  std::string fusion = "voxels";
  double voxel_pixels = 1.0;
  // Voxels: a point with fewer than this many others within 4 of its radii (its samples' spacing) goes;
  // 0: none. Off by default: on 7-Scenes it takes the points beyond 1 m from 0.39% to 0.10% of the model but
  // its completeness from 56% to 52% (docs/global_model.md).
  int isolated_min_neighbours = 0;
  SurfelSettings surfels;
  // Non-empty: the key-frames' samples (about 0.6 MB a key-frame at 320x240, more with classes) live in an
  // unlinked file in this folder, not in memory, and are read back where they are used (fuse, a depth
  // correction); the file goes with the process, however it ends. The model is the same either way.
  std::filesystem::path spill_dir;
};

struct ModelStats {
  int keyframes = 0;
  std::size_t points = 0;
  std::size_t multi_view_points = 0;    // seen by at least two key-frames
  std::size_t consistent_labels = 0;    // of those, with one label across all their key-frames
  double element_size = 0;              // the voxel size, or the median surfel diameter (map units)
  double sample_spacing = 0;            // the key-frames' median sample spacing (map units)
  SurfelStats fusion;
};

class GlobalModel {
 public:
  // Throws cnnslam::Error when settings.spill_dir is given and no file can be made there, or for an
  // unknown settings.fusion.
  explicit GlobalModel(GlobalModelSettings settings = {});
  ~GlobalModel();
  GlobalModel(GlobalModel&&) noexcept;
  GlobalModel& operator=(GlobalModel&&) noexcept;

  // Adds (or replaces) key-frame `id`: depth / variance (CV_32F, 0 = unknown), colour (CV_8UC3), all at
  // `camera`'s resolution; `class_probabilities` (one CV_32F map per class, same size) may be empty.
  void setKeyframe(int id, const geometry::SE3& T_w_kf, const cv::Mat& depth, const cv::Mat& var, const cv::Mat& bgr,
                   const camera::PinholeCamera& camera, const std::vector<cv::Mat>& class_probabilities = {});
  // Re-places a key-frame (after a pose-graph optimisation): a similarity, since the graph may also correct
  // the scale of a relative-depth key-frame (its points are scaled by S_w_kf.scale()). False for an unknown id.
  bool setKeyframePose(int id, const geometry::Sim3& S_w_kf);
  // Scales a key-frame's points along their rays by factor(u, v), (u, v) their position in its image in
  // [0, 1]^2 (a depth correction found after the key-frame was added). False for an unknown id.
  bool scaleKeyframeDepth(int id, const std::function<float(float u, float v)>& factor);

  std::vector<ModelPoint> fuse(ModelStats* stats = nullptr) const;
  // Each key-frame's samples at its current pose, in the order of their ids (spilled ones read back).
  void forEachKeyframe(
      const std::function<void(int id, const KeyframeGeometry& kf, std::span<const KeyframeSample> samples)>& f) const;
  int numClasses() const { return num_classes_; }
  const GlobalModelSettings& settings() const { return settings_; }
  // Bytes written to the spill file so far (0 without one).
  std::int64_t spillFileBytes() const;
  int keyframes() const { return static_cast<int>(keyframes_.size()); }

 private:
  using Sample = KeyframeSample;
  struct Contribution {
    KeyframeGeometry geometry;    // its pose S_w_kf, and how its samples map to its image
    std::vector<Sample> samples;  // empty when spilled: then `spilled` of them at `offset` in the spill file
    std::vector<float> probabilities;  // num_classes per sample, in sample order
    float footprint = 0;  // the sample spacing at the median depth (its units)
    std::size_t spilled = 0, spilled_probabilities = 0;
    std::int64_t offset = -1;
    std::size_t spill_capacity = 0;  // bytes of its region in the spill file
  };
  class SpillFile;
  std::vector<ModelPoint> fuseVoxels(ModelStats* stats) const;
  double medianSampleSpacing() const;
  std::vector<ModelPoint> fuseSurfels(ModelStats* stats) const;
  // A spilled contribution's samples, and its class probabilities, read back from the spill file.
  void loadSamples(const Contribution& c, std::vector<Sample>& samples) const;
  void loadProbabilities(const Contribution& c, std::vector<float>& probabilities) const;
  // Once a run: the spill file could not take a key-frame, which stays in memory.
  void warnSpillFailed(const char* problem);
  GlobalModelSettings settings_;
  std::map<int, Contribution> keyframes_;
  int num_classes_ = 0;
  std::unique_ptr<SpillFile> spill_;
  bool warned_spill_ = false;
};

}  // namespace cnnslam::map
