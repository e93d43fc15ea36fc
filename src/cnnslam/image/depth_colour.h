#pragma once
// A depth map as a picture: turbo colours (near blue, far red) over the 2nd..98th percentile of its valid
// depths, so that a few outlier pixels do not squeeze the colours; unknown pixels (<= 0, NaN, inf) black.
#include <opencv2/core.hpp>

namespace cnnslam::image {

cv::Mat colourDepth(const cv::Mat& depth_m);  // CV_32F in, CV_8UC3 (BGR) out

}  // namespace cnnslam::image
