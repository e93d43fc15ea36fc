#include "cnnslam/eval/ate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cnnslam/data/association.h"
#include "cnnslam/util/error.h"

namespace cnnslam::eval {

std::string toString(Alignment alignment) {
  switch (alignment) {
    case Alignment::None:
      return "none";
    case Alignment::SE3:
      return "se3";
    case Alignment::Sim3:
      return "sim3";
  }
  return "?";
}

Alignment parseAlignment(const std::string& name) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n == "none") return Alignment::None;
  if (n == "se3") return Alignment::SE3;
  if (n == "sim3") return Alignment::Sim3;
  throw Error("unknown alignment '" + name + "' (expected none, se3 or sim3)");
}

nlohmann::json AlignmentTransform::toJson() const {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({R(r, 0), R(r, 1), R(r, 2)});
  return {{"rotation", rows}, {"translation", {t.x(), t.y(), t.z()}}, {"scale", scale}};
}

nlohmann::json AteResult::toJson(bool per_pose) const {
  nlohmann::json j = {{"metric", "ate"},
                      {"alignment", toString(alignment)},
                      {"max_dt_s", max_dt_s},
                      {"num_gt_poses", num_gt_poses},
                      {"num_est_poses", num_est_poses},
                      {"num_matched", num_matched},
                      {"error_m", error_m.toJson()},
                      {"transform", transform.toJson()}};
  if (per_pose) {
    j["gt_timestamps_s"] = gt_timestamps_s;
    j["est_timestamps_s"] = est_timestamps_s;
    j["pose_errors_m"] = pose_errors_m;
  }
  return j;
}

namespace {
std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}
std::string span(const data::Trajectory& t) {
  return "[" + fmt(t.front().timestamp_s) + ", " + fmt(t.back().timestamp_s) + "] s";
}
}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> associatePoses(const data::Trajectory& gt, const data::Trajectory& est,
                                                                double max_dt_s, const std::string& gt_name,
                                                                const std::string& est_name) {
  if (!(max_dt_s > 0.0) || !std::isfinite(max_dt_s))
    throw Error("max dt must be a positive number of seconds, got " + std::to_string(max_dt_s));
  if (gt.empty()) throw Error(gt_name, "ground-truth trajectory has no poses");
  if (est.empty()) throw Error(est_name, "estimated trajectory has no poses");
  auto matches = data::associateTimestamps(data::timestamps(gt), data::timestamps(est), max_dt_s);
  if (matches.empty())
    throw Error(est_name, "no pose is within " + fmt(max_dt_s) + " s of a ground-truth pose in " + gt_name +
                              " (estimate spans " + span(est) + ", ground truth " + span(gt) +
                              "; do the timestamps overlap?)");
  return matches;
}

AlignmentTransform alignPositions(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt, Alignment alignment,
                                  const std::string& what) {
  AlignmentTransform out;
  if (alignment == Alignment::None) return out;
  const Eigen::Index n = est.cols();
  if (n < 3)
    throw Error(what, "only " + std::to_string(n) + " poses match the ground truth; " + toString(alignment) +
                          " alignment needs at least 3");
  // Zero spread would make Umeyama's scale 0/0 and the rotation arbitrary.
  const Eigen::Vector3d mean = est.rowwise().mean();
  const double spread = (est.colwise() - mean).squaredNorm() / static_cast<double>(n);
  if (!(spread > 1e-24))
    throw Error(what, "all matched estimated positions coincide; " + toString(alignment) + " alignment is undefined");
  const Eigen::Matrix4d T = Eigen::umeyama(est, gt, alignment == Alignment::Sim3);
  out.scale = alignment == Alignment::Sim3 ? T.topLeftCorner<3, 3>().col(0).norm() : 1.0;
  out.R = T.topLeftCorner<3, 3>() / out.scale;
  out.t = T.topRightCorner<3, 1>();
  return out;
}

AteResult computeAte(const data::Trajectory& gt, const data::Trajectory& est, const AteOptions& options,
                     const std::string& gt_name, const std::string& est_name) {
  const auto matches = associatePoses(gt, est, options.max_dt_s, gt_name, est_name);
  const Eigen::Index n = static_cast<Eigen::Index>(matches.size());
  Eigen::Matrix3Xd p_gt(3, n), p_est(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    p_gt.col(k) = gt[matches[static_cast<std::size_t>(k)].first].T_w_c.translation();
    p_est.col(k) = est[matches[static_cast<std::size_t>(k)].second].T_w_c.translation();
  }

  AteResult r;
  r.alignment = options.alignment;
  r.max_dt_s = options.max_dt_s;
  r.num_gt_poses = gt.size();
  r.num_est_poses = est.size();
  r.num_matched = matches.size();
  r.transform = alignPositions(p_est, p_gt, options.alignment, est_name);

  r.gt_timestamps_s.reserve(matches.size());
  r.est_timestamps_s.reserve(matches.size());
  r.pose_errors_m.reserve(matches.size());
  r.gt_positions.reserve(matches.size());
  r.est_positions_aligned.reserve(matches.size());
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto [i_gt, i_est] = matches[static_cast<std::size_t>(k)];
    const Eigen::Vector3d aligned = r.transform.apply(p_est.col(k));
    r.gt_timestamps_s.push_back(gt[i_gt].timestamp_s);
    r.est_timestamps_s.push_back(est[i_est].timestamp_s);
    r.pose_errors_m.push_back((aligned - p_gt.col(k)).norm());
    r.gt_positions.push_back(p_gt.col(k));
    r.est_positions_aligned.push_back(aligned);
  }
  r.error_m = computeErrorStats(r.pose_errors_m);
  // Finite inputs can still overflow (positions of 1e200 m squared): an error, never an inf/nan result.
  if (!std::isfinite(r.error_m.rmse) || !std::isfinite(r.error_m.max) || !r.transform.R.allFinite() || !r.transform.t.allFinite() || !std::isfinite(r.transform.scale))
    throw Error(est_name, "the ATE is not finite against " + gt_name + " (positions too large to square?)");
  return r;
}

}  // namespace cnnslam::eval
