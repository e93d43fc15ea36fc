#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <opencv2/core.hpp>

#include "cnn_test_util.h"
#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/util/error.h"

namespace cnnslam::cnn {
namespace {

ModelCard fakeCard(DepthOutput kind, std::optional<double> f_tr, int w = 8, int h = 6) {
  ModelCard c;
  c.card_path = "fake.yaml";
  c.name = "fake";
  c.task = Task::Depth;
  c.input_width = c.output_width = w;
  c.input_height = c.output_height = h;
  c.output_kind = kind;
  c.output_scale = 1.0;
  c.train_focal_px = f_tr;
  return c;
}

TEST(Eq5, NetworkFocalLengthFollowsTheResize) {
  const camera::PinholeCamera cam(640, 480, 585, 585, 320, 240);
  EXPECT_DOUBLE_EQ(networkFocalPx(cam, 320), 292.5);  // 585 px at 640 columns -> 292.5 px at 320
  EXPECT_DOUBLE_EQ(networkFocalPx(cam, 640), 585.0);
  // The same camera at twice the resolution sees the same scene: the same focal length at the network input.
  EXPECT_DOUBLE_EQ(networkFocalPx(cam.scaled(1280, 960), 320), 292.5);
  EXPECT_DOUBLE_EQ(focalRatio(292.5, 250.0), 1.17);
  EXPECT_THROW(focalRatio(0.0, 250.0), Error);
}

TEST(Eq5, MetricDepthIsScaledByTheFocalRatio) {
  // A metric network trained with f_tr = 250 px at its 320-column input; the current camera has 292.5 px there.
  ModelCard card = fakeCard(DepthOutput::Metric, 250.0, 320, 240);
  card.output_scale = 0.5;  // metres per output unit
  ASSERT_TRUE(card.isMetric());
  const cv::Mat raw(240, 320, CV_32FC1, cv::Scalar(4.0f));  // D~ = 4 units = 2 m
  const camera::PinholeCamera cam(640, 480, 585, 585, 320, 240);
  const double ratio = focalRatio(networkFocalPx(cam, card.input_width), *card.train_focal_px);
  const cv::Mat d = rawToDepth(raw, card, ratio);
  EXPECT_NEAR(d.at<float>(10, 10), 2.0 * 1.17, 1e-5);  // D = (f_in / f_tr) * D~ metres
  // Inverse depth: D = ratio * scale / raw.
  card.output_kind = DepthOutput::Inverse;
  EXPECT_NEAR(rawToDepth(raw, card, ratio).at<float>(10, 10), 1.17 * 0.5 / 4.0, 1e-6);
  // Relative networks: the nominal scale only, no focal ratio.
  const ModelCard rel = fakeCard(DepthOutput::Relative, std::nullopt, 320, 240);
  EXPECT_NEAR(rawToDepth(raw, rel, ratio).at<float>(10, 10), 4.0, 1e-6);
}

TEST(RawToDepth, RejectsNonFiniteAndIgnoredPixels) {
  ModelCard card = fakeCard(DepthOutput::Relative, std::nullopt);
  card.ignore_pixels = {{0, 0}};
  cv::Mat raw(6, 8, CV_32FC1, cv::Scalar(2.0f));
  raw.at<float>(1, 1) = std::numeric_limits<float>::quiet_NaN();
  raw.at<float>(2, 2) = std::numeric_limits<float>::infinity();
  raw.at<float>(3, 3) = -1.0f;
  const cv::Mat d = rawToDepth(raw, card, 1.0);
  EXPECT_EQ(d.at<float>(0, 0), 0.0f);
  EXPECT_EQ(d.at<float>(1, 1), 0.0f);
  EXPECT_EQ(d.at<float>(2, 2), 0.0f);
  EXPECT_EQ(d.at<float>(3, 3), 0.0f);
  EXPECT_EQ(d.at<float>(4, 4), 2.0f);
  EXPECT_EQ(cv::countNonZero(d), 48 - 4);
  cv::Mat all_nan(6, 8, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  try {
    rawToDepth(all_nan, card, 1.0);
    FAIL() << "no error for an all-NaN output";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fake.yaml"), std::string::npos);
  }
}

TEST(ResampleDepth, DoesNotSmearInvalidPixels) {
  cv::Mat d(20, 20, CV_32FC1, cv::Scalar(0));
  d(cv::Rect(0, 0, 10, 20)).setTo(3.0f);  // left half 3 m, right half invalid
  const cv::Mat up = resampleDepth(d, cv::Size(37, 41));
  ASSERT_EQ(up.size(), cv::Size(37, 41));
  int valid = 0;
  for (int y = 0; y < up.rows; ++y)
    for (int x = 0; x < up.cols; ++x) {
      const float v = up.at<float>(y, x);
      if (v > 0) {
        ++valid;
        EXPECT_NEAR(v, 3.0f, 1e-5) << "mixed with an invalid pixel at " << x << "," << y;
      }
    }
  EXPECT_GT(valid, 37 * 41 * 4 / 10);
  EXPECT_LT(valid, 37 * 41 * 6 / 10);
  EXPECT_GT(up.at<float>(20, 2), 0.0f);
  EXPECT_EQ(up.at<float>(20, 34), 0.0f);
}

TEST(PyDNet, PredictsPlausibleRelativeDepthOn7Scenes) {
  CNNSLAM_REQUIRE_SHARED(weights, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  CNNSLAM_REQUIRE_SHARED(data, "data/7scenes-redkitchen-a");
  OnnxDepthPredictor net(loadModelCard(testing::cardPath("pydnet-matterport.yaml")), {2});
  const auto dataset = io::openDataset(data);
  ASSERT_TRUE(dataset->hasDepth());
  for (size_t i : {0u, 200u, 400u}) {
    const data::Frame f = dataset->frame(i);
    const DepthPrediction p = net.predict(f.image_bgr, dataset->camera());
    EXPECT_FALSE(p.metric);
    ASSERT_EQ(p.raw.size(), cv::Size(640, 448));
    ASSERT_EQ(p.depth_m.size(), f.image_bgr.size());
    ASSERT_EQ(p.depth_m.type(), CV_32FC1);
    EXPECT_TRUE(cv::checkRange(p.raw));
    EXPECT_TRUE(cv::checkRange(p.depth_m));
    EXPECT_GT(cv::countNonZero(p.depth_m > 0), 0.99 * p.depth_m.total()) << "frame " << i;
    eval::DepthMetricsOptions best;
    best.median_scale = true;
    const eval::DepthMetrics m = eval::computeDepthMetrics(p.depth_m, f.depth_m, best);
    EXPECT_GT(m.correctShare(), 0.15) << "frame " << i;
    EXPECT_GT(m.scale, 0.3);  // the nominal scale is right within a factor of 3
    EXPECT_LT(m.scale, 3.0);
  }
}

// The same weights on a 320x256 input (models/pydnet-matterport-320x256.yaml, for speed): the same 640x448
// output, about as good at the best scale over several frames (28.9% against 29.9% within 10% over every 24th
// frame; single frames differ more either way), and like it (31-42% of the pixels within 10% of it).
TEST(PyDNet, TheSmallerInputCardGivesNearlyTheSameDepth) {
  CNNSLAM_REQUIRE_SHARED(weights, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  CNNSLAM_REQUIRE_SHARED(data, "data/7scenes-redkitchen-a");
  OnnxDepthPredictor full(loadModelCard(testing::cardPath("pydnet-matterport.yaml")), {2});
  OnnxDepthPredictor small(loadModelCard(testing::cardPath("pydnet-matterport-320x256.yaml")), {2});
  const auto dataset = io::openDataset(data);
  eval::DepthMetricsOptions best;
  best.median_scale = true;
  double share_full = 0, share_small = 0, agreement = 0;
  const std::vector<size_t> frames{50, 150, 250, 350, 450, 550};
  for (size_t i : frames) {
    const data::Frame f = dataset->frame(i);
    const DepthPrediction a = full.predict(f.image_bgr, dataset->camera());
    const DepthPrediction b = small.predict(f.image_bgr, dataset->camera());
    ASSERT_EQ(b.raw.size(), cv::Size(640, 448));
    ASSERT_EQ(b.depth_m.size(), f.image_bgr.size());
    share_full += eval::computeDepthMetrics(a.depth_m, f.depth_m, best).correctShare() / frames.size();
    const eval::DepthMetrics mb = eval::computeDepthMetrics(b.depth_m, f.depth_m, best);
    share_small += mb.correctShare() / frames.size();
    EXPECT_GT(mb.scale, 0.5) << "frame " << i << ": the card's nominal scale";
    EXPECT_LT(mb.scale, 2.0) << "frame " << i;
    agreement += eval::computeDepthMetrics(b.depth_m, a.depth_m, best).correctShare() / frames.size();
  }
  EXPECT_GT(share_small, share_full - 0.05) << "within 10% at the best scale, mean over the frames";
  EXPECT_GT(share_small, 0.2);
  EXPECT_GT(agreement, 0.25) << "the two inputs' depth maps within 10% of each other";
}

}  // namespace
}  // namespace cnnslam::cnn
