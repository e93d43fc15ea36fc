#include "cnnslam/eval/rpe.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>

#include "cnnslam/util/error.h"

namespace cnnslam::eval {

std::string toString(DeltaUnit unit) { return unit == DeltaUnit::Frames ? "frames" : "seconds"; }

DeltaUnit parseDeltaUnit(const std::string& name) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n == "frames" || n == "frame" || n == "f") return DeltaUnit::Frames;
  if (n == "seconds" || n == "second" || n == "s") return DeltaUnit::Seconds;
  throw Error("unknown delta unit '" + name + "' (expected frames or seconds)");
}

double rotationAngleDeg(const Eigen::Matrix3d& R) {
  const double c = std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

nlohmann::json RpeResult::toJson(bool per_pair) const {
  nlohmann::json j = {{"metric", "rpe"},
                      {"delta", options.delta},
                      {"delta_unit", toString(options.unit)},
                      {"scale", options.scale},
                      {"error_form", options.form == RpeErrorForm::Paper ? "paper" : "tum-script"},
                      {"num_gt_poses", num_gt_poses},
                      {"num_est_poses", num_est_poses},
                      {"num_pairs", pairs.size()},
                      {"trans_m", trans_m.toJson()},
                      {"rot_deg", rot_deg.toJson()}};
  if (std::isfinite(rotation_scale)) j["rotation_scale"] = rotation_scale;
  if (per_pair) {
    nlohmann::json list = nlohmann::json::array();
    for (const RpePair& p : pairs)
      list.push_back({{"est_t0_s", p.est_t0_s},
                      {"est_t1_s", p.est_t1_s},
                      {"gt_t0_s", p.gt_t0_s},
                      {"gt_t1_s", p.gt_t1_s},
                      {"trans_error_m", p.trans_error_m},
                      {"rot_error_deg", p.rot_error_deg}});
    j["pairs"] = std::move(list);
  }
  return j;
}

namespace {
// Index of the element of the sorted `v` nearest to x (the earlier one on a tie).
std::size_t nearestIndex(const std::vector<double>& v, double x) {
  const auto it = std::lower_bound(v.begin(), v.end(), x);
  if (it == v.begin()) return 0;
  if (it == v.end()) return v.size() - 1;
  const std::size_t hi = static_cast<std::size_t>(it - v.begin());
  return (x - v[hi - 1] <= v[hi] - x) ? hi - 1 : hi;
}

std::vector<double> stampsOf(const data::Trajectory& t) {
  std::vector<double> s;
  s.reserve(t.size());
  for (const auto& p : t) s.push_back(p.timestamp_s);
  return s;
}
}  // namespace

RpeResult computeRpe(const data::Trajectory& gt, const data::Trajectory& est, const RpeOptions& options,
                     const std::string& gt_name, const std::string& est_name) {
  if (gt.size() < 2) throw Error(gt_name, "RPE needs at least 2 ground-truth poses, got " + std::to_string(gt.size()));
  if (est.size() < 2) throw Error(est_name, "RPE needs at least 2 estimated poses, got " + std::to_string(est.size()));
  if (!(options.delta > 0.0) || !std::isfinite(options.delta))
    throw Error("RPE delta must be positive, got " + std::to_string(options.delta));
  if (options.unit == DeltaUnit::Frames && options.delta != std::floor(options.delta))
    throw Error("RPE delta in frames must be a whole number, got " + std::to_string(options.delta));
  if (!(options.scale > 0.0) || !std::isfinite(options.scale))
    throw Error("RPE scale must be positive, got " + std::to_string(options.scale));

  const std::vector<double> gt_stamps = stampsOf(gt);
  const std::vector<double> est_stamps = stampsOf(est);
  const std::size_t n = est.size();

  // The script's tolerance for pairing an estimated pose with ground truth: twice the median GT interval.
  std::vector<double> intervals(gt_stamps.size() - 1);
  for (std::size_t k = 0; k + 1 < gt_stamps.size(); ++k) intervals[k] = gt_stamps[k + 1] - gt_stamps[k];
  const double max_gt_dt_s = 2.0 * computeErrorStats(intervals).median;

  RpeResult r;
  r.options = options;
  r.num_gt_poses = gt.size();
  r.num_est_poses = est.size();
  std::vector<double> trans, rot;
  double turn_cross = 0, turn_gt = 0;  // sums of log(R_est) . log(R_gt) and |log(R_gt)|^2
  // In frames, a delta longer than the trajectory pairs nothing (and must not reach the cast: undefined).
  const std::size_t frames_apart =
      options.delta >= static_cast<double>(n) ? n : static_cast<std::size_t>(options.delta);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = options.unit == DeltaUnit::Frames
                              ? std::min(n - 1, i + frames_apart)
                              : nearestIndex(est_stamps, est_stamps[i] + options.delta);
    if (j == n - 1) continue;
    const std::size_t g0 = nearestIndex(gt_stamps, est_stamps[i]);
    const std::size_t g1 = nearestIndex(gt_stamps, est_stamps[j]);
    if (std::abs(gt_stamps[g0] - est_stamps[i]) > max_gt_dt_s || std::abs(gt_stamps[g1] - est_stamps[j]) > max_gt_dt_s)
      continue;
    const geometry::SE3 dQ = gt[g0].T_w_c.inverse() * gt[g1].T_w_c;
    geometry::SE3 dP = est[i].T_w_c.inverse() * est[j].T_w_c;
    dP.translation() *= options.scale;
    const geometry::SE3 E = options.form == RpeErrorForm::Paper ? dQ.inverse() * dP : dP * dQ.inverse();
    RpePair p;
    p.est_t0_s = est_stamps[i];
    p.est_t1_s = est_stamps[j];
    p.gt_t0_s = gt_stamps[g0];
    p.gt_t1_s = gt_stamps[g1];
    p.trans_error_m = E.translation().norm();
    p.rot_error_deg = rotationAngleDeg(E.rotationMatrix());
    r.pairs.push_back(p);
    trans.push_back(p.trans_error_m);
    rot.push_back(p.rot_error_deg);
    const Eigen::Vector3d w_gt = dQ.so3().log(), w_est = dP.so3().log();
    turn_cross += w_est.dot(w_gt);
    turn_gt += w_gt.squaredNorm();
  }
  if (r.pairs.empty())
    throw Error(est_name, "no pose pair " + std::to_string(options.delta) + " " + toString(options.unit) +
                              " apart has ground truth in " + gt_name +
                              " (do the timestamps overlap? is delta shorter than the trajectory?)");
  r.trans_m = computeErrorStats(trans);
  r.rot_deg = computeErrorStats(rot);
  r.rotation_scale = turn_gt > 0 ? turn_cross / turn_gt : std::numeric_limits<double>::quiet_NaN();
  return r;
}

}  // namespace cnnslam::eval
