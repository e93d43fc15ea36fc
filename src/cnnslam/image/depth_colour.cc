#include "cnnslam/image/depth_colour.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace cnnslam::image {

cv::Mat colourDepth(const cv::Mat& depth) {
  CV_Assert(depth.type() == CV_32F);
  std::vector<float> v;
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x)
      if (const float d = depth.at<float>(y, x); d > 0 && std::isfinite(d)) v.push_back(d);
  cv::Mat colour(depth.size(), CV_8UC3, cv::Scalar::all(0));
  if (v.size() < 2) return colour;
  std::sort(v.begin(), v.end());
  const float lo = v[v.size() / 50], hi = std::max(v[v.size() * 49 / 50], lo + 1e-6f);
  cv::Mat grey(depth.size(), CV_8U, cv::Scalar::all(0)), mask(depth.size(), CV_8U, cv::Scalar::all(0));
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x)
      if (const float d = depth.at<float>(y, x); d > 0 && std::isfinite(d)) {
        grey.at<uchar>(y, x) = cv::saturate_cast<uchar>(255.0f * (d - lo) / (hi - lo));
        mask.at<uchar>(y, x) = 255;
      }
  cv::Mat mapped;
  cv::applyColorMap(grey, mapped, cv::COLORMAP_TURBO);
  mapped.copyTo(colour, mask);
  return colour;
}

}  // namespace cnnslam::image
