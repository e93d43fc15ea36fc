#pragma once
// SE(3), rigid motions x -> R x + t. Tangent xi = [rho (translational, 3); phi (rotation, 3)]
// (the Sophus/Barfoot order), hat(xi) = [[hat(phi), rho], [0, 0]]. Conventions:
//   exp(hat(xi)) == exp(xi).matrix();  T * exp(xi) * T^-1 == exp(T.Adj() * xi);
//   exp(xi + d) ~= exp(J_l(xi) d) * exp(xi) ~= exp(xi) * exp(J_r(xi) d).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "cnnslam/geometry/lie_utils.h"
#include "cnnslam/geometry/so3.h"

namespace cnnslam::geometry {

template <typename T>
class SE3T {
 public:
  using Scalar = T;
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using Matrix3 = Eigen::Matrix<T, 3, 3>;
  using Matrix4 = Eigen::Matrix<T, 4, 4>;
  using Matrix3x4 = Eigen::Matrix<T, 3, 4>;
  using Matrix6 = Eigen::Matrix<T, 6, 6>;
  using Quaternion = Eigen::Quaternion<T>;
  using Tangent = Eigen::Matrix<T, 6, 1>;
  using SO3Type = SO3T<T>;
  static constexpr int DoF = 6;

  SE3T() : t_(Vector3::Zero()) {}
  SE3T(const SO3Type& r, const Vector3& t) : r_(r), t_(t) {}
  SE3T(const Quaternion& q, const Vector3& t) : r_(q), t_(t) {}

  // Re-orthonormalises the rotation block; ignores the bottom row.
  static SE3T fromMatrix(const Matrix4& m) {
    return SE3T(SO3Type::fromMatrix(m.template topLeftCorner<3, 3>()), m.template topRightCorner<3, 1>());
  }

  static SE3T exp(const Tangent& xi) {
    const Vector3 rho = xi.template head<3>();
    const Vector3 phi = xi.template tail<3>();
    return SE3T(SO3Type::exp(phi), SO3Type::leftJacobian(phi) * rho);
  }

  Tangent log() const {
    const Vector3 phi = r_.log();
    Tangent xi;
    xi.template head<3>() = SO3Type::leftJacobianInverse(phi) * t_;
    xi.template tail<3>() = phi;
    return xi;
  }

  SE3T inverse() const {
    const SO3Type r_inv = r_.inverse();
    return SE3T(r_inv, -(r_inv * t_));
  }

  SE3T operator*(const SE3T& o) const { return SE3T(r_ * o.r_, r_ * o.t_ + t_); }
  SE3T& operator*=(const SE3T& o) { return *this = *this * o; }
  Vector3 operator*(const Vector3& p) const { return r_ * p + t_; }

  // [[R, hat(t) R], [0, R]] for the [rho; phi] order.
  Matrix6 Adj() const {
    const Matrix3 r = r_.matrix();
    Matrix6 a;
    a.template topLeftCorner<3, 3>() = r;
    a.template topRightCorner<3, 3>() = SO3Type::hat(t_) * r;
    a.template bottomLeftCorner<3, 3>().setZero();
    a.template bottomRightCorner<3, 3>() = r;
    return a;
  }

  // Small adjoint: ad(a) b == vee(hat(a) hat(b) - hat(b) hat(a)); [[hat(phi), hat(rho)], [0, hat(phi)]].
  static Matrix6 ad(const Tangent& xi) {
    const Matrix3 w = SO3Type::hat(xi.template tail<3>());
    Matrix6 a;
    a.template topLeftCorner<3, 3>() = w;
    a.template topRightCorner<3, 3>() = SO3Type::hat(xi.template head<3>());
    a.template bottomLeftCorner<3, 3>().setZero();
    a.template bottomRightCorner<3, 3>() = w;
    return a;
  }

