#pragma once
// Rendered views on a circle around the synthetic scene's centre piece, looking at it: a trajectory that
// comes back to where it started (loop closure tests).
#include <vector>

#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"

namespace cnnslam::test {

struct OrbitView {
  geometry::SE3 T_w_c;
  cv::Mat bgr, depth_m;
  cv::Mat gray8_detail;  // the same view rendered `detail` times larger, grey (as the odometry's key-frames have it)
};
struct Orbit {
  camera::PinholeCamera camera;
  std::vector<OrbitView> views;
};
// `views` poses evenly over `sweep_deg` degrees of the circle (radius chosen to keep clear of the scene);
// with detail > 1 each view's gray8_detail is rendered too.
Orbit renderOrbit(int views, double sweep_deg, int width = 320, int height = 240, unsigned seed = 4, int detail = 0);

}  // namespace cnnslam::test
