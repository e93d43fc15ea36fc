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

// The length of the camera's path, frame to frame (in the trajectory's units).
inline double pathLength(const Trajectory& trajectory) {
  double length = 0;
  for (size_t i = 1; i < trajectory.size(); ++i)
    length += (trajectory[i].T_w_c.translation() - trajectory[i - 1].T_w_c.translation()).norm();
  return length;
}

}  // namespace cnnslam::data
