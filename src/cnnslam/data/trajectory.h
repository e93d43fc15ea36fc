#pragma once
// A trajectory: camera-to-world poses with timestamps, in time order (TUM convention).
#include <vector>

#include "cnnslam/geometry/se3.h"

namespace cnnslam::data {

struct StampedPose {
  double timestamp_s = 0.0;
  geometry::SE3 T_w_c;
};

using Trajectory = std::vector<StampedPose>;

}  // namespace cnnslam::data
