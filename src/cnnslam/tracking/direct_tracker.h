#pragma once
// Frame-to-key-frame direct photometric tracking (paper Sec. 3.1, after LSD-SLAM): the SE(3) pose of the
// current frame relative to a key-frame minimising eq. (2), r = I_cur(w(p; T)) - (e^a I_ref(p) + b),
// over the key-frame's high-gradient pixels, by weighted Gauss-Newton with Levenberg-Marquardt damping,
// a Huber norm on the variance-normalised residual, and coarse-to-fine over the image pyramid.
// The residual variance is LSD-SLAM's: 2 sigma_I^2 + (dr/drho)^2 var(rho), the key-frame's inverse-depth
// uncertainty propagated through the warp. (a, b) is an affine brightness model (as DSO) with a weak prior.
#include <array>

#include <Eigen/Core>

#include "cnnslam/geometry/se3.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/tracking/reference_frame.h"

namespace cnnslam::tracking {

struct TrackerSettings {
  std::array<int, 6> max_iterations{10, 15, 20, 25, 25, 25};  // per level, finest first
  float huber_k = 1.5f;                   // on the residual divided by its standard deviation
  float image_noise_sigma = 4.0f;         // grey levels; LSD-SLAM's camera pixel noise
  bool estimate_brightness = true;        // affine gain/offset
  double brightness_sigma_a = 0.3;        // prior standard deviation of the log gain
  double brightness_sigma_b = 30.0;       // prior standard deviation of the offset, grey levels
  double convergence_eps = 1e-5;          // stop when the update is this small (rad / relative m)
  double lambda_initial = 0.0;            // LM damping (0 = plain Gauss-Newton until a step fails)
  // Quality thresholds for "lost".
  float min_usable_share = 0.3f;          // share of reference points that project inside with weight > 0.5
  float max_residual_rms = 30.0f;         // grey levels, at the finest level
  double min_hessian_condition = 1e-7;    // min/max eigenvalue ratio of the pose block
};

struct TrackingResult {
  geometry::SE3 T_cur_ref;      // maps key-frame points into the current frame
  float brightness_a = 0.0f;    // I_cur ~= exp(a) I_ref + b
  float brightness_b = 0.0f;
  float usable_share = 0.0f;    // at the finest level
  float residual_rms = 0.0f;    // grey levels, finest level, inliers weighted
  double hessian_condition = 0.0;
  std::array<int, 6> iterations{};  // per level
  int points_used = 0;          // finest level
  bool ok = false;
  const char* failure = "";     // why not ok
};

class DirectTracker {
 public:
  explicit DirectTracker(TrackerSettings settings = {}) : settings_(settings) {}
  const TrackerSettings& settings() const { return settings_; }

  // Tracks `current` (same size and level count as the key-frame's pyramid) against `reference`,
  // starting from T_cur_ref_init (a constant-velocity prediction, say). Never throws on bad image content:
  // an all-black frame, a frame with no overlap or no valid reference depth gives ok = false.
  TrackingResult track(const ReferenceFrame& reference, const image::Pyramid& current,
                       const geometry::SE3& T_cur_ref_init, float a_init = 0.0f, float b_init = 0.0f,
                       int finest_level = 0);

 private:
  struct Normal {
    Eigen::Matrix<double, 8, 8> H;
    Eigen::Matrix<double, 8, 1> g;
    double cost = 0;        // sum of robust weighted squared residuals
    double sq_res = 0;      // sum of weight * r^2 (for rms)
    double weight_sum = 0;
    int inside = 0, good = 0;
  };
  void evaluate(const LevelPoints& pts, const image::PyramidLevel& cur, const LevelIntrinsics& K,
                const Eigen::Matrix3f& R, const Eigen::Vector3f& t, float a, float b, Normal& out) const;

  TrackerSettings settings_;
};

}  // namespace cnnslam::tracking
