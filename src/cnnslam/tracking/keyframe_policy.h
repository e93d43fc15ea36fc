#pragma once
// When to start a new key-frame (paper Sec. 3.3: "if the currently estimated pose is far from that of
// existing key-frames"): translation relative to the mean scene depth, rotation angle, and overlap.
#include <algorithm>
#include <utility>

#include "cnnslam/geometry/se3.h"

namespace cnnslam::tracking {

struct KeyframePolicy {
  // Defaults from a sweep on 7-Scenes RGB-D (0.15/15/0.7: 8.6 cm ATE; 0.1/10/0.7: 4.2 cm; 0.05/5/0.85: 3.9 cm
  // with twice the key-frames).
  double max_relative_translation = 0.10;  // |t_kf_cur| / mean key-frame depth
  double max_rotation_deg = 10.0;
  double min_overlap = 0.7;                // share of key-frame points that still project into the current frame
  // A new key-frame before tracking degrades into failure: when the residual grows past this factor of the
  // typical one (the tracker fails at its max_residual_ratio, 1.8). With approximate (CNN) depth the residual
  // grows with the distance from the key-frame long before the pose criteria fire.
  double max_residual_growth = 1.4;
  // Where a new key-frame is due but an existing one lies within this share of the translation and rotation
  // limits of the current pose, the frame is tracked against that one, and it becomes the active key-frame
  // again if it passes every criterion above (0: always a new key-frame). A camera that keeps to a mapped
  // place then adds no key-frames: the map grows with the space seen, not with time, and tracking against
  // the old key-frame takes the odometry back into its frame. Half: the reused key-frame lies nearer than
  // the spacing of new ones, so the next criterion does not fire at once.
  double reuse_within = 0.5;

  // How far a pose is in key-frame spacings: its translation over the mean depth and its rotation, each over
  // its limit (1: where a new key-frame is due).
  std::pair<double, double> spacings(const geometry::SE3& T, double mean_depth_m) const {
    return {T.translation().norm() / std::max(1e-6, mean_depth_m) / max_relative_translation,
            T.so3().log().norm() * (180.0 / 3.14159265358979323846) / max_rotation_deg};
  }

  // Which of the criteria asks for a new key-frame; nullptr when none does.
  const char* reason(const geometry::SE3& T_cur_kf, double mean_depth_m, double overlap, double residual_rms = 0,
                     double typical_rms = 0) const {
    const double depth = mean_depth_m > 1e-6 ? mean_depth_m : 1.0;
    if (T_cur_kf.translation().norm() / depth > max_relative_translation) return "translation";
    if (T_cur_kf.so3().log().norm() * 180.0 / 3.14159265358979323846 > max_rotation_deg) return "rotation";
    if (overlap < min_overlap) return "overlap";
    if (typical_rms > 0 && residual_rms > max_residual_growth * typical_rms) return "residual";
    return nullptr;
  }
};

}  // namespace cnnslam::tracking
