#include "cnnslam/loop/hamming_matcher.h"

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::loop {
namespace {

cv::Mat randomDescriptors(int rows, int cols, cv::RNG& rng) {
  cv::Mat d(rows, cols, CV_8UC1);
  rng.fill(d, cv::RNG::UNIFORM, 0, 256);
  return d;
}

// Against OpenCV's brute-force matcher, on random descriptors and on near copies (a few bits flipped, as a
// real match is); indices compared where the two distances are not tied.
TEST(HammingMatcher, GivesOpenCvsTwoNearest) {
  cv::RNG rng(7);
  for (const int cols : {32, 64}) {
    const cv::Mat train = randomDescriptors(400, cols, rng);
    cv::Mat query = randomDescriptors(300, cols, rng);
    for (int r = 0; r < 150; ++r) {  // half the queries: a train row with a few bits flipped
      train.row(2 * r).copyTo(query.row(r));
      for (int f = 0; f < 1 + r % 20; ++f) query.at<uchar>(r, rng.uniform(0, cols)) ^= uchar(1u << rng.uniform(0, 8));
    }
    for (const auto& [nq, nt] : {std::pair{300, 400}, std::pair{120, 250}}) {
      std::vector<std::vector<cv::DMatch>> cv_knn;
      cv::BFMatcher(cv::NORM_HAMMING).knnMatch(query.rowRange(0, nq), train.rowRange(0, nt), cv_knn, 2);
      const std::vector<NearestTwo> ours = nearestTwoHamming(query, nq, train, nt);
      ASSERT_EQ(ours.size(), static_cast<std::size_t>(nq));
      int near_copies = 0;
      for (int i = 0; i < nq; ++i) {
        const auto& k = cv_knn[static_cast<std::size_t>(i)];
        const NearestTwo& n = ours[static_cast<std::size_t>(i)];
        ASSERT_EQ(k.size(), 2u);
        EXPECT_EQ(n.best_distance, static_cast<int>(k[0].distance)) << "query " << i;
        EXPECT_EQ(n.second_distance, static_cast<int>(k[1].distance)) << "query " << i;
        if (n.best_distance != n.second_distance) {
          EXPECT_EQ(n.best, k[0].trainIdx) << "query " << i;
        }
        if (i < 150 && 2 * i < nt && n.best == 2 * i) ++near_copies;
      }
      EXPECT_GE(near_copies, std::min({nq, 150, (nt + 1) / 2}) - 2);  // the planted copies are found
    }
  }
}

TEST(HammingMatcher, TiesGoToTheLowerRowAndOneTrainRowHasNoSecond) {
  cv::Mat train = cv::Mat::zeros(3, 32, CV_8UC1);
  train.at<uchar>(0, 0) = 0xff;  // 8 bits from the query
  train.at<uchar>(1, 5) = 0x0f;  // 4 bits
  train.at<uchar>(2, 9) = 0xf0;  // 4 bits: tied with row 1
  const cv::Mat query = cv::Mat::zeros(1, 32, CV_8UC1);
  const NearestTwo n = nearestTwoHamming(query, 1, train, 3).front();
  EXPECT_EQ(n.best, 1);
  EXPECT_EQ(n.second, 2);
  EXPECT_EQ(n.best_distance, 4);
  EXPECT_EQ(n.second_distance, 4);
  const NearestTwo one = nearestTwoHamming(query, 1, train, 1).front();
  EXPECT_EQ(one.best, 0);
  EXPECT_EQ(one.best_distance, 8);
  EXPECT_EQ(one.second, -1);
}

TEST(HammingMatcher, RejectsMismatchedDescriptors) {
  const cv::Mat a = cv::Mat::zeros(4, 32, CV_8UC1), b = cv::Mat::zeros(4, 16, CV_8UC1), f = cv::Mat::zeros(4, 32, CV_32F);
  EXPECT_THROW(nearestTwoHamming(a, 4, b, 4), Error);
  EXPECT_THROW(nearestTwoHamming(a, 4, f, 4), Error);
  EXPECT_THROW(nearestTwoHamming(a, 5, a, 4), Error);
  EXPECT_TRUE(nearestTwoHamming(a, 0, a, 4).empty());
}

}  // namespace
}  // namespace cnnslam::loop
