#pragma once
// Helpers shared by the Lie group tests: random tangents and central-difference Jacobians
// of exp, written against the group interface (exp, log, inverse, operator*).
#include <cmath>
#include <random>

#include <Eigen/Core>

namespace cnnslam::geometry::test {

inline std::mt19937& rng() {
  static std::mt19937 gen(12345);
  return gen;
}

// Components uniform in [-range, range].
template <typename Vec>
Vec randomVector(double range) {
  std::uniform_real_distribution<double> dist(-range, range);
  Vec v;
  for (int i = 0; i < v.size(); ++i) v(i) = static_cast<typename Vec::Scalar>(dist(rng()));
  return v;
}

// A unit 3-vector times angle.
inline Eigen::Vector3d axisAngle(double angle) {
  Eigen::Vector3d axis = randomVector<Eigen::Vector3d>(1.0);
  while (axis.norm() < 0.1) axis = randomVector<Eigen::Vector3d>(1.0);
  return axis.normalized() * angle;
}

// Left: column i = d/dh log(exp(xi + h e_i) exp(xi)^-1) at h = 0.
template <typename Group>
Eigen::Matrix<double, Group::DoF, Group::DoF> numericLeftJacobian(
    const typename Group::Tangent& xi, double h = 1e-6) {
  Eigen::Matrix<double, Group::DoF, Group::DoF> j;
  const Group base_inv = Group::exp(xi).inverse();
  for (int i = 0; i < Group::DoF; ++i) {
    typename Group::Tangent d = Group::Tangent::Zero();
    d(i) = h;
    j.col(i) = ((Group::exp(xi + d) * base_inv).log() - (Group::exp(xi - d) * base_inv).log()) / (2 * h);
  }
  return j;
}

// Right: column i = d/dh log(exp(xi)^-1 exp(xi + h e_i)) at h = 0.
template <typename Group>
Eigen::Matrix<double, Group::DoF, Group::DoF> numericRightJacobian(
    const typename Group::Tangent& xi, double h = 1e-6) {
  Eigen::Matrix<double, Group::DoF, Group::DoF> j;
  const Group base_inv = Group::exp(xi).inverse();
  for (int i = 0; i < Group::DoF; ++i) {
    typename Group::Tangent d = Group::Tangent::Zero();
    d(i) = h;
    j.col(i) = ((base_inv * Group::exp(xi + d)).log() - (base_inv * Group::exp(xi - d)).log()) / (2 * h);
  }
  return j;
}

// Matrix exponential by scaling and squaring of a Taylor series, independent of the closed forms.
template <int N>
Eigen::Matrix<double, N, N> expmSeries(const Eigen::Matrix<double, N, N>& a) {
  int squarings = 0;
  double norm = a.template lpNorm<Eigen::Infinity>();
  while (norm > 0.1) {
    norm /= 2;
    ++squarings;
  }
  const Eigen::Matrix<double, N, N> scaled = a / std::pow(2.0, squarings);
  Eigen::Matrix<double, N, N> sum = Eigen::Matrix<double, N, N>::Identity();
  Eigen::Matrix<double, N, N> term = sum;
  for (int k = 1; k < 30; ++k) {
    term = term * scaled / k;
    sum += term;
  }
  for (int i = 0; i < squarings; ++i) sum = sum * sum;
  return sum;
}

}  // namespace cnnslam::geometry::test
