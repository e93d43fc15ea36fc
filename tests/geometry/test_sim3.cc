#include "cnnslam/geometry/sim3.h"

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
using Matrix7d = Eigen::Matrix<double, 7, 7>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Vector7d = Eigen::Matrix<double, 7, 1>;

constexpr double kPi = std::numbers::pi;

Vector7d tangent(const Vector3d& rho, const Vector3d& phi, double sigma) {
  Vector7d xi;
  xi << rho, phi, sigma;
  return xi;
}

TEST(Sim3, ActionAndMatrix) {
  const Sim3 s(SO3::exp(Vector3d(0, 0, kPi / 2)), Vector3d(1, 2, 3), 2.0);
  // x -> s R x + t.
  EXPECT_NEAR((s * Vector3d(1, 0, 0) - Vector3d(1, 4, 3)).norm(), 0.0, 1e-15);
  EXPECT_EQ(s.scale(), 2.0);
  const Matrix4d m = s.matrix();
  EXPECT_NEAR((m.topLeftCorner<3, 3>() - 2.0 * s.rotationMatrix()).norm(), 0.0, 1e-15);
  EXPECT_EQ(Vector3d(m.topRightCorner<3, 1>()), Vector3d(1, 2, 3));
  EXPECT_TRUE(m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 0.0));
  const Vector3d p(0.3, -0.4, 2.0);
  EXPECT_NEAR((s * p - (m * p.homogeneous()).head<3>()).norm(), 0.0, 1e-14);
}

TEST(Sim3, SE3RoundTrip) {
  const SE3 pose = SE3::exp(randomVector<Vector6d>(2.0));
  const Sim3 s = Sim3::fromSE3(pose, 3.0);
  EXPECT_EQ(s.scale(), 3.0);
  EXPECT_NEAR((s.toSE3().matrix() - pose.matrix()).norm(), 0.0, 0.0);
  EXPECT_NEAR((Sim3::fromSE3(pose).matrix() - pose.matrix()).norm(), 0.0, 0.0);
  // With zero sigma, Sim3 exp agrees with SE3 exp.
  const Vector6d xi = randomVector<Vector6d>(2.0);
  Vector7d xs;
  xs << xi, 0.0;
  EXPECT_NEAR((Sim3::exp(xs).matrix() - SE3::exp(xi).matrix()).norm(), 0.0, 1e-13);
}

TEST(Sim3, ExpOfPureScale) {
  const Sim3 s = Sim3::exp(tangent(Vector3d::Zero(), Vector3d::Zero(), std::log(2.0)));
  EXPECT_NEAR(s.scale(), 2.0, 1e-15);
  EXPECT_NEAR((s * Vector3d(1, 2, 3) - Vector3d(2, 4, 6)).norm(), 0.0, 1e-14);
}

TEST(Sim3, ExpLogRoundTrip) {
  for (int i = 0; i < 200; ++i) {
    const double angle = std::uniform_real_distribution<double>(0.0, kPi - 1e-3)(test::rng());
    const double sigma = std::uniform_real_distribution<double>(-2.0, 2.0)(test::rng());
    const Vector7d xi = tangent(randomVector<Vector3d>(3.0), axisAngle(angle), sigma);
    EXPECT_NEAR((Sim3::exp(xi).log() - xi).norm(), 0.0, 1e-11) << xi.transpose();
  }
  // Every branch of the translation Jacobian: tiny/large angle x tiny/unit/large sigma.
  for (double angle : {0.0, 1e-9, 1e-6, 1e-3, 0.5, 0.99, 1.01, kPi - 1e-3, kPi - 1e-6}) {
    for (double sigma : {0.0, 1e-9, -1e-6, 1e-3, 0.5, -0.99, 1.01, -1.5, 3.0}) {
      const Vector7d xi = tangent(randomVector<Vector3d>(3.0), axisAngle(angle), sigma);
      EXPECT_NEAR((Sim3::exp(xi).log() - xi).norm(), 0.0, 1e-8) << angle << " " << sigma;
    }
  }
  const Vector7d xi = tangent(randomVector<Vector3d>(3.0), axisAngle(kPi), 0.3);
  const Sim3 s = Sim3::exp(xi);
  EXPECT_NEAR((Sim3::exp(s.log()).matrix() - s.matrix()).norm(), 0.0, 1e-12);
}

TEST(Sim3, ExpMatchesMatrixExponentialOfHat) {
  for (double angle : {0.0, 1e-9, 1e-6, 1e-3, 0.5, 0.99, 1.01, 2.0, kPi - 1e-6}) {
    for (double sigma : {0.0, 1e-9, -1e-6, 1e-3, 0.5, -0.99, 1.01, -1.5, 3.0}) {
      const Vector7d xi = tangent(randomVector<Vector3d>(2.0), axisAngle(angle), sigma);
      const Matrix4d expected = test::expmSeries<4>(Sim3::hat(xi));
      EXPECT_NEAR((Sim3::exp(xi).matrix() - expected).norm() / expected.norm(), 0.0, 1e-13)
          << angle << " " << sigma;
    }
  }
  const Vector7d xi = randomVector<Vector7d>(2.0);
  EXPECT_NEAR((Sim3::vee(Sim3::hat(xi)) - xi).norm(), 0.0, 1e-15);
}

