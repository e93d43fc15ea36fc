#pragma once
// Sim(3), similarity transforms x -> s R x + t. Tangent xi = [rho (3); phi (rotation, 3);
// sigma = log(s)], hat(xi) = [[hat(phi) + sigma I, rho], [0, 0]]. Conventions as for SE(3):
//   exp(hat(xi)) == exp(xi).matrix();  S * exp(xi) * S^-1 == exp(S.Adj() * xi);
//   exp(xi + d) ~= exp(J_l(xi) d) * exp(xi) ~= exp(xi) * exp(J_r(xi) d).
#include <cassert>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "cnnslam/geometry/lie_utils.h"
#include "cnnslam/geometry/se3.h"
#include "cnnslam/geometry/so3.h"

namespace cnnslam::geometry {

template <typename T>
class Sim3T {
 public:
  using Scalar = T;
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using Matrix3 = Eigen::Matrix<T, 3, 3>;
  using Matrix4 = Eigen::Matrix<T, 4, 4>;
  using Matrix7 = Eigen::Matrix<T, 7, 7>;
  using Quaternion = Eigen::Quaternion<T>;
  using Tangent = Eigen::Matrix<T, 7, 1>;
  using SO3Type = SO3T<T>;
  using SE3Type = SE3T<T>;
  static constexpr int DoF = 7;

  Sim3T() : t_(Vector3::Zero()), s_(T(1)) {}
  Sim3T(const SO3Type& r, const Vector3& t, T scale) : r_(r), t_(t), s_(scale) { assert(scale > T(0)); }

  static Sim3T fromSE3(const SE3Type& pose, T scale = T(1)) {
    return Sim3T(pose.so3(), pose.translation(), scale);
  }
  // Drops the scale: the rigid part (R, t).
  SE3Type toSE3() const { return SE3Type(r_, t_); }

  static Sim3T exp(const Tangent& xi) {
    const Vector3 rho = xi.template head<3>();
    const Vector3 phi = xi.template segment<3>(3);
    const T sigma = xi(6);
    return Sim3T(SO3Type::exp(phi), translationJacobian(phi, sigma) * rho, std::exp(sigma));
  }

  Tangent log() const {
    const Vector3 phi = r_.log();
    const T sigma = std::log(s_);
    Tangent xi;
    xi.template head<3>() = translationJacobian(phi, sigma).partialPivLu().solve(t_);
    xi.template segment<3>(3) = phi;
    xi(6) = sigma;
    return xi;
  }

  Sim3T inverse() const {
    const SO3Type r_inv = r_.inverse();
    const T s_inv = T(1) / s_;
    return Sim3T(r_inv, -s_inv * (r_inv * t_), s_inv);
  }

  Sim3T operator*(const Sim3T& o) const { return Sim3T(r_ * o.r_, s_ * (r_ * o.t_) + t_, s_ * o.s_); }
  Sim3T& operator*=(const Sim3T& o) { return *this = *this * o; }
  Vector3 operator*(const Vector3& p) const { return s_ * (r_ * p) + t_; }

  // [[s R, hat(t) R, -t], [0, R, 0], [0, 0, 1]].
  Matrix7 Adj() const {
    const Matrix3 r = r_.matrix();
    Matrix7 a = Matrix7::Zero();
    a.template block<3, 3>(0, 0) = s_ * r;
    a.template block<3, 3>(0, 3) = SO3Type::hat(t_) * r;
    a.template block<3, 1>(0, 6) = -t_;
    a.template block<3, 3>(3, 3) = r;
    a(6, 6) = T(1);
    return a;
  }

  // Small adjoint: ad(a) b == vee([hat(a), hat(b)]);
  // [[hat(phi) + sigma I, hat(rho), -rho], [0, hat(phi), 0], [0, 0, 0]].
  static Matrix7 ad(const Tangent& xi) {
    const Vector3 rho = xi.template head<3>();
    const Matrix3 w = SO3Type::hat(xi.template segment<3>(3));
    Matrix7 a = Matrix7::Zero();
    a.template block<3, 3>(0, 0) = w + xi(6) * Matrix3::Identity();
    a.template block<3, 3>(0, 3) = SO3Type::hat(rho);
    a.template block<3, 1>(0, 6) = -rho;
    a.template block<3, 3>(3, 3) = w;
    return a;
  }

  Matrix4 matrix() const {
    Matrix4 m = Matrix4::Identity();
    m.template topLeftCorner<3, 3>() = s_ * r_.matrix();
    m.template topRightCorner<3, 1>() = t_;
    return m;
  }

  T scale() const { return s_; }
  void setScale(T scale) {
    assert(scale > T(0));
    s_ = scale;
  }
  const SO3Type& so3() const { return r_; }
  SO3Type& so3() { return r_; }
  Matrix3 rotationMatrix() const { return r_.matrix(); }
  const Vector3& translation() const { return t_; }
  Vector3& translation() { return t_; }
  Quaternion quaternion() const { return r_.quaternion(); }

