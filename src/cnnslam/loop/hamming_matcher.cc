#include "cnnslam/loop/hamming_matcher.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>

#include "cnnslam/util/error.h"

namespace cnnslam::loop {

namespace {
// ORB's 256 bits: four words, unrolled.
int distance4(const std::uint64_t* a, const std::uint64_t* b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}
int distanceN(const std::uint64_t* a, const std::uint64_t* b, int words) {
  int d = 0;
  for (int w = 0; w < words; ++w) d += __builtin_popcountll(a[w] ^ b[w]);
  return d;
}

// Rows copied into 8-byte words: cv::Mat rows need not be aligned.
std::vector<std::uint64_t> packed(const cv::Mat& m, int rows, int words) {
  std::vector<std::uint64_t> out(static_cast<std::size_t>(rows) * static_cast<std::size_t>(words));
  for (int r = 0; r < rows; ++r)
    std::memcpy(out.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(words), m.ptr(r),
                static_cast<std::size_t>(words) * 8);
  return out;
}
}  // namespace

std::vector<NearestTwo> nearestTwoHamming(const cv::Mat& query, int query_rows, const cv::Mat& train, int train_rows) {
  if (query_rows <= 0 || train_rows <= 0) return std::vector<NearestTwo>(static_cast<std::size_t>(std::max(query_rows, 0)));
  if (query.type() != CV_8UC1 || train.type() != CV_8UC1 || query.cols != train.cols || query.cols % 8 != 0 ||
      query_rows > query.rows || train_rows > train.rows)
    throw Error("nearestTwoHamming: expected 8-bit descriptors of equal width (a multiple of 8 bytes), got " +
                std::to_string(query.cols) + " and " + std::to_string(train.cols) + " columns");
  const int words = query.cols / 8;
  const std::vector<std::uint64_t> q = packed(query, query_rows, words), t = packed(train, train_rows, words);
  std::vector<NearestTwo> out(static_cast<std::size_t>(query_rows));
  for (int i = 0; i < query_rows; ++i) {
    const std::uint64_t* qi = q.data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(words);
    int d1 = std::numeric_limits<int>::max(), d2 = d1, j1 = -1, j2 = -1;
    for (int j = 0; j < train_rows; ++j) {
      const std::uint64_t* tj = t.data() + static_cast<std::size_t>(j) * static_cast<std::size_t>(words);
      const int d = words == 4 ? distance4(qi, tj) : distanceN(qi, tj, words);
      if (d < d2) {
        if (d < d1) {
          d2 = d1, j2 = j1;
          d1 = d, j1 = j;
        } else {
          d2 = d, j2 = j;
        }
      }
    }
    NearestTwo& n = out[static_cast<std::size_t>(i)];
    n.best = j1, n.second = j2;
    n.best_distance = j1 >= 0 ? d1 : 0;
    n.second_distance = j2 >= 0 ? d2 : 0;
  }
  return out;
}

}  // namespace cnnslam::loop