  Matrix4 matrix() const {
    Matrix4 m = Matrix4::Identity();
    m.template topLeftCorner<3, 3>() = r_.matrix();
    m.template topRightCorner<3, 1>() = t_;
    return m;
  }
  Matrix3x4 matrix3x4() const {
    Matrix3x4 m;
    m.template leftCols<3>() = r_.matrix();
    m.col(3) = t_;
    return m;
  }

  const SO3Type& so3() const { return r_; }
  SO3Type& so3() { return r_; }
  Matrix3 rotationMatrix() const { return r_.matrix(); }
  const Vector3& translation() const { return t_; }
  Vector3& translation() { return t_; }
  Quaternion quaternion() const { return r_.quaternion(); }

  static Matrix4 hat(const Tangent& xi) {
    Matrix4 m = Matrix4::Zero();
    m.template topLeftCorner<3, 3>() = SO3Type::hat(xi.template tail<3>());
    m.template topRightCorner<3, 1>() = xi.template head<3>();
    return m;
  }
  static Tangent vee(const Matrix4& m) {
    Tangent xi;
    xi.template head<3>() = m.template topRightCorner<3, 1>();
    xi.template tail<3>() = SO3Type::vee(m.template topLeftCorner<3, 3>());
    return xi;
  }

  // Closed form (Barfoot & Furgale 2014): J_l = [[J_l(phi), Q], [0, J_l(phi)]].
  static Matrix6 leftJacobian(const Tangent& xi) {
    const Vector3 phi = xi.template tail<3>();
    const Matrix3 j = SO3Type::leftJacobian(phi);
    Matrix6 out;
    out.template topLeftCorner<3, 3>() = j;
    out.template topRightCorner<3, 3>() = qBlock(xi);
    out.template bottomLeftCorner<3, 3>().setZero();
    out.template bottomRightCorner<3, 3>() = j;
    return out;
  }
  // [[J^-1, -J^-1 Q J^-1], [0, J^-1]].
  static Matrix6 leftJacobianInverse(const Tangent& xi) {
    const Vector3 phi = xi.template tail<3>();
    const Matrix3 j_inv = SO3Type::leftJacobianInverse(phi);
    Matrix6 out;
    out.template topLeftCorner<3, 3>() = j_inv;
    out.template topRightCorner<3, 3>() = -j_inv * qBlock(xi) * j_inv;
    out.template bottomLeftCorner<3, 3>().setZero();
    out.template bottomRightCorner<3, 3>() = j_inv;
    return out;
  }
  static Matrix6 rightJacobian(const Tangent& xi) { return leftJacobian(-xi); }
  static Matrix6 rightJacobianInverse(const Tangent& xi) { return leftJacobianInverse(-xi); }

  // a * exp(s * log(a^-1 b)): s = 0 gives a, s = 1 gives b, along the constant-twist path.
  static SE3T interpolate(const SE3T& a, const SE3T& b, T s) {
    return a * exp(s * (a.inverse() * b).log());
  }

  template <typename U>
  SE3T<U> cast() const {
    return SE3T<U>(r_.template cast<U>(), t_.template cast<U>());
  }

 private:
  // The coupling block Q(rho, phi) of the SE(3) left Jacobian.
  static Matrix3 qBlock(const Tangent& xi) {
    const Vector3 phi = xi.template tail<3>();
    const T theta_sq = phi.squaredNorm();
    const auto k = detail::se3QCoeffs(std::sqrt(theta_sq), theta_sq);
    const Matrix3 p = SO3Type::hat(phi);
    const Matrix3 r = SO3Type::hat(xi.template head<3>());
    const Matrix3 pr = p * r;
    const Matrix3 rp = r * p;
    const Matrix3 prp = pr * p;
    return T(0.5) * r + k.c * (pr + rp + prp) + k.e * (p * pr + rp * p - T(3) * prp) +
           k.f * (prp * p + p * prp);
  }

  SO3Type r_;
  Vector3 t_;
};

using SE3 = SE3T<double>;
using SE3f = SE3T<float>;

}  // namespace cnnslam::geometry
