#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include <opencv2/core.hpp>

#include "cnnslam/cnn/simulated_depth.h"
#include "cnnslam/util/error.h"

namespace cnnslam::cnn {
namespace {

// A 160x120 scene: a wall at 3 m with a box at 1 m in the middle, and a hole (invalid) in a corner.
cv::Mat exactDepth() {
  cv::Mat d(120, 160, CV_32FC1, cv::Scalar(3.0f));
  d(cv::Rect(60, 40, 40, 40)).setTo(1.0f);
  d(cv::Rect(0, 0, 10, 10)).setTo(0.0f);
  return d;
}

double medianRatio(const cv::Mat& est, const cv::Mat& gt) {
  std::vector<float> r;
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x)
      if (gt.at<float>(y, x) > 0 && est.at<float>(y, x) > 0) r.push_back(est.at<float>(y, x) / gt.at<float>(y, x));
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  return r[r.size() / 2];
}

TEST(SimulatedDepth, AppliesTheRequestedGlobalScale) {
  SimulatedDepthSettings s;
  s.global_scale = 1.25;
  const SimulatedDepthNetwork sim(s);
  const cv::Mat gt = exactDepth();
  const DepthPrediction p = sim.predict(gt, 7);
  EXPECT_TRUE(p.metric);
  EXPECT_NEAR(medianRatio(p.depth_m, gt), 1.25, 0.0125);
  // The hole stays invalid.
  EXPECT_EQ(p.depth_m.at<float>(2, 2), 0.0f);
  EXPECT_GT(p.depth_m.at<float>(60, 30), 0.0f);
}

TEST(SimulatedDepth, ARelativeOneIsFlaggedSoButPredictsTheSame) {
  SimulatedDepthSettings s;
  s.relative = true;
  const cv::Mat gt = exactDepth();
  const DepthPrediction rel = SimulatedDepthNetwork(s).predict(gt, 7);
  const DepthPrediction met = SimulatedDepthNetwork(SimulatedDepthSettings{}).predict(gt, 7);
  EXPECT_FALSE(rel.metric);
  EXPECT_TRUE(met.metric);
  EXPECT_EQ(cv::norm(rel.depth_m, met.depth_m, cv::NORM_INF), 0.0);
}

TEST(SimulatedDepth, BlursDepthBordersAndAddsSmoothBias) {
  SimulatedDepthSettings s;
  s.noise_relative = 0.0;
  s.bias_amplitude = 0.0;
  s.blur_sigma_px = 4.0;
  const cv::Mat gt = exactDepth();
  const cv::Mat blurred = SimulatedDepthNetwork(s).predict(gt, 0).depth_m;
  // At the box border the depth is between the box and the wall; far from it, unchanged.
  const float edge = blurred.at<float>(60, 60);
  EXPECT_GT(edge, 1.3f);
  EXPECT_LT(edge, 2.7f);
  EXPECT_NEAR(blurred.at<float>(60, 80), 1.0f, 1e-3);
  EXPECT_NEAR(blurred.at<float>(100, 140), 3.0f, 1e-3);
  // The bias alone: smooth (neighbours differ little) and within its amplitude.
  s.blur_sigma_px = 0.0;
  s.bias_amplitude = 0.03;
  const cv::Mat biased = SimulatedDepthNetwork(s).predict(gt, 0).depth_m;
  cv::Mat ratio;
  cv::divide(biased, cv::max(gt, 1e-6f), ratio);
  double lo = 0, hi = 0;
  cv::minMaxLoc(ratio(cv::Rect(20, 20, 120, 80)), &lo, &hi);
  EXPECT_GT(hi - lo, 0.005);   // there is a bias
  EXPECT_LT(hi - lo, 0.0601);  // peak-to-peak at most twice the amplitude
  EXPECT_LT(std::abs(ratio.at<float>(50, 50) - ratio.at<float>(50, 51)), 0.002);
}

TEST(SimulatedDepth, IsDeterministicPerSeedAndFrame) {
  const cv::Mat gt = exactDepth();
  const SimulatedDepthNetwork a{SimulatedDepthSettings{}}, b{SimulatedDepthSettings{}};
  EXPECT_EQ(cv::norm(a.predict(gt, 3).depth_m, b.predict(gt, 3).depth_m, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.predict(gt, 3).depth_m, a.predict(gt, 4).depth_m, cv::NORM_INF), 0.0);
  SimulatedDepthSettings other;
  other.seed = 2;
  EXPECT_GT(cv::norm(a.predict(gt, 3).depth_m, SimulatedDepthNetwork(other).predict(gt, 3).depth_m, cv::NORM_INF), 0.0);
  SimulatedDepthSettings bad;
  bad.global_scale = 0;
  EXPECT_THROW(SimulatedDepthNetwork{bad}, Error);
}

// The scene's error is the same for one world point from every view (unlike the frame's bias): a wall 3 m
// away seen from two cameras 0.3 m apart, every other error off.
TEST(SimulatedDepth, TheScenesErrorIsTheSameFromEveryView) {
  SimulatedDepthSettings s;
  s.blur_sigma_px = 0;
  s.bias_amplitude = 0;
  s.noise_relative = 0;
  s.scene_bias_amplitude = 0.15;
  const SimulatedDepthNetwork sim(s);
  const camera::PinholeCamera cam(160, 120, 120, 120, 79.5, 59.5);
  const cv::Mat wall(120, 160, CV_32FC1, cv::Scalar(3.0f));
  const geometry::SE3 T_w_a, T_w_b(geometry::SO3(), Eigen::Vector3d(0.3, 0, 0));
  EXPECT_THROW(sim.predict(wall, 0), Error) << "the scene's error needs the pose";
  const cv::Mat a = sim.predict(wall, 0, &cam, &T_w_a).depth_m, b = sim.predict(wall, 1, &cam, &T_w_b).depth_m;
  // Pixel x in b sees the world point that pixel x + 0.3 * fx / 3 = x + 12 sees in a.
  double most = 0, spread = 0;
  for (int y = 0; y < 120; y += 7)
    for (int x = 0; x + 12 < 160; x += 5) {
      most = std::max(most, std::abs(b.at<float>(y, x) - a.at<float>(y, x + 12)) / 3.0);
      spread = std::max(spread, std::abs(a.at<float>(y, x) / 3.0 - 1.0));
    }
  EXPECT_LT(most, 1e-4);
  EXPECT_GT(spread, 0.02) << "there is an error to compare";
  EXPECT_LE(spread, 0.15 + 1e-6);
}

}  // namespace
}  // namespace cnnslam::cnn
