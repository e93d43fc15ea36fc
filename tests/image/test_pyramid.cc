#include "cnnslam/image/pyramid.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::image {
namespace {

// Largest |a - b| over all pixels (both CV_32F, same size).
double maxAbsDiff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

cv::Mat randomImage8u(int w, int h, int type = CV_8UC1) {
  cv::Mat m(h, w, type);
  cv::RNG rng(7);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

TEST(Pyramid, LevelSizesAndScales) {
  const Pyramid p(641, 479, 4);
  ASSERT_EQ(p.numLevels(), 4);
  const int widths[] = {641, 320, 160, 80};
  const int heights[] = {479, 239, 119, 59};
  for (int i = 0; i < 4; ++i) {
    const PyramidLevel& lv = p.level(i);
    EXPECT_EQ(lv.width, widths[i]);
    EXPECT_EQ(lv.height, heights[i]);
    EXPECT_DOUBLE_EQ(lv.scale, 1.0 / (1 << i));
    for (const cv::Mat* m : {&lv.intensity, &lv.grad_x, &lv.grad_y, &lv.grad_mag}) {
      EXPECT_EQ(m->type(), CV_32FC1);
      EXPECT_EQ(m->cols, widths[i]);
      EXPECT_EQ(m->rows, heights[i]);
    }
  }
  EXPECT_EQ(p.width(), 641);
  EXPECT_EQ(p.height(), 479);
  EXPECT_THROW(p.level(4), std::out_of_range);
}

TEST(Pyramid, RejectsBadSizes) {
  EXPECT_THROW(Pyramid(0, 480, 1), cnnslam::Error);
  EXPECT_THROW(Pyramid(640, -1, 1), cnnslam::Error);
  EXPECT_THROW(Pyramid(640, 480, 0), cnnslam::Error);
  // 64 -> 32 -> 16 -> 8 is fine, a fifth level (4) is not.
  EXPECT_NO_THROW(Pyramid(64, 64, 4));
  EXPECT_THROW(Pyramid(64, 64, 5), cnnslam::Error);
  EXPECT_THROW(Pyramid(640, 15, 2), cnnslam::Error);  // level 1 would be 320x7
  EXPECT_THROW(Pyramid(7, 100, 1), cnnslam::Error);
  try {
    Pyramid(64, 64, 5);
  } catch (const cnnslam::Error& e) {
    EXPECT_NE(std::string(e.what()).find("64x64"), std::string::npos) << e.what();
  }
}

TEST(Pyramid, RejectsWrongInput) {
  Pyramid p(64, 48, 2);
  EXPECT_THROW(p.build(cv::Mat(48, 65, CV_8UC1, cv::Scalar(0))), cnnslam::Error);
  EXPECT_THROW(p.build(cv::Mat(64, 48, CV_8UC1, cv::Scalar(0))), cnnslam::Error);  // transposed
  EXPECT_THROW(p.build(cv::Mat()), cnnslam::Error);
  EXPECT_THROW(p.build(cv::Mat(48, 64, CV_16UC1, cv::Scalar(0))), cnnslam::Error);
  EXPECT_THROW(p.build(cv::Mat(48, 64, CV_32FC3, cv::Scalar(0))), cnnslam::Error);
  EXPECT_NO_THROW(p.build(cv::Mat(48, 64, CV_8UC1, cv::Scalar(0))));
}

TEST(Pyramid, Level0IsImageAsFloat) {
  const cv::Mat img = randomImage8u(64, 48);
  Pyramid p(64, 48, 3);
  p.build(img);
  cv::Mat expected;
  img.convertTo(expected, CV_32F);
  EXPECT_EQ(maxAbsDiff(p.level(0).intensity, expected), 0.0);

  // BGR input: the same gray as OpenCV's conversion.
  const cv::Mat bgr = randomImage8u(64, 48, CV_8UC3);
  p.build(bgr);
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(expected, CV_32F);
  EXPECT_EQ(maxAbsDiff(p.level(0).intensity, expected), 0.0);

  // Float input is taken as is (fractional values survive).
  cv::Mat f(48, 64, CV_32F);
  cv::randu(f, 0.0f, 255.0f);
  p.build(f);
  EXPECT_EQ(maxAbsDiff(p.level(0).intensity, f), 0.0);
}

TEST(Pyramid, BoxAverageOfKnownPattern) {
  // Level 0 value at (x, y) = x + 100 y (float), odd size: 19 x 17 -> 9 x 8 drops the last row/column.
  const int w = 19;
  const int h = 17;
  cv::Mat img(h, w, CV_32F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at<float>(y, x) = static_cast<float>(x + 100 * y);
  Pyramid p(w, h, 2);
  p.build(img);
  const PyramidLevel& l1 = p.level(1);
  ASSERT_EQ(l1.width, 9);
  ASSERT_EQ(l1.height, 8);
  for (int y = 0; y < l1.height; ++y) {
    for (int x = 0; x < l1.width; ++x) {
      // Average of x' in {2x, 2x+1}, y' in {2y, 2y+1}: (2x + 0.5) + 100 (2y + 0.5).
      EXPECT_FLOAT_EQ(l1.intensity.at<float>(y, x), (2 * x + 0.5f) + 100.0f * (2 * y + 0.5f));
    }
  }

  // A checkerboard of 2x2 blocks averages to the block values; a 1-pixel checkerboard to its mean.
  cv::Mat checker(16, 16, CV_8UC1);
  cv::Mat fine(16, 16, CV_8UC1);
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 16; ++x) {
      checker.at<uchar>(y, x) = ((x / 2 + y / 2) % 2) ? 200 : 40;
      fine.at<uchar>(y, x) = ((x + y) % 2) ? 255 : 0;
    }
  }
  Pyramid q(16, 16, 2);
  q.build(checker);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) EXPECT_EQ(q.level(1).intensity.at<float>(y, x), ((x + y) % 2) ? 200.0f : 40.0f);
  q.build(fine);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) EXPECT_EQ(q.level(1).intensity.at<float>(y, x), 127.5f);
}

