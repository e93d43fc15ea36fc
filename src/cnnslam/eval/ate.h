#pragma once
// Absolute trajectory error (ATE), computed the way the field's tools do, so numbers can be compared with
// published tables:
//   - association: TUM's associate.py (greedy nearest timestamps within max_dt_s, each stamp used once);
//   - Alignment::SE3: Horn / Umeyama without scale, as TUM's evaluate_ate.py;
//   - Alignment::Sim3: Umeyama with scale, as `evo_ape --align --correct_scale` (monocular estimates);
//   - Alignment::None: raw positions, as CNN-SLAM's Table 1 reports metric-scale results.
// The error of a pose is the distance between its ground-truth position and the aligned estimate.
#include <Eigen/Core>
#include <cstddef>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "cnnslam/data/trajectory.h"
#include "cnnslam/eval/stats.h"

namespace cnnslam::eval {

enum class Alignment { None, SE3, Sim3 };

// "none", "se3", "sim3".
std::string toString(Alignment alignment);
// Inverse of toString (case-insensitive); throws cnnslam::Error for any other name.
Alignment parseAlignment(const std::string& name);

// The similarity that takes estimated positions into the ground-truth frame: p_gt ~= scale * R * p_est + t.
struct AlignmentTransform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p_est) const { return scale * (R * p_est) + t; }
  nlohmann::json toJson() const;
};

struct AteOptions {
  Alignment alignment = Alignment::SE3;
  double max_dt_s = 0.02;  // associate.py's --max_difference
};

struct AteResult {
  Alignment alignment = Alignment::SE3;
  double max_dt_s = 0.02;
  std::size_t num_gt_poses = 0;
  std::size_t num_est_poses = 0;
  std::size_t num_matched = 0;
  AlignmentTransform transform;
  ErrorStats error_m;  // statistics of the position errors, metres

  // One entry per matched pose, in ground-truth time order (for plots).
  std::vector<double> gt_timestamps_s;
  std::vector<double> est_timestamps_s;
  std::vector<double> pose_errors_m;
  std::vector<Eigen::Vector3d> gt_positions;
  std::vector<Eigen::Vector3d> est_positions_aligned;

  // Summary always; the per-pose arrays (timestamps, errors) only when `per_pose`.
  nlohmann::json toJson(bool per_pose = true) const;
};

// Matched index pairs (gt index, est index), sorted by gt index, as associate.py chooses them.
// Throws cnnslam::Error (naming est_name) when nothing matches or max_dt_s is not positive.
std::vector<std::pair<std::size_t, std::size_t>> associatePoses(const data::Trajectory& gt, const data::Trajectory& est,
                                                                double max_dt_s,
                                                                const std::string& gt_name = "ground truth",
                                                                const std::string& est_name = "estimate");

// Least-squares alignment of paired positions (columns), est onto gt. Needs >= 3 pairs for SE3 / Sim3 and a
// non-degenerate estimate; throws cnnslam::Error (starting with `what`) otherwise.
AlignmentTransform alignPositions(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt, Alignment alignment,
                                  const std::string& what = "estimate");

// gt_name / est_name (usually the file paths) name the inputs in error messages.
AteResult computeAte(const data::Trajectory& gt, const data::Trajectory& est, const AteOptions& options = {},
                     const std::string& gt_name = "ground truth", const std::string& est_name = "estimate");

}  // namespace cnnslam::eval
