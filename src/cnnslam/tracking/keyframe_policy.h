#pragma once
// When to start a new key-frame (paper Sec. 3.3: "if the currently estimated pose is far from that of
// existing key-frames"): translation relative to the mean scene depth, rotation angle, and overlap.
#include "cnnslam/geometry/se3.h"

namespace cnnslam::tracking {

struct KeyframePolicy {
  // Defaults from a sweep on 7-Scenes RGB-D (0.15/15/0.7: 8.6 cm ATE; 0.1/10/0.7: 4.2 cm; 0.05/5/0.85: 3.9 cm
  // with twice the key-frames).
  double max_relative_translation = 0.10;  // |t_kf_cur| / mean key-frame depth
  double max_rotation_deg = 10.0;
  double min_overlap = 0.7;                // share of key-frame points that still project into the current frame

  // Which of the criteria asks for a new key-frame; nullptr when none does.
  const char* reason(const geometry::SE3& T_cur_kf, double mean_depth_m, double overlap) const {
    const double depth = mean_depth_m > 1e-6 ? mean_depth_m : 1.0;
    if (T_cur_kf.translation().norm() / depth > max_relative_translation) return "translation";
    if (T_cur_kf.so3().log().norm() * 180.0 / 3.14159265358979323846 > max_rotation_deg) return "rotation";
    if (overlap < min_overlap) return "overlap";
    return nullptr;
  }
};

}  // namespace cnnslam::tracking
