#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/util/error.h"

namespace cnnslam::eval {
namespace {

// A 40x30 ground truth with depths 1..4 m varying across the image.
cv::Mat makeGt() {
  cv::Mat gt(30, 40, CV_32F);
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) gt.at<float>(y, x) = 1.0f + 3.0f * x / (gt.cols - 1);
  return gt;
}

TEST(DepthMetrics, IdenticalMapsArePerfect) {
  const cv::Mat gt = makeGt();
  const DepthMetrics m = computeDepthMetrics(gt, gt);
  EXPECT_EQ(m.valid_gt_pixels, 1200u);
  EXPECT_EQ(m.estimated_pixels, 1200u);
  EXPECT_DOUBLE_EQ(m.correctShare(), 1.0);
  EXPECT_DOUBLE_EQ(m.density(), 1.0);
  EXPECT_DOUBLE_EQ(m.absRel(), 0.0);
  EXPECT_DOUBLE_EQ(m.rmseM(), 0.0);
}

TEST(DepthMetrics, HalfThePixelsOffByTwentyPercent) {
  const cv::Mat gt = makeGt();
  cv::Mat est = gt.clone();
  est.rowRange(0, 15) *= 1.2;
  const DepthMetrics m = computeDepthMetrics(est, gt);
  EXPECT_DOUBLE_EQ(m.correctShare(), 0.5);
  EXPECT_DOUBLE_EQ(m.density(), 1.0);
  EXPECT_NEAR(m.absRel(), 0.1, 1e-6);
  double sum_sq = 0;
  for (int y = 0; y < 15; ++y)
    for (int x = 0; x < 40; ++x) sum_sq += std::pow(0.2 * gt.at<float>(y, x), 2);
  EXPECT_NEAR(m.rmseM(), std::sqrt(sum_sq / 1200), 1e-6);
}

TEST(DepthMetrics, MissingEstimatesCountAsWrong) {
  const cv::Mat gt = makeGt();
  cv::Mat est = gt.clone();
  est.colRange(0, 10).setTo(0.0f);                                  // a quarter: no estimate
  est.at<float>(20, 20) = std::numeric_limits<float>::quiet_NaN();  // and one more
  const DepthMetrics m = computeDepthMetrics(est, gt);
  EXPECT_EQ(m.estimated_pixels, 899u);
  EXPECT_EQ(m.correct_pixels, 899u);
  EXPECT_DOUBLE_EQ(m.correctShare(), 899.0 / 1200);
  EXPECT_DOUBLE_EQ(m.density(), 899.0 / 1200);
  EXPECT_DOUBLE_EQ(m.absRel(), 0.0);  // over estimated pixels only
}

TEST(DepthMetrics, InvalidGroundTruthIsIgnored) {
  cv::Mat gt = makeGt();
  gt.rowRange(0, 10).setTo(0.0f);
  gt.at<float>(15, 0) = std::numeric_limits<float>::infinity();
  gt.at<float>(15, 1) = std::numeric_limits<float>::quiet_NaN();
  gt.at<float>(15, 2) = -1.0f;
  cv::Mat est = makeGt() * 3.0;  // all wrong where ground truth is valid
  const DepthMetrics m = computeDepthMetrics(est, gt);
  EXPECT_EQ(m.valid_gt_pixels, 800u - 3u);
  EXPECT_EQ(m.correct_pixels, 0u);
  EXPECT_NEAR(m.absRel(), 2.0, 1e-6);
}

TEST(DepthMetrics, ThresholdIsRelative) {
  const cv::Mat gt(10, 10, CV_32F, cv::Scalar(2.0f));
  auto share = [&](float factor) {
    return computeDepthMetrics(cv::Mat(gt.size(), CV_32F, cv::Scalar(2.0f * factor)), gt).correctShare();
  };
  EXPECT_DOUBLE_EQ(share(1.05f), 1.0);
  EXPECT_DOUBLE_EQ(share(0.91f), 1.0);
  EXPECT_DOUBLE_EQ(share(1.11f), 0.0);
  EXPECT_DOUBLE_EQ(share(0.89f), 0.0);
  DepthMetricsOptions strict;
  strict.relative_threshold = 0.01;
  EXPECT_DOUBLE_EQ(computeDepthMetrics(cv::Mat(gt.size(), CV_32F, cv::Scalar(2.1f)), gt, strict).correctShare(), 0.0);
}

TEST(DepthMetrics, SmallerEstimateIsResizedByNearestNeighbour) {
  const cv::Mat gt(40, 60, CV_32F, cv::Scalar(1.5f));
  cv::Mat est(20, 30, CV_32F, cv::Scalar(1.5f));
  est.colRange(0, 15).setTo(0.0f);  // left half missing
  const DepthMetrics m = computeDepthMetrics(est, gt);
  EXPECT_EQ(m.valid_gt_pixels, 2400u);
  EXPECT_DOUBLE_EQ(m.density(), 0.5);
  EXPECT_DOUBLE_EQ(m.correctShare(), 0.5);
}

TEST(DepthMetrics, MedianScalingRescuesAnUpToScaleEstimate) {
  const cv::Mat gt = makeGt();
  const cv::Mat est = gt * 0.25;
  EXPECT_DOUBLE_EQ(computeDepthMetrics(est, gt).correctShare(), 0.0);
  DepthMetricsOptions o;
  o.median_scale = true;
  const DepthMetrics m = computeDepthMetrics(est, gt, o);
  EXPECT_NEAR(m.scale, 4.0, 1e-6);
  EXPECT_DOUBLE_EQ(m.correctShare(), 1.0);
  EXPECT_NEAR(m.absRel(), 0.0, 1e-6);
}

TEST(DepthMetrics, AccumulatorWeightsPixelsAndFrames) {
  DepthMetricsAccumulator acc;
  DepthMetrics a;  // small frame, all correct
  a.valid_gt_pixels = a.estimated_pixels = a.correct_pixels = 100;
  DepthMetrics b;  // large frame, estimated everywhere, nothing correct, abs-rel 0.5
  b.valid_gt_pixels = b.estimated_pixels = 300;
  b.sum_abs_rel = 150;
  b.sum_sq_error_m2 = 300 * 0.25;
  DepthMetrics c;  // frame without any estimate
  c.valid_gt_pixels = 100;
  acc.add(a);
  acc.add(b);
  acc.add(c);
  EXPECT_EQ(acc.frames(), 3u);
  EXPECT_DOUBLE_EQ(acc.total().correctShare(), 100.0 / 500);
  EXPECT_DOUBLE_EQ(acc.total().density(), 400.0 / 500);
  EXPECT_DOUBLE_EQ(acc.total().absRel(), 150.0 / 400);
  EXPECT_DOUBLE_EQ(acc.meanCorrectShare(), 1.0 / 3);
  EXPECT_DOUBLE_EQ(acc.meanDensity(), 2.0 / 3);
  EXPECT_DOUBLE_EQ(acc.meanAbsRel(), 0.25);  // frames with estimates only
  EXPECT_DOUBLE_EQ(acc.meanRmseM(), 0.25);
  const nlohmann::json j = acc.toJson();
  EXPECT_EQ(j["frames"], 3);
  EXPECT_DOUBLE_EQ(j["pixel_weighted"]["correct_share"].get<double>(), 0.2);
}

TEST(DepthMetrics, BadMapsThrow) {
  const cv::Mat gt = makeGt();
  EXPECT_THROW(computeDepthMetrics(cv::Mat(), gt), Error);
  EXPECT_THROW(computeDepthMetrics(gt, cv::Mat()), Error);
  cv::Mat u16;
  gt.convertTo(u16, CV_16U);
  EXPECT_THROW(computeDepthMetrics(u16, gt), Error);
  EXPECT_THROW(computeDepthMetrics(cv::Mat(gt.size(), CV_32FC3), gt), Error);
}

}  // namespace
}  // namespace cnnslam::eval
