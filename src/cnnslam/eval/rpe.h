#pragma once
// Relative pose error (RPE) as TUM's evaluate_rpe.py with --fixed_delta: pose pairs (i, j) of the estimate
// delta apart, each estimated pose paired with the ground-truth pose nearest in time (skipped when farther
// than twice the median ground-truth interval), error
//   E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)         (Q ground truth, P estimate; Sturm et al. 2012, evo)
// reported as |translation(E)| in metres and the rotation angle of E in degrees.
//
// Pairing copies the script, quirks included, so counts agree with it: j is the estimated pose nearest to
// (index or time of i) + delta, and a pair whose j is the last pose is dropped (that is how the script drops
// pairs running past the end). Unlike the script, pairs are never randomly subsampled (it keeps at most
// 10000 by default).
#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "cnnslam/data/trajectory.h"
#include "cnnslam/eval/stats.h"

namespace cnnslam::eval {

enum class DeltaUnit { Frames, Seconds };
// "frames", "seconds".
std::string toString(DeltaUnit unit);
// Also accepts the script's "f" and "s"; throws cnnslam::Error for anything else.
DeltaUnit parseDeltaUnit(const std::string& name);

// The script itself computes (P_i^-1 P_j)(Q_i^-1 Q_j)^-1, a conjugate of E: the same rotation error but a
// different translation error whenever the rotations disagree. TumScript reproduces its numbers.
enum class RpeErrorForm { Paper, TumScript };

struct RpeOptions {
  double delta = 1.0;  // frames (a positive whole number) or seconds
  DeltaUnit unit = DeltaUnit::Frames;
  // Multiplies the estimate's relative translations (the script's --scale); set it to the ATE Sim3 scale to
  // evaluate a monocular estimate of arbitrary scale.
  double scale = 1.0;
  RpeErrorForm form = RpeErrorForm::Paper;
};

struct RpePair {
  double est_t0_s = 0.0, est_t1_s = 0.0;
  double gt_t0_s = 0.0, gt_t1_s = 0.0;
  double trans_error_m = 0.0;
  double rot_error_deg = 0.0;
};

struct RpeResult {
  RpeOptions options;
  std::size_t num_gt_poses = 0;
  std::size_t num_est_poses = 0;
  ErrorStats trans_m;
  ErrorStats rot_deg;
  // How much the estimate turns per unit the ground truth turns: the least-squares k of log(R_est) ~ k
  // log(R_gt) over the pairs' relative rotations (each in its own first camera's frame). 1 for a right
  // camera model; a focal length 10% too long gives 0.91 for pure rotations (a rotation's flow is f times
  // its angle), 0.92-0.95 on the hand-held renders.
  // NaN when the ground truth does not turn.
  double rotation_scale = std::numeric_limits<double>::quiet_NaN();
  std::vector<RpePair> pairs;

  nlohmann::json toJson(bool per_pair = true) const;
};

// Rotation angle of R in degrees, acos((trace(R) - 1) / 2) with the argument clamped to [-1, 1].
double rotationAngleDeg(const Eigen::Matrix3d& R);

// Throws cnnslam::Error (naming the inputs) for an empty trajectory, fewer than 2 ground-truth poses, a bad
// delta or scale, or when no pair survives (e.g. the timestamps do not overlap).
RpeResult computeRpe(const data::Trajectory& gt, const data::Trajectory& est, const RpeOptions& options = {},
                     const std::string& gt_name = "ground truth", const std::string& est_name = "estimate");

}  // namespace cnnslam::eval
