#pragma once
// Moving a key-frame's depth map into another view (paper Sec. 3.3): forward warping with a z-buffer, so
// that where surfaces overlap the nearest one wins and nothing is smeared across depth edges; pixels that
// nothing lands on stay unknown (0). And the robust scale between two depth maps of the same view.
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"

namespace cnnslam::depth {

// depth_src (CV_32F metres, 0 = unknown) seen from camera `src` is re-projected into the camera at
// T_dst_src (same intrinsics). var_src may be empty; then var_dst is left empty. The depth variance moves
// with its pixel, inflated as eq. (7) of the paper: U_dst = (D_dst / D_src) U_src + sigma_p^2.
void warpDepth(const cv::Mat& depth_src, const cv::Mat& var_src, const camera::PinholeCamera& camera,
               const geometry::SE3& T_dst_src, cv::Mat& depth_dst, cv::Mat& var_dst, double sigma_p2 = 0.0);

// Median of reference / estimate over pixels where both are known (> 0); 0 when fewer than `min_pixels`.
// The scale that brings a relative-depth estimate to the reference's units.
double medianDepthRatio(const cv::Mat& reference, const cv::Mat& estimate, int min_pixels = 500);

}  // namespace cnnslam::depth
