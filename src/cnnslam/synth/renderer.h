#pragma once
// Ray-casting renderer for synth::Scene. Pixel (u, v) is the ray through the pixel centre (u, v) in the
// camera's unproject convention (integer coordinates are pixel centres), camera x right, y down, z forward.
// Depth is the exact z-depth of the centre ray; colour may be supersampled over the pixel's square.
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"
#include "cnnslam/synth/scene.h"

namespace cnnslam::synth {

struct RenderOptions {
  int supersample = 2;        // n x n colour samples per pixel (box filter), 1..8
  bool float_colour = false;  // also fill RenderOutput::bgr_f (unquantised)
  bool surface_ids = false;   // also fill RenderOutput::surface_id
};

struct RenderOutput {
  cv::Mat bgr;         // CV_8UC3
  cv::Mat depth_m;     // CV_32FC1, z-depth of the pixel-centre ray in metres (0 where nothing is hit)
  cv::Mat bgr_f;       // CV_32FC3 in [0, 255], when RenderOptions::float_colour
  cv::Mat surface_id;  // CV_32SC1 (-1: none), the surface the centre ray hits, when RenderOptions::surface_ids
};

// Uses the ideal (undistorted) pinhole model; distortion coefficients are ignored. Rows run in parallel.
// Throws cnnslam::Error for supersample outside 1..8.
RenderOutput render(const Scene& scene, const camera::PinholeCamera& camera, const geometry::SE3& T_w_c,
                    const RenderOptions& options = {});

// The float colour image alone (CV_32FC3 in [0, 255]); what motion blur averages.
cv::Mat renderColourF(const Scene& scene, const camera::PinholeCamera& camera, const geometry::SE3& T_w_c,
                      int supersample = 2);
// The exact depth image alone (CV_32FC1 metres), optionally with surface ids (CV_32SC1).
cv::Mat renderDepth(const Scene& scene, const camera::PinholeCamera& camera, const geometry::SE3& T_w_c,
                    cv::Mat* surface_id = nullptr);

}  // namespace cnnslam::synth
