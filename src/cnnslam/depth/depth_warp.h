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
// with its pixel, propagated as eq. (7) of the paper: U~(v) = (D_kj(v) / D_ki(u)) U_kj(v) + sigma_p^2, with
// k_j the source key-frame (its depth D_kj(v)) and D_ki(u) the same point's depth in the destination. The
// paper's D_ki is the new key-frame's own (CNN) depth; this uses the warped point's depth instead, as LSD-SLAM
// does, so the variance moves with the geometry being propagated and not with the prediction it is fused with.
void warpDepth(const cv::Mat& depth_src, const cv::Mat& var_src, const camera::PinholeCamera& camera,
               const geometry::SE3& T_dst_src, cv::Mat& depth_dst, cv::Mat& var_dst, double sigma_p2 = 0.0);

// Where the scene changed between the two views (a moving object, a specularity, a surface the warp put in
// the wrong place), the warped depth is no evidence about the destination's surface. As in LSD-SLAM's depth
// propagation, a warped pixel is dropped (depth and variance 0) where the destination's intensity and the
// source's at the same 3D point differ by more than the images' noise and half a pixel of misalignment
// allow: r^2 > (3 sigma)^2 + (0.5 |grad I_dst|)^2, with r = I_dst - g I_src - o. The gain g (exposure) is
// the median ratio of the two intensities, o the differences' median and sigma their robust spread (1.4826
// MAD, at least one grey level), all measured on the pixels themselves. intensity_src, intensity_dst and
// grad_mag_dst: CV_32F, the size of the depth. Returns the number of pixels dropped.
int dropChangedPixels(cv::Mat& depth_dst, cv::Mat& var_dst, const camera::PinholeCamera& camera,
                      const geometry::SE3& T_src_dst, const cv::Mat& intensity_src, const cv::Mat& intensity_dst,
                      const cv::Mat& grad_mag_dst);

// Median of reference / estimate over pixels where both are known (> 0); 0 when fewer than `min_pixels`.
// The scale that brings a relative-depth estimate to the reference's units.
double medianDepthRatio(const cv::Mat& reference, const cv::Mat& estimate, int min_pixels = 500);

// Per-pixel fusion of two depth estimates by their uncertainties (eq. 8-9, and eq. 10-11 for the frame-wise
// refinement): D = (U_b D_a + U_a D_b) / (U_a + U_b), U = U_a U_b / (U_a + U_b), in place on (depth_a, var_a).
// Where only one estimate exists it is kept. Returns the number of pixels fused.
int fuseDepth(cv::Mat& depth_a, cv::Mat& var_a, const cv::Mat& depth_b, const cv::Mat& var_b);

}  // namespace cnnslam::depth
