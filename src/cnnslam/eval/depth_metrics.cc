#include "cnnslam/eval/depth_metrics.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "cnnslam/util/error.h"

namespace cnnslam::eval {

namespace {
inline bool valid(float d) { return std::isfinite(d) && d > 0.0f; }

double ratio(double a, std::size_t b) { return b == 0 ? 0.0 : a / static_cast<double>(b); }

void checkDepth(const cv::Mat& m, const char* what) {
  if (m.empty()) throw Error(std::string(what) + " depth map is empty");
  if (m.type() != CV_32FC1)
    throw Error(std::string(what) + " depth map must be single-channel float metres (CV_32FC1)");
}

double medianOf(std::vector<float>& v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
  return m;
}
}  // namespace

double DepthMetrics::correctShare() const { return ratio(static_cast<double>(correct_pixels), valid_gt_pixels); }
double DepthMetrics::density() const { return ratio(static_cast<double>(estimated_pixels), valid_gt_pixels); }
double DepthMetrics::absRel() const { return ratio(sum_abs_rel, estimated_pixels); }
double DepthMetrics::rmseM() const { return std::sqrt(ratio(sum_sq_error_m2, estimated_pixels)); }

nlohmann::json DepthMetrics::toJson() const {
  return {{"valid_gt_pixels", valid_gt_pixels},
          {"estimated_pixels", estimated_pixels},
          {"correct_pixels", correct_pixels},
          {"correct_share", correctShare()},
          {"density", density()},
          {"abs_rel", absRel()},
          {"rmse_m", rmseM()},
          {"scale", scale}};
}

DepthMetrics computeDepthMetrics(const cv::Mat& est_depth_m, const cv::Mat& gt_depth_m,
                                 const DepthMetricsOptions& options) {
  checkDepth(est_depth_m, "estimated");
  checkDepth(gt_depth_m, "ground-truth");
  if (!(options.relative_threshold > 0.0)) throw Error("depth accuracy threshold must be positive");
  cv::Mat est = est_depth_m;
  if (est.size() != gt_depth_m.size()) cv::resize(est_depth_m, est, gt_depth_m.size(), 0, 0, cv::INTER_NEAREST);

  DepthMetrics m;
  if (options.median_scale) {
    std::vector<float> g, e;
    for (int y = 0; y < gt_depth_m.rows; ++y) {
      const float* gr = gt_depth_m.ptr<float>(y);
      const float* er = est.ptr<float>(y);
      for (int x = 0; x < gt_depth_m.cols; ++x)
        if (valid(gr[x]) && valid(er[x])) {
          g.push_back(gr[x]);
          e.push_back(er[x]);
        }
    }
    if (!g.empty()) m.scale = medianOf(g) / medianOf(e);
  }

  const double s = m.scale;
  const double thr = options.relative_threshold;
  for (int y = 0; y < gt_depth_m.rows; ++y) {
    const float* gr = gt_depth_m.ptr<float>(y);
    const float* er = est.ptr<float>(y);
    for (int x = 0; x < gt_depth_m.cols; ++x) {
      if (!valid(gr[x])) continue;
      ++m.valid_gt_pixels;
      if (!valid(er[x])) continue;
      ++m.estimated_pixels;
      const double g = gr[x];
      const double err = s * er[x] - g;
      const double rel = std::abs(err) / g;
      m.sum_abs_rel += rel;
      m.sum_sq_error_m2 += err * err;
      if (rel <= thr) ++m.correct_pixels;
    }
  }
  return m;
}

void DepthMetricsAccumulator::add(const DepthMetrics& f) {
  ++frames_;
  total_.valid_gt_pixels += f.valid_gt_pixels;
  total_.estimated_pixels += f.estimated_pixels;
  total_.correct_pixels += f.correct_pixels;
  total_.sum_abs_rel += f.sum_abs_rel;
  total_.sum_sq_error_m2 += f.sum_sq_error_m2;
  total_.scale = 1.0;  // per-frame scales do not combine into one
  sum_correct_share_ += f.correctShare();
  sum_density_ += f.density();
  if (f.estimated_pixels > 0) {
    ++frames_with_estimates_;
    sum_abs_rel_ += f.absRel();
    sum_rmse_m_ += f.rmseM();
  }
}

double DepthMetricsAccumulator::meanCorrectShare() const { return ratio(sum_correct_share_, frames_); }
double DepthMetricsAccumulator::meanDensity() const { return ratio(sum_density_, frames_); }
double DepthMetricsAccumulator::meanAbsRel() const { return ratio(sum_abs_rel_, frames_with_estimates_); }
double DepthMetricsAccumulator::meanRmseM() const { return ratio(sum_rmse_m_, frames_with_estimates_); }

nlohmann::json DepthMetricsAccumulator::toJson() const {
  nlohmann::json pixel = total_.toJson();
  pixel.erase("scale");
  return {{"frames", frames_},
          {"pixel_weighted", pixel},
          {"frame_mean",
           {{"correct_share", meanCorrectShare()},
            {"density", meanDensity()},
            {"abs_rel", meanAbsRel()},
            {"rmse_m", meanRmseM()}}}};
}

}  // namespace cnnslam::eval