TEST(Pyramid, LevelsMatchRepeatedAveraging) {
  const cv::Mat img = randomImage8u(80, 60);
  Pyramid p(80, 60, 3);
  p.build(img);
  // Level 2 pixel = mean of the 4x4 block of level 0.
  for (int y = 0; y < p.level(2).height; ++y) {
    for (int x = 0; x < p.level(2).width; ++x) {
      double sum = 0;
      for (int dy = 0; dy < 4; ++dy)
        for (int dx = 0; dx < 4; ++dx) sum += img.at<uchar>(4 * y + dy, 4 * x + dx);
      EXPECT_NEAR(p.level(2).intensity.at<float>(y, x), sum / 16.0, 1e-4);
    }
  }
}

TEST(Pyramid, GradientOfLinearRampIsExact) {
  // I = 3 x - 2 y + 50: gx = 3, gy = -2 in the interior, everything 0 on the border.
  const int w = 40;
  const int h = 32;
  cv::Mat img(h, w, CV_32F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at<float>(y, x) = 3.0f * x - 2.0f * y + 50.0f;
  Pyramid p(w, h, 3);
  p.build(img);
  for (int i = 0; i < 3; ++i) {
    const PyramidLevel& lv = p.level(i);
    // Averaging keeps a ramp a ramp; its slope per level pixel doubles each level.
    const float sx = 3.0f * static_cast<float>(1 << i);
    const float sy = -2.0f * static_cast<float>(1 << i);
    for (int y = 0; y < lv.height; ++y) {
      for (int x = 0; x < lv.width; ++x) {
        const bool border = x == 0 || y == 0 || x == lv.width - 1 || y == lv.height - 1;
        const float gx = lv.grad_x.at<float>(y, x);
        const float gy = lv.grad_y.at<float>(y, x);
        const float gm = lv.grad_mag.at<float>(y, x);
        if (border) {
          EXPECT_EQ(gx, 0.0f);
          EXPECT_EQ(gy, 0.0f);
          EXPECT_EQ(gm, 0.0f);
        } else {
          EXPECT_FLOAT_EQ(gx, sx) << i << " " << x << " " << y;
          EXPECT_FLOAT_EQ(gy, sy) << i << " " << x << " " << y;
          EXPECT_FLOAT_EQ(gm, std::sqrt(sx * sx + sy * sy));
        }
      }
    }
  }
}

TEST(Pyramid, GradientIsCentralDifference) {
  const cv::Mat img = randomImage8u(32, 24);
  Pyramid p(32, 24, 1);
  p.build(img);
  const PyramidLevel& lv = p.level(0);
  for (int y = 1; y < 23; ++y) {
    for (int x = 1; x < 31; ++x) {
      const float gx = 0.5f * (img.at<uchar>(y, x + 1) - img.at<uchar>(y, x - 1));
      const float gy = 0.5f * (img.at<uchar>(y + 1, x) - img.at<uchar>(y - 1, x));
      EXPECT_EQ(lv.grad_x.at<float>(y, x), gx);
      EXPECT_EQ(lv.grad_y.at<float>(y, x), gy);
      EXPECT_FLOAT_EQ(lv.grad_mag.at<float>(y, x), std::hypot(gx, gy));
    }
  }
}

TEST(Pyramid, BuildDoesNotReallocate) {
  Pyramid p(160, 120, 4);
  std::vector<const uchar*> before;
  for (int i = 0; i < p.numLevels(); ++i) {
    const PyramidLevel& lv = p.level(i);
    for (const cv::Mat* m : {&lv.intensity, &lv.grad_x, &lv.grad_y, &lv.grad_mag}) before.push_back(m->data);
  }
  p.build(randomImage8u(160, 120));
  p.build(randomImage8u(160, 120, CV_8UC3));
  cv::Mat f(120, 160, CV_32F, cv::Scalar(3.0f));
  p.build(f);
  std::vector<const uchar*> after;
  for (int i = 0; i < p.numLevels(); ++i) {
    const PyramidLevel& lv = p.level(i);
    for (const cv::Mat* m : {&lv.intensity, &lv.grad_x, &lv.grad_y, &lv.grad_mag}) after.push_back(m->data);
  }
  EXPECT_EQ(before, after);
  // The float input was copied, not shared.
  EXPECT_NE(p.level(0).intensity.data, f.data);
  EXPECT_EQ(p.level(3).intensity.at<float>(5, 5), 3.0f);
}

TEST(Pyramid, NonContinuousInput) {
  // A region of interest of a larger image (rows not contiguous) works like a copy of it.
  const cv::Mat big = randomImage8u(100, 80);
  const cv::Mat roi = big(cv::Rect(10, 5, 64, 48));
  ASSERT_FALSE(roi.isContinuous());
  Pyramid a(64, 48, 3);
  Pyramid b(64, 48, 3);
  a.build(roi);
  b.build(roi.clone());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(maxAbsDiff(a.level(i).intensity, b.level(i).intensity), 0.0);
    EXPECT_EQ(maxAbsDiff(a.level(i).grad_mag, b.level(i).grad_mag), 0.0);
  }
}

