#pragma once
// What the direct tracker needs of a key-frame, precomputed once per key-frame (or after its depth changes):
// per pyramid level, the selected high-gradient pixels (eq. 1 of the paper) as 3D points in the key-frame's
// camera frame, with their intensity and inverse-depth variance (for the residual-variance weighting).
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/image/pyramid.h"

namespace cnnslam::tracking {

struct LevelIntrinsics {
  float fx, fy, cx, cy;
  int width, height;
};
LevelIntrinsics levelIntrinsics(const camera::PinholeCamera& camera, int level);

struct SelectionSettings {
  float min_gradient = 5.0f;        // grey levels per pixel (central difference / 2)
  int max_points_level0 = 3000;     // cap at level 0; each coarser level gets a quarter, at least min_points
  int min_points = 150;
  float max_depth_jump = 0.05f;     // relative depth spread allowed inside a coarse pixel's footprint
};

// Structure of arrays so the tracking loop streams through memory.
struct LevelPoints {
  std::vector<Eigen::Vector3f> p_ref;    // point in the reference camera frame, metres
  std::vector<float> intensity;          // reference intensity, 0..255
  std::vector<float> inv_depth_var;      // variance of 1/z, 1/m^2
  std::vector<Eigen::Vector2f> uv;       // pixel in the level image (for debugging and overlap)
  size_t size() const { return p_ref.size(); }
  void clear();
};

class ReferenceFrame {
 public:
  ReferenceFrame() = default;
  // `depth_m` (CV_32F, 0 = unknown) and `depth_var_m2` (CV_32F; empty: a default relative variance) are at
  // level-0 resolution, the pyramid's size and the camera's size.
  void build(const image::Pyramid& pyramid, const camera::PinholeCamera& camera, const cv::Mat& depth_m,
             const cv::Mat& depth_var_m2, const SelectionSettings& settings = {});

  int numLevels() const { return static_cast<int>(levels_.size()); }
  const LevelPoints& level(int i) const { return levels_.at(static_cast<size_t>(i)); }
  const camera::PinholeCamera& camera() const { return camera_; }
  // Mean depth of the selected level-0 points (metres), for key-frame distance; 0 when there are none.
  double meanDepth() const { return mean_depth_m_; }
  size_t totalPoints() const;

 private:
  camera::PinholeCamera camera_;
  std::vector<LevelPoints> levels_;
  cv::Mat depth_level_, var_level_, next_depth_, next_var_;  // scratch, reused
  double mean_depth_m_ = 0.0;
};

}  // namespace cnnslam::tracking
