#pragma once
// Bilinear sampling of float images, shared by the hot loops (tracking, stereo). No bounds checks: callers
// keep (x, y) within [0, width - 1) x [0, height - 1).
#include <opencv2/core/mat.hpp>

namespace cnnslam::image {

inline float bilinearSample(const float* img, int stride, float x, float y) {
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float fx = x - ix, fy = y - iy;
  const float* p = img + iy * stride + ix;
  return (1 - fy) * ((1 - fx) * p[0] + fx * p[1]) + fy * ((1 - fx) * p[stride] + fx * p[stride + 1]);
}

inline float bilinearSample(const cv::Mat& img, float x, float y) {
  return bilinearSample(img.ptr<float>(), static_cast<int>(img.step1()), x, y);
}

}  // namespace cnnslam::image
