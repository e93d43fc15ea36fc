#include "cnnslam/camera/pinhole_camera.h"

#include <cmath>
#include <string>

#include "cnnslam/util/error.h"

namespace cnnslam::camera {

PinholeCamera::PinholeCamera(int width, int height, double fx, double fy, double cx, double cy, Distortion distortion)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(distortion) {
  if (width <= 0 || height <= 0)
    throw Error("camera: image size must be positive, got " + std::to_string(width) + "x" + std::to_string(height));
  if (!(std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy)))
    throw Error("camera: intrinsics must be finite numbers");
  // A negative fy is legal for a flipped image axis, but cnnslam expects y down; reject it clearly.
  if (fx <= 0 || fy <= 0) throw Error("camera: focal lengths must be positive, got fx=" + std::to_string(fx) +
                                      " fy=" + std::to_string(fy));
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K;
  K << fx_, 0, cx_, 0, fy_, cy_, 0, 0, 1;
  return K;
}

Eigen::Vector2d PinholeCamera::distortNormalized(const Eigen::Vector2d& xn) const {
  const auto& d = distortion_;
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
          y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y};
}

Eigen::Vector2d PinholeCamera::undistortNormalized(const Eigen::Vector2d& xd) const {
  if (distortion_.isZero()) return xd;
  // Gauss-Newton on distort(x) = xd with a numeric Jacobian; converges in a few steps for real lenses.
  Eigen::Vector2d x = xd;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d r = distortNormalized(x) - xd;
    if (r.squaredNorm() < 1e-24) break;
    const double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (distortNormalized(x + Eigen::Vector2d(h, 0)) - distortNormalized(x - Eigen::Vector2d(h, 0))) / (2 * h);
    J.col(1) = (distortNormalized(x + Eigen::Vector2d(0, h)) - distortNormalized(x - Eigen::Vector2d(0, h))) / (2 * h);
    x -= J.inverse() * r;
  }
  return x;
}

Eigen::Vector2d PinholeCamera::projectDistorted(const Eigen::Vector3d& p_c) const {
  const Eigen::Vector2d xd = distortNormalized({p_c.x() / p_c.z(), p_c.y() / p_c.z()});
  return {fx_ * xd.x() + cx_, fy_ * xd.y() + cy_};
}

PinholeCamera PinholeCamera::scaled(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width_;
  const double sy = static_cast<double>(new_height) / height_;
  return PinholeCamera(new_width, new_height, fx_ * sx, fy_ * sy, (cx_ + 0.5) * sx - 0.5, (cy_ + 0.5) * sy - 0.5,
                       distortion_);
}

PinholeCamera PinholeCamera::withoutDistortion() const {
  return PinholeCamera(width_, height_, fx_, fy_, cx_, cy_, Distortion{});
}

}  // namespace cnnslam::camera
