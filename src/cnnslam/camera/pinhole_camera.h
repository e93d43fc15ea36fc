#pragma once
// Pinhole camera with OpenCV's radial-tangential distortion (k1 k2 p1 p2 k3).
// Pixel convention: integer coordinates are pixel centres, (0,0) is the centre of the top-left pixel.
#include <array>

#include <Eigen/Core>
#include <Eigen/LU>

namespace cnnslam::camera {

struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool isZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
  std::array<double, 5> asArray() const { return {k1, k2, p1, p2, k3}; }
};

class PinholeCamera {
 public:
  PinholeCamera() = default;
  // Throws cnnslam::Error on a non-positive size or focal length.
  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy, Distortion distortion = {});

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const Distortion& distortion() const { return distortion_; }
  bool isDistorted() const { return !distortion_.isZero(); }
  Eigen::Matrix3d K() const;

  // Ideal (undistorted) projection of a camera-frame point with z > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& p_c) const {
    return {fx_ * p_c.x() / p_c.z() + cx_, fy_ * p_c.y() / p_c.z() + cy_};
  }
  // The camera-frame point at pixel `uv` with z-depth `depth_m` (ideal model).
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv, double depth_m) const {
    return {(uv.x() - cx_) / fx_ * depth_m, (uv.y() - cy_) / fy_ * depth_m, depth_m};
  }
  bool inImage(const Eigen::Vector2d& uv, double border = 0.0) const {
    return uv.x() >= border && uv.y() >= border && uv.x() <= width_ - 1 - border && uv.y() <= height_ - 1 - border;
  }

  // Distortion applied to / removed from normalised image coordinates (x/z, y/z).
  Eigen::Vector2d distortNormalized(const Eigen::Vector2d& xn) const;
  Eigen::Vector2d undistortNormalized(const Eigen::Vector2d& xd) const;  // iterative inverse
  // Projection with distortion (where a point lands in the raw image).
  Eigen::Vector2d projectDistorted(const Eigen::Vector3d& p_c) const;

  // The same camera at another resolution (image resized, not cropped): focal lengths scale with the size and
  // the principal point follows pixel centres, c' = (c + 0.5) * s - 0.5. Distortion coefficients are unchanged.
  PinholeCamera scaled(int new_width, int new_height) const;
  // The same intrinsics with no distortion (what an undistorted image is described by).
  PinholeCamera withoutDistortion() const;

 private:
  int width_ = 0, height_ = 0;
  double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
  Distortion distortion_;
};

}  // namespace cnnslam::camera
