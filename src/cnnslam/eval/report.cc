#include "cnnslam/eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cnnslam/util/text.h"

namespace cnnslam::eval {

namespace {
using util::formatf;
}  // namespace

std::string formatAteTable(const std::vector<AteResult>& results) {
  std::string out;
  if (results.empty()) return out;
  const AteResult& first = results.front();
  out += formatf("ATE: %zu of %zu estimated poses matched %zu ground-truth poses (max dt %.3f s)\n", first.num_matched,
              first.num_est_poses, first.num_gt_poses, first.max_dt_s);
  out += formatf("%-6s %10s %10s %10s %10s %10s %10s %10s\n", "align", "rmse_m", "mean_m", "median_m", "std_m", "min_m",
              "max_m", "scale");
  for (const AteResult& r : results) {
    const ErrorStats& e = r.error_m;
    out += formatf("%-6s %10.6f %10.6f %10.6f %10.6f %10.6f %10.6f %10.6f\n", toString(r.alignment).c_str(), e.rmse,
                e.mean, e.median, e.stddev, e.min, e.max, r.transform.scale);
  }
  return out;
}

std::string formatRpeTable(const RpeResult& r) {
  std::string out;
  out += formatf("RPE: %zu pairs, delta %g %s, scale %g, %s error form\n", r.pairs.size(), r.options.delta,
              toString(r.options.unit).c_str(), r.options.scale,
              r.options.form == RpeErrorForm::Paper ? "paper" : "tum-script");
  out += formatf("%-11s %10s %10s %10s %10s %10s %10s\n", "", "rmse", "mean", "median", "std", "min", "max");
  const ErrorStats& t = r.trans_m;
  out += formatf("%-11s %10.6f %10.6f %10.6f %10.6f %10.6f %10.6f\n", "trans [m]", t.rmse, t.mean, t.median, t.stddev,
              t.min, t.max);
  const ErrorStats& a = r.rot_deg;
  out += formatf("%-11s %10.6f %10.6f %10.6f %10.6f %10.6f %10.6f\n", "rot [deg]", a.rmse, a.mean, a.median, a.stddev,
                 a.min, a.max);
  if (std::isfinite(r.rotation_scale))
    out += formatf(
        "rotation scale %.4f (degrees the estimate turns per degree of the ground truth; 1 for a right camera "
        "model, far from 1: check the focal length)\n",
        r.rotation_scale);
  return out;
}

std::string formatDepthTable(const std::vector<std::pair<std::string, DepthMetrics>>& rows) {
  std::size_t width = 5;
  for (const auto& [name, m] : rows) width = std::max(width, name.size());
  const int w = static_cast<int>(std::min<std::size_t>(width, 48));
  std::string out = formatf("%-*s %10s %9s %9s %9s %9s %10s\n", w, "frame", "correct_%", "density_%", "abs_rel",
                            "rmse_m", "scale", "valid_px");
  for (const auto& [name, m] : rows)
    out += formatf("%-*s %10.2f %9.2f %9.4f %9.4f %9.4f %10zu\n", w, name.c_str(), 100.0 * m.correctShare(),
                   100.0 * m.density(), m.absRel(), m.rmseM(), m.scale, m.valid_gt_pixels);
  return out;
}

}  // namespace cnnslam::eval
