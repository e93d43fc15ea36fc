#pragma once
// SO(3), the group of 3D rotations, stored as a unit quaternion. Tangent vectors are rotation
// vectors omega (axis * angle). Conventions:
//   exp(hat(omega)) == exp(omega).matrix();  R * exp(omega) * R^-1 == exp(Adj() * omega);
//   exp(omega + d) ~= exp(J_l(omega) d) * exp(omega) ~= exp(omega) * exp(J_r(omega) d).
#include <cassert>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "cnnslam/geometry/lie_utils.h"

namespace cnnslam::geometry {

template <typename T>
class SO3T {
 public:
  using Scalar = T;
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using Matrix3 = Eigen::Matrix<T, 3, 3>;
  using Quaternion = Eigen::Quaternion<T>;
  using Tangent = Vector3;
  static constexpr int DoF = 3;

  SO3T() : q_(Quaternion::Identity()) {}
  // Normalises q; q must be nonzero.
  explicit SO3T(const Quaternion& q) : q_(q.normalized()) { assert(q.squaredNorm() > T(0)); }

  // The rotation nearest to m in the Frobenius norm (U V^T of its SVD, with det fixed to +1),
  // so a slightly non-orthonormal matrix (accumulated float error, a fitted rotation) is fine.
  static SO3T fromMatrix(const Matrix3& m) {
    Eigen::JacobiSVD<Matrix3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Matrix3 u = svd.matrixU();
    const Matrix3& v = svd.matrixV();
    if ((u * v.transpose()).determinant() < T(0)) u.col(2) = -u.col(2);
    return SO3T(Quaternion(Matrix3(u * v.transpose())));
  }

  static SO3T exp(const Vector3& omega) {
    const T theta_sq = omega.squaredNorm();
    const T theta = std::sqrt(theta_sq);
    T real;
    T imag_factor;  // sin(theta/2) / theta
    if (theta < smallAngle<T>()) {
      real = T(1) - theta_sq / T(8) + theta_sq * theta_sq / T(384);
      imag_factor = T(0.5) - theta_sq / T(48) + theta_sq * theta_sq / T(3840);
    } else {
      const T half = T(0.5) * theta;
      real = std::cos(half);
      imag_factor = std::sin(half) / theta;
    }
    return SO3T(Quaternion(real, imag_factor * omega.x(), imag_factor * omega.y(),
                           imag_factor * omega.z()));
  }

  // Rotation vector with angle in [0, pi]. atan2 keeps it accurate near pi, where w -> 0.
  Vector3 log() const {
    T w = q_.w();
    Vector3 v = q_.vec();
    if (w < T(0)) {  // q and -q are the same rotation; pick the one with angle <= pi
      w = -w;
      v = -v;
    }
    const T n_sq = v.squaredNorm();
    const T n = std::sqrt(n_sq);
    T factor;  // theta / n, theta = 2 atan2(n, w)
    if (n < smallAngle<T>()) {
      factor = T(2) / w * (T(1) - n_sq / (T(3) * w * w));
    } else {
      factor = T(2) * std::atan2(n, w) / n;
    }
    return factor * v;
  }

  static Matrix3 hat(const Vector3& w) {
    Matrix3 m;
    m << T(0), -w.z(), w.y(),  //
        w.z(), T(0), -w.x(),   //
        -w.y(), w.x(), T(0);
    return m;
  }
  // Inverse of hat; reads the antisymmetric part, so it tolerates a slightly non-skew m.
  static Vector3 vee(const Matrix3& m) {
    return Vector3(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)) * T(0.5);
  }

  Matrix3 matrix() const { return q_.toRotationMatrix(); }
  const Quaternion& quaternion() const { return q_; }
  SO3T inverse() const { return fromUnit(q_.conjugate()); }

  // Renormalises: cheap, and keeps long chains of products from drifting off the unit sphere.
  SO3T operator*(const SO3T& other) const { return SO3T(q_ * other.q_); }
  SO3T& operator*=(const SO3T& other) { return *this = *this * other; }
  Vector3 operator*(const Vector3& p) const { return q_ * p; }

  Matrix3 Adj() const { return matrix(); }

  // J_l = sum_k hat(omega)^k / (k+1)! = I + b W + c W^2.
  static Matrix3 leftJacobian(const Vector3& omega) {
    const T theta_sq = omega.squaredNorm();
    const auto k = detail::so3Coeffs(std::sqrt(theta_sq), theta_sq);
    const Matrix3 w = hat(omega);
    return Matrix3::Identity() + k.b * w + k.c * (w * w);
  }
  // J_l^-1 = I - W/2 + d W^2, finite up to (not including) theta = 2 pi.
  static Matrix3 leftJacobianInverse(const Vector3& omega) {
    const T theta_sq = omega.squaredNorm();
    const T d = detail::so3InvJacobianCoeff(std::sqrt(theta_sq), theta_sq);
    const Matrix3 w = hat(omega);
    return Matrix3::Identity() - T(0.5) * w + d * (w * w);
  }
  static Matrix3 rightJacobian(const Vector3& omega) { return leftJacobian(-omega); }
  static Matrix3 rightJacobianInverse(const Vector3& omega) { return leftJacobianInverse(-omega); }

  template <typename U>
  SO3T<U> cast() const {
    return SO3T<U>(q_.template cast<U>());
  }

 private:
  // For quaternions already unit length (conjugates): skips the normalisation.
  static SO3T fromUnit(const Quaternion& q) {
    SO3T r;
    r.q_ = q;
    return r;
  }

  Quaternion q_;
};

using SO3 = SO3T<double>;
using SO3f = SO3T<float>;

}  // namespace cnnslam::geometry
