#pragma once
// Depth accuracy as CNN-SLAM's Table 1 reports it: the percentage of correct depth, i.e. the share of valid
// ground-truth pixels whose estimate is within 10% of the ground truth. A pixel without an estimate counts as
// wrong, so a sparse method cannot score well by estimating only where it is sure; density says how much of
// the image was estimated, abs-rel and RMSE say how good the estimated part is.
//
// Depth maps are CV_32FC1 metres; 0, negative or non-finite means invalid / no estimate. An estimate of a
// different size is resized to the ground truth's size by nearest neighbour first.
#include <cstddef>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core/mat.hpp>

namespace cnnslam::eval {

struct DepthMetricsOptions {
  double relative_threshold = 0.10;  // |est - gt| / gt <= threshold counts as correct
  // Scale each estimate by median(gt) / median(est) over the pixels having both first, for networks that
  // predict depth only up to scale.
  bool median_scale = false;
};

// Counts and sums, so frames add up exactly; the ratios are computed from them.
struct DepthMetrics {
  std::size_t valid_gt_pixels = 0;   // ground truth valid
  std::size_t estimated_pixels = 0;  // ... and an estimate there
  std::size_t correct_pixels = 0;    // ... and it is within the threshold
  double sum_abs_rel = 0.0;          // sum of |est - gt| / gt over estimated pixels
  double sum_sq_error_m2 = 0.0;      // sum of (est - gt)^2 over estimated pixels
  double scale = 1.0;                // applied to the estimate (median scaling), 1 otherwise

  double correctShare() const;  // correct / valid GT, 0..1 (0 when nothing is valid)
  double density() const;       // estimated / valid GT, 0..1
  double absRel() const;        // mean |est - gt| / gt over estimated pixels (0 when none)
  double rmseM() const;         // RMSE over estimated pixels, metres (0 when none)
  nlohmann::json toJson() const;
};

// Throws cnnslam::Error if a map is empty or not single-channel float.
DepthMetrics computeDepthMetrics(const cv::Mat& est_depth_m, const cv::Mat& gt_depth_m,
                                 const DepthMetricsOptions& options = {});

// Aggregates frames (key-frames) two ways: pixel-weighted totals (every valid GT pixel of every frame
// counts once) and the mean of the per-frame values (every frame counts once).
class DepthMetricsAccumulator {
 public:
  void add(const DepthMetrics& frame);

  std::size_t frames() const { return frames_; }
  const DepthMetrics& total() const { return total_; }
  double meanCorrectShare() const;  // over all frames
  double meanDensity() const;       // over all frames
  double meanAbsRel() const;        // over frames with at least one estimated pixel
  double meanRmseM() const;         // over frames with at least one estimated pixel
  nlohmann::json toJson() const;

 private:
  std::size_t frames_ = 0;
  std::size_t frames_with_estimates_ = 0;
  DepthMetrics total_;
  double sum_correct_share_ = 0.0, sum_density_ = 0.0, sum_abs_rel_ = 0.0, sum_rmse_m_ = 0.0;
};

}  // namespace cnnslam::eval
