// Cost of the evaluation metrics: ATE (association + alignment) and RPE for trajectories of several lengths,
// and depth accuracy for one 640x480 frame. Evaluation runs offline, so this only guards against something
// accidentally quadratic. Prints a table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "cnnslam/eval/ate.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/eval/rpe.h"

namespace {
using Clock = std::chrono::steady_clock;

template <typename F>
double medianMs(int reps, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto start = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

cnnslam::data::Trajectory loop(int n, double jitter_s, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> j(-jitter_s, jitter_s);
  cnnslam::data::Trajectory t;
  for (int i = 0; i < n; ++i) {
    const double s = 2.0 * M_PI * i / n;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(s, Eigen::Vector3d::UnitY()));
    t.push_back({i / 30.0 + j(rng),
                 cnnslam::geometry::SE3(q, Eigen::Vector3d(std::cos(s), 0.1 * std::sin(5 * s), std::sin(s)))});
  }
  return t;
}
}  // namespace

int main() {
  using namespace cnnslam::eval;
  std::printf("%-8s %12s %12s %12s %12s\n", "poses", "ate_none_ms", "ate_se3_ms", "ate_sim3_ms", "rpe_ms");
  for (int n : {600, 10000, 100000}) {
    const auto gt = loop(n, 0.0, 1);
    const auto est = loop(n, 0.008, 2);
    const int reps = n > 20000 ? 3 : 10;
    const double none = medianMs(reps, [&] { computeAte(gt, est, {Alignment::None}); });
    const double se3 = medianMs(reps, [&] { computeAte(gt, est, {Alignment::SE3}); });
    const double sim3 = medianMs(reps, [&] { computeAte(gt, est, {Alignment::Sim3}); });
    const double rpe = medianMs(reps, [&] { computeRpe(gt, est, {1, DeltaUnit::Frames}); });
    std::printf("%-8d %12.3f %12.3f %12.3f %12.3f\n", n, none, se3, sim3, rpe);
  }
  cv::Mat gt(480, 640, CV_32F), est(480, 640, CV_32F);
  cv::randu(gt, 0.5, 4.0);
  cv::randu(est, 0.5, 4.0);
  DepthMetricsOptions scaled;
  scaled.median_scale = true;
  std::printf("\ndepth metrics 640x480: %.3f ms, with median scaling %.3f ms\n",
              medianMs(20, [&] { computeDepthMetrics(est, gt); }),
              medianMs(20, [&] { computeDepthMetrics(est, gt, scaled); }));
  return 0;
}
