#include "cnnslam/geometry/se3.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "lie_test_utils.h"

namespace cnnslam::geometry {
namespace {

using test::axisAngle;
using test::randomVector;
using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Vector3d;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

constexpr double kPi = std::numbers::pi;

Vector6d tangent(const Vector3d& rho, const Vector3d& phi) {
  Vector6d xi;
  xi << rho, phi;
  return xi;
}

TEST(SE3, ActionAndMatrix) {
  const SE3 t(SO3::exp(Vector3d(0, 0, kPi / 2)), Vector3d(1, 2, 3));
  // x -> R x + t with R a quarter turn about z.
  EXPECT_NEAR((t * Vector3d(1, 0, 0) - Vector3d(1, 3, 3)).norm(), 0.0, 1e-15);
  const Matrix4d m = t.matrix();
  EXPECT_NEAR((m.topLeftCorner<3, 3>() - t.rotationMatrix()).norm(), 0.0, 0.0);
  EXPECT_EQ(Vector3d(m.topRightCorner<3, 1>()), Vector3d(1, 2, 3));
  EXPECT_TRUE(m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 0.0));
  EXPECT_EQ(t.matrix3x4(), m.topRows<3>());
  const SE3 q(t.quaternion(), t.translation());
  EXPECT_TRUE(q.matrix().isApprox(m, 1e-15));
}

TEST(SE3, ExpOfPureTranslation) {
  const SE3 t = SE3::exp(tangent(Vector3d(1, -2, 3), Vector3d::Zero()));
  EXPECT_EQ(t.translation(), Vector3d(1, -2, 3));
  EXPECT_TRUE(t.rotationMatrix().isApprox(Matrix3d::Identity(), 0.0));
}

TEST(SE3, ExpLogRoundTrip) {
  for (int i = 0; i < 200; ++i) {
    const double angle = std::uniform_real_distribution<double>(0.0, kPi - 1e-3)(test::rng());
    const Vector6d xi = tangent(randomVector<Vector3d>(3.0), axisAngle(angle));
    EXPECT_NEAR((SE3::exp(xi).log() - xi).norm(), 0.0, 1e-11) << xi.transpose();
  }
  for (double angle : {0.0, 1e-9, 1e-6, 1e-3, 9e-3, 1.1e-2, kPi - 1e-3, kPi - 1e-6}) {
    const Vector6d xi = tangent(randomVector<Vector3d>(3.0), axisAngle(angle));
    EXPECT_NEAR((SE3::exp(xi).log() - xi).norm(), 0.0, 1e-8) << angle;
  }
  // Exactly pi: the log may flip the rotation axis, but the group element must come back.
  const Vector6d xi = tangent(randomVector<Vector3d>(3.0), axisAngle(kPi));
  const SE3 t = SE3::exp(xi);
  EXPECT_NEAR((SE3::exp(t.log()).matrix() - t.matrix()).norm(), 0.0, 1e-12);
}

TEST(SE3, ExpMatchesMatrixExponentialOfHat) {
  for (int i = 0; i < 50; ++i) {
    const Vector6d xi = randomVector<Vector6d>(2.0);
    EXPECT_NEAR((SE3::exp(xi).matrix() - test::expmSeries<4>(SE3::hat(xi))).norm(), 0.0, 1e-12);
  }
  const Vector6d xi = randomVector<Vector6d>(2.0);
  EXPECT_EQ(SE3::vee(SE3::hat(xi)), xi);
}

TEST(SE3, CompositionAndInverse) {
  for (int i = 0; i < 50; ++i) {
    const SE3 a = SE3::exp(randomVector<Vector6d>(2.0));
    const SE3 b = SE3::exp(randomVector<Vector6d>(2.0));
    const Vector3d p = randomVector<Vector3d>(5.0);
    EXPECT_NEAR(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 0.0, 1e-13);
    EXPECT_NEAR(((a * b) * p - a * (b * p)).norm(), 0.0, 1e-13);
    EXPECT_NEAR((a.inverse().matrix() - a.matrix().inverse()).norm(), 0.0, 1e-13);
    EXPECT_NEAR((a.inverse() * (a * p) - p).norm(), 0.0, 1e-13);
    EXPECT_NEAR((a * p - a.matrix3x4() * p.homogeneous()).norm(), 0.0, 1e-13);
  }
}

TEST(SE3, FromMatrix) {
  const SE3 t = SE3::exp(randomVector<Vector6d>(2.0));
  EXPECT_NEAR((SE3::fromMatrix(t.matrix()).matrix() - t.matrix()).norm(), 0.0, 1e-14);
  Matrix4d noisy = t.matrix();
  noisy.topLeftCorner<3, 3>() += 1e-4 * Matrix3d::Random();
  const SE3 fixed = SE3::fromMatrix(noisy);
  const Matrix3d r = fixed.rotationMatrix();
  EXPECT_NEAR((r * r.transpose() - Matrix3d::Identity()).norm(), 0.0, 1e-14);
  EXPECT_EQ(fixed.translation(), t.translation());
}

TEST(SE3, MutableTranslation) {
  SE3 t;
  t.translation() = Vector3d(4, 5, 6);
  t.translation().x() += 1;
  EXPECT_EQ(t * Vector3d::Zero(), Vector3d(5, 5, 6));
}

TEST(SE3, Adjoint) {
  for (int i = 0; i < 50; ++i) {
    const SE3 t = SE3::exp(randomVector<Vector6d>(2.0));
    const Vector6d xi = randomVector<Vector6d>(1.0);
    const SE3 lhs = t * SE3::exp(xi) * t.inverse();
    const SE3 rhs = SE3::exp(t.Adj() * xi);
    EXPECT_NEAR((lhs.matrix() - rhs.matrix()).norm(), 0.0, 1e-12);
  }
}

TEST(SE3, SmallAdjointIsLieBracket) {
  for (int i = 0; i < 20; ++i) {
    const Vector6d a = randomVector<Vector6d>(2.0);
    const Vector6d b = randomVector<Vector6d>(2.0);
    const Matrix4d bracket = SE3::hat(a) * SE3::hat(b) - SE3::hat(b) * SE3::hat(a);
    EXPECT_NEAR((SE3::ad(a) * b - SE3::vee(bracket)).norm(), 0.0, 1e-13);
  }
}

void expectJacobians(const Vector6d& xi, double tol) {
  const Matrix6d jl = SE3::leftJacobian(xi);
  const Matrix6d jr = SE3::rightJacobian(xi);
  EXPECT_NEAR((jl - test::numericLeftJacobian<SE3>(xi)).norm(), 0.0, tol) << xi.transpose();
  EXPECT_NEAR((jr - test::numericRightJacobian<SE3>(xi)).norm(), 0.0, tol) << xi.transpose();
  EXPECT_NEAR((SE3::leftJacobianInverse(xi) * jl - Matrix6d::Identity()).norm(), 0.0, 1e-11);
  EXPECT_NEAR((SE3::rightJacobianInverse(xi) * jr - Matrix6d::Identity()).norm(), 0.0, 1e-11);
  // J_l = Adj(exp(xi)) J_r.
  EXPECT_NEAR((jl - SE3::exp(xi).Adj() * jr).norm(), 0.0, 1e-11);
}

TEST(SE3, JacobiansMatchNumeric) {
  for (int i = 0; i < 50; ++i) expectJacobians(randomVector<Vector6d>(1.5), 1e-6);
  for (double angle : {0.0, 1e-9, 1e-6, 1e-4, 9e-3, 1.1e-2, 0.5, 2.5}) {
    expectJacobians(tangent(randomVector<Vector3d>(2.0), axisAngle(angle)), 1e-6);
  }
}

TEST(SE3, Interpolate) {
  const SE3 a = SE3::exp(randomVector<Vector6d>(1.0));
  const SE3 b = SE3::exp(randomVector<Vector6d>(1.0));
  EXPECT_NEAR((SE3::interpolate(a, b, 0.0).matrix() - a.matrix()).norm(), 0.0, 1e-13);
  EXPECT_NEAR((SE3::interpolate(a, b, 1.0).matrix() - b.matrix()).norm(), 0.0, 1e-12);
  // The midpoint m satisfies a^-1 m == m^-1 b (equal steps along the same twist).
  const SE3 m = SE3::interpolate(a, b, 0.5);
  EXPECT_NEAR(((a.inverse() * m).log() - (m.inverse() * b).log()).norm(), 0.0, 1e-12);
  // Pure translation interpolates linearly.
  const SE3 c(SO3(), Vector3d(2, 4, 6));
  EXPECT_NEAR((SE3::interpolate(SE3(), c, 0.25).translation() - Vector3d(0.5, 1, 1.5)).norm(), 0.0, 1e-15);
}

TEST(SE3, FloatAgreesWithDouble) {
  for (int i = 0; i < 50; ++i) {
    const Vector6d xi = randomVector<Vector6d>(1.5);
    const Eigen::Matrix<float, 6, 1> xf = xi.cast<float>();
    const SE3f tf = SE3f::exp(xf);
    const SE3 td = SE3::exp(xi);
    EXPECT_NEAR((tf.matrix().cast<double>() - td.matrix()).norm(), 0.0, 1e-5);
    EXPECT_NEAR((tf.log().cast<double>() - xi).norm(), 0.0, 1e-5);
    EXPECT_NEAR((td.cast<float>().matrix() - tf.matrix()).norm(), 0.0, 1e-5);
    EXPECT_NEAR((SE3f::leftJacobian(xf).cast<double>() - SE3::leftJacobian(xi)).norm(), 0.0, 1e-5);
    EXPECT_NEAR((SE3f::rightJacobianInverse(xf).cast<double>() - SE3::rightJacobianInverse(xi)).norm(), 0.0, 1e-5);
  }
  for (double angle : {0.0, 1e-6, 5e-4, 2e-3, 0.09, 0.11}) {
    const Vector6d xi = tangent(randomVector<Vector3d>(2.0), axisAngle(angle));
    EXPECT_NEAR((SE3f::leftJacobian(xi.cast<float>()).cast<double>() - SE3::leftJacobian(xi)).norm(), 0.0, 1e-5)
        << angle;
  }
}

}  // namespace
}  // namespace cnnslam::geometry
