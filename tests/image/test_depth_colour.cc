// The depth picture: unknown pixels black, near and far at the two ends of the turbo scale, outliers clipped.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "cnnslam/image/depth_colour.h"

using namespace cnnslam;

TEST(DepthColour, UnknownIsBlackAndNearAndFarAreTheScalesEnds) {
  cv::Mat d(10, 100, CV_32F);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) d.at<float>(y, x) = 1.0f + 0.01f * x;  // 1 m (left) .. 2 m (right)
  d.at<float>(0, 0) = 0;
  d.at<float>(0, 1) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(0, 2) = std::numeric_limits<float>::infinity();
  d.at<float>(5, 50) = 1000.0f;  // an outlier: clipped, it must not squeeze the rest into one colour
  const cv::Mat c = image::colourDepth(d);
  ASSERT_EQ(c.type(), CV_8UC3);
  ASSERT_EQ(c.size(), d.size());
  for (int x = 0; x < 3; ++x) EXPECT_EQ(c.at<cv::Vec3b>(0, x), cv::Vec3b(0, 0, 0)) << x;
  cv::Mat lut(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i) lut.at<uchar>(0, i) = static_cast<uchar>(i);
  cv::Mat turbo;
  cv::applyColorMap(lut, turbo, cv::COLORMAP_TURBO);
  EXPECT_EQ(c.at<cv::Vec3b>(9, 0), turbo.at<cv::Vec3b>(0, 0));     // nearest: the scale's start
  EXPECT_EQ(c.at<cv::Vec3b>(9, 99), turbo.at<cv::Vec3b>(0, 255));  // farthest: its end
  // The middle of the range in the middle of the scale (within a step of the percentiles).
  const cv::Vec3b mid = c.at<cv::Vec3b>(9, 50);
  int best = 0, best_d = 1 << 30;
  for (int i = 0; i < 256; ++i) {
    const cv::Vec3b t = turbo.at<cv::Vec3b>(0, i);
    const int dd = std::abs(t[0] - mid[0]) + std::abs(t[1] - mid[1]) + std::abs(t[2] - mid[2]);
    if (dd < best_d) best_d = dd, best = i;
  }
  EXPECT_NEAR(best, 128, 12);
}

TEST(DepthColour, NoValidDepthIsAllBlack) {
  const cv::Mat c = image::colourDepth(cv::Mat::zeros(4, 4, CV_32F));
  EXPECT_EQ(cv::countNonZero(c.reshape(1)), 0);
}