TEST(Pyramid, LevelIntrinsics) {
  EXPECT_DOUBLE_EQ(levelFocal(500.0, 0), 500.0);
  EXPECT_DOUBLE_EQ(levelFocal(500.0, 2), 125.0);
  EXPECT_DOUBLE_EQ(levelPrincipal(319.5, 0), 319.5);
  EXPECT_DOUBLE_EQ(levelPrincipal(319.5, 1), 159.5);
  EXPECT_DOUBLE_EQ(levelPrincipal(100.0, 1), 49.75);
  // The rule is consistent with the averaging: the ramp I = x sampled at level 1 pixel u is
  // the mean of x = 2u and 2u+1, i.e. level-0 coordinate 2u + 0.5, so u = (x + 0.5)/2 - 0.5.
  cv::Mat img(16, 16, CV_32F);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) img.at<float>(y, x) = static_cast<float>(x);
  Pyramid p(16, 16, 2);
  p.build(img);
  for (int u = 0; u < 8; ++u) {
    const double x0 = p.level(1).intensity.at<float>(0, u);  // level-0 x this pixel is centred on
    EXPECT_DOUBLE_EQ(levelPrincipal(x0, 1), u);
  }
}

TEST(Pyramid, DepthIsNeitherAveragedNorDifferencedAcrossAnEdge) {
  // Two planes, 1 m and 3 m, meeting between columns 160 and 161 (inside a 2x2 block of level 0); a hole.
  cv::Mat depth(240, 320, CV_32F, cv::Scalar(1.0f));
  depth.colRange(161, 320).setTo(3.0f);
  depth(cv::Rect(40, 40, 10, 10)).setTo(0.0f);
  image::Pyramid pyr(320, 240, 3);
  pyr.build(cv::Mat(240, 320, CV_8UC1, cv::Scalar(100)));
  EXPECT_FALSE(pyr.hasDepth());
  pyr.buildDepth(depth);
  ASSERT_TRUE(pyr.hasDepth());
  const image::PyramidLevel& l1 = pyr.level(1);
  EXPECT_FLOAT_EQ(l1.depth_m.at<float>(100, 50), 1.0f);
  EXPECT_FLOAT_EQ(l1.depth_m.at<float>(100, 120), 3.0f);
  EXPECT_EQ(l1.depth_m.at<float>(100, 80), 0.0f) << "the block across the edge is unknown, not 2 m";
  EXPECT_EQ(l1.depth_m.at<float>(22, 22), 0.0f) << "the hole stays unknown";
  const image::PyramidLevel& l0 = pyr.level(0);
  EXPECT_FLOAT_EQ(l0.depth_gx.at<float>(100, 100), 0.0f);
  EXPECT_TRUE(std::isnan(l0.depth_gx.at<float>(100, 160))) << "no slope across the edge";
  EXPECT_TRUE(std::isnan(l0.depth_gx.at<float>(100, 161)));
  EXPECT_TRUE(std::isnan(l0.depth_gy.at<float>(39, 45))) << "no slope next to the hole";
  pyr.clearDepth();
  EXPECT_FALSE(pyr.hasDepth());
  EXPECT_THROW(pyr.buildDepth(cv::Mat(120, 160, CV_32F, cv::Scalar(1.0f))), Error);
}

}  // namespace
}  // namespace cnnslam::image
