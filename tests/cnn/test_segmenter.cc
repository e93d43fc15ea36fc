#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <opencv2/core.hpp>

#include "cnn_test_util.h"
#include "cnnslam/cnn/segmenter.h"
#include "cnnslam/io/frame_source.h"

namespace cnnslam::cnn {
namespace {

TEST(Softmax, SumsToOneAndHandlesLargeAndNonFiniteScores) {
  const int sizes[] = {1, 3, 2, 2};
  cv::Mat scores(4, sizes, CV_32F, cv::Scalar(0));
  scores.at<float>(cv::Vec4i(0, 0, 0, 0)) = 1000.0f;  // would overflow a naive exp
  scores.at<float>(cv::Vec4i(0, 2, 0, 1)) = 2.0f;
  scores.at<float>(cv::Vec4i(0, 1, 1, 1)) = std::numeric_limits<float>::quiet_NaN();
  const auto p = softmaxChannels(scores);
  ASSERT_EQ(p.size(), 3u);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) EXPECT_NEAR(p[0].at<float>(y, x) + p[1].at<float>(y, x) + p[2].at<float>(y, x), 1.0, 1e-6);
  EXPECT_NEAR(p[0].at<float>(0, 0), 1.0, 1e-6);
  EXPECT_NEAR(p[1].at<float>(1, 0), 1.0 / 3, 1e-6);
  EXPECT_NEAR(p[1].at<float>(1, 1), 1.0 / 3, 1e-6);  // NaN: uniform
  const cv::Mat labels = argmaxLabels(p);
  EXPECT_EQ(labels.at<uchar>(0, 0), 0);
  EXPECT_EQ(labels.at<uchar>(0, 1), 2);
  const std::vector<cv::Vec3b> palette{{0, 0, 0}, {255, 0, 0}, {0, 0, 255}};
  EXPECT_EQ(colorizeLabels(labels, palette).at<cv::Vec3b>(0, 1), cv::Vec3b(0, 0, 255));
  const cv::Mat img(2, 2, CV_8UC3, cv::Scalar(100, 100, 100));
  EXPECT_EQ(overlayLabels(img, labels, palette, 0.5).at<cv::Vec3b>(0, 1), cv::Vec3b(50, 50, 178));
  EXPECT_EQ(overlayLabels(img, labels, palette, 0.5).at<cv::Vec3b>(0, 0), cv::Vec3b(100, 100, 100));  // black: untouched
}

TEST(EspNetV2, SegmentsOneFrame) {
  CNNSLAM_REQUIRE_SHARED(weights, "models/espnetv2-pascal/espnetv2_s1.0_pascal_384x384.onnx");
  CNNSLAM_REQUIRE_SHARED(data, "data/7scenes-redkitchen-a");
  OnnxSegmenter seg(loadModelCard(testing::cardPath("espnetv2-pascal-s1.yaml")), {2});
  const auto dataset = io::openDataset(data);
  const data::Frame f = dataset->frame(100);
  const Segmentation s = seg.segment(f.image_bgr);
  ASSERT_EQ(s.labels.size(), f.image_bgr.size());
  ASSERT_EQ(s.labels.type(), CV_8UC1);
  ASSERT_EQ(s.probabilities.size(), 21u);
  double lo = 0, hi = 0;
  cv::minMaxLoc(s.labels, &lo, &hi);
  EXPECT_LT(hi, 21);
  cv::Mat sum(f.image_bgr.size(), CV_32FC1, cv::Scalar(0));
  for (const auto& p : s.probabilities) {
    ASSERT_EQ(p.size(), f.image_bgr.size());
    sum += p;
  }
  cv::minMaxLoc(sum, &lo, &hi);
  EXPECT_NEAR(lo, 1.0, 1e-4);
  EXPECT_NEAR(hi, 1.0, 1e-4);
  EXPECT_EQ(seg.classNames().size(), 21u);
  EXPECT_EQ(overlayLabels(f.image_bgr, s.labels, seg.paletteBgr()).size(), f.image_bgr.size());
}

}  // namespace
}  // namespace cnnslam::cnn
