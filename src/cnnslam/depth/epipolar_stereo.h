#pragma once
// Small-baseline stereo for the frame-wise refinement of the paper's Sec. 3.4 (after LSD-SLAM): for every
// key-frame pixel with a depth prior, search the current frame along the epipolar line, within the prior's
// +-2 sigma interval, for the best 5-sample SSD match; triangulate, and give the estimate the variance of its
// disparity error: photometric (image noise over the gradient along the line) plus geometric (pose error
// over the alignment of gradient and line). Texture-less pixels and pixels whose gradient is parallel to the
// epipolar line get no (or a very uncertain) estimate, which is the paper's argument for dense refinement.
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"

namespace cnnslam::depth {

struct StereoSettings {
  float image_noise_sigma = 4.0f;     // grey levels (sigma_I)
  float line_sigma_px = 0.5f;         // epipolar line position error from the pose error (sigma_l)
  float min_gradient_along_line = 2.0f;  // grey levels per pixel; below: no estimate
  float max_search_px = 40.0f;        // longest epipolar segment searched
  float max_ssd_per_sample = 400.0f;  // mean squared difference of the best match (20 grey levels rms)
  float min_second_best_ratio = 1.5f; // the second best (non-adjacent) SSD must be this much worse
  double min_baseline_ratio = 0.005;  // |t| / depth below which the frame gives no stereo (pure rotation)
  int stride = 1;                     // evaluate every stride-th pixel (1 = dense)
};

struct StereoResult {
  int searched = 0;   // pixels with a prior and a usable epipolar segment
  int estimated = 0;  // pixels with a new estimate
  bool baseline_ok = false;
};

// kf_gray / cur_gray: CV_32F intensities (0..255) of the key-frame and the current frame, the camera's size.
// prior_depth_m / prior_var_m2: the key-frame's depth and variance (CV_32F, 0 = unknown). T_cur_kf maps
// key-frame points into the current frame. depth_m / var_m2 receive the estimates (0 where none).
StereoResult epipolarStereo(const cv::Mat& kf_gray, const cv::Mat& prior_depth_m, const cv::Mat& prior_var_m2,
                            const cv::Mat& cur_gray, const camera::PinholeCamera& camera,
                            const geometry::SE3& T_cur_kf, const StereoSettings& settings, cv::Mat& depth_m,
                            cv::Mat& var_m2);

}  // namespace cnnslam::depth