TEST(Sim3, CompositionAndInverse) {
  for (int i = 0; i < 50; ++i) {
    const Sim3 a = Sim3::exp(randomVector<Vector7d>(1.5));
    const Sim3 b = Sim3::exp(randomVector<Vector7d>(1.5));
    const Vector3d p = randomVector<Vector3d>(5.0);
    EXPECT_NEAR(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(((a * b) * p - a * (b * p)).norm(), 0.0, 1e-12);
    EXPECT_NEAR((a.inverse().matrix() - a.matrix().inverse()).norm(), 0.0, 1e-12);
    EXPECT_NEAR((a.inverse() * (a * p) - p).norm(), 0.0, 1e-12);
    EXPECT_NEAR((a * b).scale(), a.scale() * b.scale(), 1e-14);
  }
}

TEST(Sim3, Adjoint) {
  for (int i = 0; i < 50; ++i) {
    const Sim3 s = Sim3::exp(randomVector<Vector7d>(1.5));
    const Vector7d xi = randomVector<Vector7d>(1.0);
    const Sim3 lhs = s * Sim3::exp(xi) * s.inverse();
    const Sim3 rhs = Sim3::exp(s.Adj() * xi);
    EXPECT_NEAR((lhs.matrix() - rhs.matrix()).norm(), 0.0, 1e-11);
  }
}

TEST(Sim3, SmallAdjointIsLieBracket) {
  for (int i = 0; i < 20; ++i) {
    const Vector7d a = randomVector<Vector7d>(2.0);
    const Vector7d b = randomVector<Vector7d>(2.0);
    const Matrix4d bracket = Sim3::hat(a) * Sim3::hat(b) - Sim3::hat(b) * Sim3::hat(a);
    EXPECT_NEAR((Sim3::ad(a) * b - Sim3::vee(bracket)).norm(), 0.0, 1e-13);
  }
}

void expectJacobians(const Vector7d& xi, double tol) {
  const Matrix7d jl = Sim3::leftJacobian(xi);
  const Matrix7d jr = Sim3::rightJacobian(xi);
  EXPECT_NEAR((jl - test::numericLeftJacobian<Sim3>(xi)).norm(), 0.0, tol) << xi.transpose();
  EXPECT_NEAR((jr - test::numericRightJacobian<Sim3>(xi)).norm(), 0.0, tol) << xi.transpose();
  EXPECT_NEAR((Sim3::leftJacobianInverse(xi) * jl - Matrix7d::Identity()).norm(), 0.0, 1e-11);
  EXPECT_NEAR((Sim3::rightJacobianInverse(xi) * jr - Matrix7d::Identity()).norm(), 0.0, 1e-11);
  EXPECT_NEAR((jl - Sim3::exp(xi).Adj() * jr).norm(), 0.0, 1e-10);
}

TEST(Sim3, JacobiansMatchNumeric) {
  for (int i = 0; i < 30; ++i) expectJacobians(randomVector<Vector7d>(1.2), 1e-6);
  for (double angle : {0.0, 1e-9, 1e-3, 2.5}) {
    for (double sigma : {0.0, 1e-9, 0.7, -1.5}) {
      expectJacobians(tangent(randomVector<Vector3d>(2.0), axisAngle(angle), sigma), 1e-6);
    }
  }
}

TEST(Sim3, Interpolate) {
  const Sim3 a = Sim3::exp(randomVector<Vector7d>(1.0));
  const Sim3 b = Sim3::exp(randomVector<Vector7d>(1.0));
  EXPECT_NEAR((Sim3::interpolate(a, b, 0.0).matrix() - a.matrix()).norm(), 0.0, 1e-13);
  EXPECT_NEAR((Sim3::interpolate(a, b, 1.0).matrix() - b.matrix()).norm(), 0.0, 1e-12);
  const Sim3 m = Sim3::interpolate(a, b, 0.5);
  EXPECT_NEAR(((a.inverse() * m).log() - (m.inverse() * b).log()).norm(), 0.0, 1e-12);
  // Scale interpolates geometrically.
  EXPECT_NEAR(m.scale(), std::sqrt(a.scale() * b.scale()), 1e-13);
}

TEST(Sim3, FloatAgreesWithDouble) {
  for (int i = 0; i < 50; ++i) {
    const Vector7d xi = randomVector<Vector7d>(1.5);
    const Eigen::Matrix<float, 7, 1> xf = xi.cast<float>();
    const Sim3f sf = Sim3f::exp(xf);
    const Sim3 sd = Sim3::exp(xi);
    EXPECT_NEAR((sf.matrix().cast<double>() - sd.matrix()).norm() / sd.matrix().norm(), 0.0, 1e-5);
    EXPECT_NEAR((sf.log().cast<double>() - xi).norm(), 0.0, 1e-4);
    EXPECT_NEAR((sd.cast<float>().matrix().cast<double>() - sd.matrix()).norm() / sd.matrix().norm(), 0.0, 1e-6);
    EXPECT_NEAR((Sim3f::leftJacobian(xf).cast<double>() - Sim3::leftJacobian(xi)).norm(), 0.0, 1e-4);
  }
  for (double angle : {0.0, 1e-6, 5e-4, 2e-3}) {
    for (double sigma : {0.0, 1e-6, 1e-3, 1.2}) {
      const Vector7d xi = tangent(randomVector<Vector3d>(2.0), axisAngle(angle), sigma);
      const Sim3f sf = Sim3f::exp(xi.cast<float>());
      EXPECT_NEAR((sf.matrix().cast<double>() - Sim3::exp(xi).matrix()).norm(), 0.0, 1e-5) << angle << " " << sigma;
      EXPECT_NEAR((sf.log().cast<double>() - xi).norm(), 0.0, 1e-4) << angle << " " << sigma;
    }
  }
}

}  // namespace
}  // namespace cnnslam::geometry