  static Matrix4 hat(const Tangent& xi) {
    Matrix4 m = Matrix4::Zero();
    m.template topLeftCorner<3, 3>() =
        SO3Type::hat(xi.template segment<3>(3)) + xi(6) * Matrix3::Identity();
    m.template topRightCorner<3, 1>() = xi.template head<3>();
    return m;
  }
  static Tangent vee(const Matrix4& m) {
    Tangent xi;
    xi.template head<3>() = m.template topRightCorner<3, 1>();
    xi.template segment<3>(3) = SO3Type::vee(m.template topLeftCorner<3, 3>());
    xi(6) = m.template topLeftCorner<3, 3>().trace() / T(3);
    return xi;
  }

  // J_l = sum_k ad(xi)^k / (k+1)!, summed until the terms stop mattering.
  static Matrix7 leftJacobian(const Tangent& xi) {
    const Matrix7 a = ad(xi);
    Matrix7 sum = Matrix7::Identity();
    Matrix7 term = Matrix7::Identity();
    for (int k = 1; k < kMaxSeriesTerms; ++k) {
      term = (term * a) / T(k + 1);
      sum += term;
      if (term.template lpNorm<Eigen::Infinity>() <=
          seriesEpsilon<T>() * sum.template lpNorm<Eigen::Infinity>()) {
        break;
      }
    }
    return sum;
  }
  static Matrix7 leftJacobianInverse(const Tangent& xi) { return leftJacobian(xi).inverse(); }
  static Matrix7 rightJacobian(const Tangent& xi) { return leftJacobian(-xi); }
  static Matrix7 rightJacobianInverse(const Tangent& xi) { return leftJacobianInverse(-xi); }

  // a * exp(s * log(a^-1 b)); the scale interpolates geometrically.
  static Sim3T interpolate(const Sim3T& a, const Sim3T& b, T s) {
    return a * exp(s * (a.inverse() * b).log());
  }

  template <typename U>
  Sim3T<U> cast() const {
    return Sim3T<U>(r_.template cast<U>(), t_.template cast<U>(), static_cast<U>(s_));
  }

  // V(phi, sigma) = sum_k (hat(phi) + sigma I)^k / (k+1)!, the matrix with t = V rho in exp.
  static Matrix3 translationJacobian(const Vector3& phi, T sigma) {
    const T theta_sq = phi.squaredNorm();
    const T theta = std::sqrt(theta_sq);
    const Matrix3 w = SO3Type::hat(phi);
    const Matrix3 id = Matrix3::Identity();
    // Small generator: the plain series, free of the 1/theta and 1/sigma of the closed form.
    if (theta_sq + sigma * sigma < T(1)) {
      const Matrix3 gen = w + sigma * id;
      Matrix3 sum = id;
      Matrix3 term = id;
      for (int k = 1; k < kMaxSeriesTerms; ++k) {
        term = (term * gen) / T(k + 1);
        sum += term;
        if (term.template lpNorm<Eigen::Infinity>() <= seriesEpsilon<T>()) break;
      }
      return sum;
    }
    // Closed form V = a I + b W + c W^2 from int_0^1 e^(sigma u) exp(u W) du, where
    // exp(u W) = I + sin(u theta)/theta W + (1 - cos(u theta))/theta^2 W^2.
    const T es = std::exp(sigma);
    const T a = std::abs(sigma) < smallAngle<T>() ? T(1) + sigma / T(2) + sigma * sigma / T(6)
                                                   : std::expm1(sigma) / sigma;
    T b;
    T c;
    if (theta < smallAngle<T>()) {
      // theta -> 0 limits; here |sigma| >~ 1, so these are well conditioned.
      b = (es * (sigma - T(1)) + T(1)) / (sigma * sigma);
      c = (es * (sigma * sigma - T(2) * sigma + T(2)) - T(2)) / (T(2) * sigma * sigma * sigma);
    } else {
      const T st = std::sin(theta);
      const T ct = std::cos(theta);
      const T den = sigma * sigma + theta_sq;
      const T int_sin = (es * (sigma * st - theta * ct) + theta) / den;
      const T int_cos = (es * (sigma * ct + theta * st) - sigma) / den;
      b = int_sin / theta;
      c = (a - int_cos) / theta_sq;
    }
    return a * id + b * w + c * (w * w);
  }

 private:
  static constexpr int kMaxSeriesTerms = 100;

  SO3Type r_;
  Vector3 t_;
  T s_;
};

using Sim3 = Sim3T<double>;
using Sim3f = Sim3T<float>;

}  // namespace cnnslam::geometry
