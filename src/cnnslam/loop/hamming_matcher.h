#pragma once
// The two nearest binary descriptors (ORB's 32 bytes) by Hamming distance, for the ratio test. Brute force,
// as cv::BFMatcher(NORM_HAMMING).knnMatch(k = 2) and with its answers, but about 5x faster: OpenCV calls a
// generic Hamming routine per pair, and matching was a tenth of the run's CPU on 7-Scenes.
#include <vector>

#include <opencv2/core/mat.hpp>

namespace cnnslam::loop {

struct NearestTwo {
  int best = -1, second = -1;          // train rows; -1 where train has fewer rows
  int best_distance = 0, second_distance = 0;  // bits
};

// For each of the first `query_rows` rows of `query`, the two nearest of the first `train_rows` rows of
// `train` (ties: the lower row). Both CV_8UC1 with the same number of columns, a multiple of 8.
std::vector<NearestTwo> nearestTwoHamming(const cv::Mat& query, int query_rows, const cv::Mat& train, int train_rows);

}  // namespace cnnslam::loop
