#pragma once
// A key-frame's network depth corrected by sparse depths that several views agree on (the bundle
// adjustment's points, system/keyframe_graph.h): the log ratio of the sparse depths to the network's there
// is fitted by a smooth field (a coarse grid, bilinear, with a smoothness term; robust), and the dense depth
// multiplied by it. A relative network's errors are largely of that kind (a tilted or bent scene, depth
// compressed with distance): a few hundred triangulated points fix much of it; what is finer than the grid
// stays the network's.
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace cnnslam::depth {

struct DepthSample {
  Eigen::Vector2f uv;      // position in the image, [0, 1] x [0, 1] (pixel centre / size)
  float network_depth = 0; // the depth the correction applies to, there
  float depth = 0;         // the better depth, same units
};

struct DepthCorrectionSettings {
  // Cells of the field. On 7-Scenes (PyDNet, 7-Scenes redkitchen, key-frame depth within 10%): 4x3 35%,
  // 8x6 38%, 12x9 41%, 16x12 41%; the refined depth alone 29%.
  int grid_x = 12, grid_y = 9;
  int min_samples = 40;
  double smoothness = 0.5;      // weight of the field's second differences against the samples'
  double huber_log = 0.1;       // robust threshold on the log ratio (10%)
  double max_log_correction = 0.5;  // the field is clamped to this (a factor of 1.65 either way)
  int iterations = 5;           // reweighting rounds
};

class DepthCorrection {
 public:
  // Log-ratio field values at the (grid_x + 1) x (grid_y + 1) nodes, row-major.
  DepthCorrection(int grid_x, int grid_y, Eigen::VectorXd node_log_ratio);
  double logRatio(float u, float v) const;
  // depth (CV_32F, 0 = unknown) multiplied by the field; unknown pixels stay unknown.
  cv::Mat apply(const cv::Mat& depth) const;

 private:
  int gx_, gy_;
  Eigen::VectorXd nodes_;
};

// The correction from the samples, or none if there are too few (samples with a non-positive or
// non-finite depth are skipped).
std::optional<DepthCorrection> fitDepthCorrection(const std::vector<DepthSample>& samples,
                                                  const DepthCorrectionSettings& settings = {});

}  // namespace cnnslam::depth
