#pragma once
// A key-frame's depth corrected by sparse depths that several views agree on (the bundle adjustment's
// points, system/keyframe_graph.h): the log ratio of the sparse depths to the dense depth there is fitted by
// a smooth field (a coarse grid, bilinear, with a smoothness term; robust), and the dense depth multiplied by
// it. A relative network's errors are largely of that kind (a tilted or bent scene, depth compressed with
// distance): a few hundred triangulated points fix much of it; what is finer than the grid stays.
//
// Which dense depth: the key-frame's refined depth, or the network's own. On 7-Scenes the frame-wise stereo
// adds errors finer than any smooth field (a 12x9 field fitted to the Kinect depth itself brings the network's
// depth to 80-89% within 10%, the refined depth to 50-79%); on sharp renders it removes the network's. So
// both are fitted, and the one the points agree with better is kept (fitDepthCorrectionOnBest).
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace cnnslam::depth {

struct DepthSample {
  Eigen::Vector2f uv;      // position in the image, [0, 1] x [0, 1] (pixel centre / size)
  float base_depth = 0;    // the dense depth the correction applies to, there
  float depth = 0;         // the better depth, same units
};

struct DepthCorrectionSettings {
  // Cells of the field. On 7-Scenes (PyDNet, 7-Scenes redkitchen, key-frame depth within 10%, the field on
  // the refined depth): 4x3 35%, 8x6 38%, 12x9 41%, 16x12 41%; the refined depth alone 29%.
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
  // How well the corrected depth meets the samples: the median of |log(depth / (corrected base_depth))|
  // over the usable ones (infinity if none).
  double medianAbsLogResidual(const std::vector<DepthSample>& samples) const;

 private:
  int gx_, gy_;
  Eigen::VectorXd nodes_;
};

// The correction from the samples, or none if there are too few (samples with a non-positive or
// non-finite depth are skipped).
std::optional<DepthCorrection> fitDepthCorrection(const std::vector<DepthSample>& samples,
                                                  const DepthCorrectionSettings& settings = {});

// The dense depth a correction applies to.
enum class CorrectionBase { Refined, Network };

struct ChosenCorrection {
  DepthCorrection correction;
  CorrectionBase base = CorrectionBase::Refined;
  // Each fit's median residual on held-out points (two-fold; infinity: too few samples to fit a half).
  double residual_refined = 0, residual_network = 0;
};

// The same points' depths against the refined depth and against the network's (`on_network` may be empty:
// no network depth, as with a depth sensor). Of four candidates, either depth corrected by a fit or as it
// is, the one that meets points it was not fitted to best (two-fold held-out median residual), so that a
// correction is applied only where it predicts the points better than none: a key-frame's depth is never
// made worse than the better of its two by a fit to noise. The refined depth as it is (what the key-frame
// has without a correction) is replaced only by a candidate the points prefer beyond chance (a sign test over
// the points both judge), the best such: a smaller median alone can be the luck of the points. None: the
// refined depth as it is (or too few samples for any fit); the network's as it is: the identity on it.
std::optional<ChosenCorrection> fitDepthCorrectionOnBest(const std::vector<DepthSample>& on_refined,
                                                         const std::vector<DepthSample>& on_network,
                                                         const DepthCorrectionSettings& settings = {});

}  // namespace cnnslam::depth
