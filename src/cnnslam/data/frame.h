#pragma once
// One input frame as the readers deliver it.
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "cnnslam/geometry/se3.h"

namespace cnnslam::data {

struct Frame {
  int index = 0;                           // position in the sequence, from 0
  double timestamp_s = 0.0;
  cv::Mat image_bgr;                       // CV_8UC3 at the source camera's resolution
  cv::Mat depth_m;                         // CV_32FC1 metres, 0 = invalid; empty when the source has no depth
  std::optional<geometry::SE3> T_w_c_gt;   // ground-truth camera-to-world pose, when known
  std::string image_path;                  // where the image came from (for messages); empty for live input

  bool hasDepth() const { return !depth_m.empty(); }
};

}  // namespace cnnslam::data
