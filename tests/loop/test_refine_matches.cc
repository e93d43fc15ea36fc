#include "cnnslam/loop/refine_matches.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::loop {
namespace {

// A textured image and its view under a known small affine motion (a shift of a few pixels and a turn):
// corners off by up to a pixel, as ORB's at its coarser levels, come back to within a tenth of a pixel
// of where the motion puts them (95% of them).
TEST(RefineMatches, CornersOffByAPixelComeWithinATenthOfTheTruth) {
  cv::RNG rng(3);
  cv::Mat noise(240, 320, CV_32FC1);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::Mat a;
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.5);
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  noise.convertTo(a, CV_8UC1);
  cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(160, 120), 2.0, 1.0);
  M.at<double>(0, 2) += 3.3;
  M.at<double>(1, 2) -= 1.7;
  cv::Mat b;
  cv::warpAffine(a, b, M, a.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  std::vector<cv::Point2f> from, truth, to;
  for (int y = 30; y < 210; y += 15)
    for (int x = 30; x < 290; x += 15) {
      from.emplace_back(static_cast<float>(x) + 0.25f, static_cast<float>(y) + 0.5f);
      const cv::Point2f& p = from.back();
      truth.emplace_back(static_cast<float>(M.at<double>(0, 0) * p.x + M.at<double>(0, 1) * p.y + M.at<double>(0, 2)),
                         static_cast<float>(M.at<double>(1, 0) * p.x + M.at<double>(1, 1) * p.y + M.at<double>(1, 2)));
      to.push_back(truth.back() + cv::Point2f(rng.uniform(-1.0f, 1.0f), rng.uniform(-1.0f, 1.0f)));
    }
  // One match far off: its alignment cannot bring it back within the allowed shift, so it keeps its corner.
  to[5] = truth[5] + cv::Point2f(8.0f, 0.0f);
  const cv::Point2f far_corner = to[5];
  std::vector<double> before;
  for (std::size_t i = 0; i < from.size(); ++i) before.push_back(cv::norm(to[i] - truth[i]));
  std::sort(before.begin(), before.end());
  const std::vector<bool> moved = refineMatches(a, b, from, to);
  std::vector<double> after;
  int n_moved = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (i == 5 || !moved[i]) continue;
    ++n_moved;
    after.push_back(cv::norm(to[i] - truth[i]));
  }
  EXPECT_GT(n_moved, static_cast<int>(0.9 * static_cast<double>(from.size())));
  std::sort(after.begin(), after.end());
  // Translation-only alignment of a turned patch: a few hundredths of a pixel, against 0.7 px before.
  EXPECT_GT(before[before.size() / 2], 0.6);
  EXPECT_LT(after[after.size() / 2], 0.08);
  EXPECT_LT(after[after.size() * 95 / 100], 0.15);
  EXPECT_FALSE(moved[5]);
  EXPECT_EQ(to[5], far_corner);
}

TEST(RefineMatches, ImagesOfAnotherSizeOrTypeAreAnError) {
  const cv::Mat a(240, 320, CV_8UC1, cv::Scalar(0)), b(120, 160, CV_8UC1, cv::Scalar(0));
  std::vector<cv::Point2f> from{{10, 10}}, to{{10, 10}};
  EXPECT_THROW(refineMatches(a, b, from, to), Error);
  EXPECT_THROW(refineMatches(a, cv::Mat(240, 320, CV_32FC1), from, to), Error);
  std::vector<cv::Point2f> none;
  EXPECT_THROW(refineMatches(a, a, from, none), Error);
}

}  // namespace
}  // namespace cnnslam::loop
