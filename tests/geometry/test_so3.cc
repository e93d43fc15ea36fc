#include "cnnslam/geometry/so3.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "lie_test_utils.h"

namespace cnnslam::geometry {
namespace {

using test::axisAngle;
using test::randomVector;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kPi = std::numbers::pi;

TEST(SO3, IdentityAndDefault) {
  const SO3 r;
  EXPECT_TRUE(r.matrix().isApprox(Matrix3d::Identity(), 0.0));
  EXPECT_EQ(r.log(), Vector3d::Zero());
  EXPECT_TRUE(SO3::exp(Vector3d::Zero()).matrix().isApprox(Matrix3d::Identity(), 0.0));
}

TEST(SO3, KnownRotation) {
  // 90 degrees about z maps x to y.
  const SO3 r = SO3::exp(Vector3d(0, 0, kPi / 2));
  EXPECT_NEAR((r * Vector3d(1, 0, 0) - Vector3d(0, 1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((r.matrix() * Vector3d(0, 1, 0) - Vector3d(-1, 0, 0)).norm(), 0.0, 1e-15);
}

TEST(SO3, ExpLogRoundTripRandom) {
  for (int i = 0; i < 200; ++i) {
    const Vector3d w = axisAngle(std::uniform_real_distribution<double>(0.0, kPi - 1e-3)(test::rng()));
    const Vector3d back = SO3::exp(w).log();
    EXPECT_NEAR((back - w).norm(), 0.0, 1e-12) << w.transpose();
  }
}

TEST(SO3, ExpLogTinyAngles) {
  for (double angle : {1e-9, 1e-7, 1e-5, 3e-5, 1e-4, 1e-3}) {
    const Vector3d w = axisAngle(angle);
    const SO3 r = SO3::exp(w);
    EXPECT_NEAR((r.log() - w).norm() / angle, 0.0, 1e-9) << angle;
    // Against the Rodrigues matrix to first order: I + hat(w).
    EXPECT_NEAR((r.matrix() - (Matrix3d::Identity() + SO3::hat(w))).norm(), 0.0, angle * angle);
  }
}

TEST(SO3, LogNearPi) {
  for (double angle : {kPi - 1e-3, kPi - 1e-6, kPi - 1e-9}) {
    for (int i = 0; i < 20; ++i) {
      const Vector3d w = axisAngle(angle);
      const Vector3d back = SO3::exp(w).log();
      EXPECT_NEAR((back - w).norm(), 0.0, 1e-8) << angle;
    }
  }
  // Also from a matrix (the quaternion then comes from Eigen's matrix conversion).
  const Vector3d w = axisAngle(kPi - 1e-6);
  const SO3 r = SO3::fromMatrix(SO3::exp(w).matrix());
  EXPECT_NEAR((r.log() - w).norm(), 0.0, 1e-8);
}

TEST(SO3, LogExactlyPi) {
  for (int i = 0; i < 20; ++i) {
    const Vector3d w = axisAngle(kPi);
    const Vector3d back = SO3::exp(w).log();
    EXPECT_NEAR(back.norm(), kPi, 1e-12);
    // Either w or -w: both are the same rotation.
    EXPECT_NEAR(std::min((back - w).norm(), (back + w).norm()), 0.0, 1e-12);
    EXPECT_TRUE(SO3::exp(back).matrix().isApprox(SO3::exp(w).matrix(), 1e-12));
  }
  // Exact half turn about x built by hand: the log must be (+-pi, 0, 0).
  Matrix3d m;
  m << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Vector3d back = SO3::fromMatrix(m).log();
  EXPECT_NEAR(std::abs(back.x()), kPi, 1e-12);
  EXPECT_NEAR(back.tail<2>().norm(), 0.0, 1e-12);
}

TEST(SO3, ExpMatchesMatrixExponentialOfHat) {
  for (int i = 0; i < 50; ++i) {
    const Vector3d w = randomVector<Vector3d>(2.0);
    const Matrix3d expected = test::expmSeries<3>(SO3::hat(w));
    EXPECT_NEAR((SO3::exp(w).matrix() - expected).norm(), 0.0, 1e-12);
  }
}

TEST(SO3, HatVee) {
  const Vector3d w(1.5, -2.0, 0.25);
  const Vector3d p(0.3, 0.7, -1.1);
  EXPECT_NEAR((SO3::hat(w) * p - w.cross(p)).norm(), 0.0, 1e-15);
  EXPECT_EQ(SO3::vee(SO3::hat(w)), w);
  EXPECT_TRUE((SO3::hat(w) + SO3::hat(w).transpose()).isZero(0.0));
}

TEST(SO3, CompositionAndInverse) {
  for (int i = 0; i < 50; ++i) {
    const SO3 a = SO3::exp(randomVector<Vector3d>(2.0));
    const SO3 b = SO3::exp(randomVector<Vector3d>(2.0));
    const Vector3d p = randomVector<Vector3d>(5.0);
    EXPECT_NEAR(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 0.0, 1e-14);
    EXPECT_NEAR(((a * b) * p - a * (b * p)).norm(), 0.0, 1e-13);
    EXPECT_NEAR((a.inverse().matrix() - a.matrix().transpose()).norm(), 0.0, 1e-14);
    EXPECT_NEAR((a * a.inverse()).log().norm(), 0.0, 1e-14);
    EXPECT_NEAR((a * p - a.matrix() * p).norm(), 0.0, 1e-13);
    EXPECT_NEAR(std::abs(a.matrix().determinant() - 1.0), 0.0, 1e-14);
  }
}

TEST(SO3, Adjoint) {
  for (int i = 0; i < 50; ++i) {
    const SO3 r = SO3::exp(randomVector<Vector3d>(2.0));
    const Vector3d w = randomVector<Vector3d>(1.0);
    const SO3 lhs = r * SO3::exp(w) * r.inverse();
    const SO3 rhs = SO3::exp(r.Adj() * w);
    EXPECT_NEAR((lhs.matrix() - rhs.matrix()).norm(), 0.0, 1e-13);
  }
}

void expectJacobians(const Vector3d& w, double tol) {
  const Matrix3d jl = SO3::leftJacobian(w);
  const Matrix3d jr = SO3::rightJacobian(w);
  EXPECT_NEAR((jl - test::numericLeftJacobian<SO3>(w)).norm(), 0.0, tol) << w.transpose();
  EXPECT_NEAR((jr - test::numericRightJacobian<SO3>(w)).norm(), 0.0, tol) << w.transpose();
  EXPECT_NEAR((SO3::leftJacobianInverse(w) * jl - Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((SO3::rightJacobianInverse(w) * jr - Matrix3d::Identity()).norm(), 0.0, 1e-12);
  // J_l = R J_r.
  EXPECT_NEAR((jl - SO3::exp(w).matrix() * jr).norm(), 0.0, 1e-12);
}

TEST(SO3, JacobiansMatchNumeric) {
  for (int i = 0; i < 50; ++i) expectJacobians(randomVector<Vector3d>(1.5), 1e-7);
  // Around every branch switch of the coefficients, and near pi.
  for (double angle : {0.0, 1e-9, 1e-6, 9e-3, 1.1e-2, 0.5, 3.0}) expectJacobians(axisAngle(angle), 1e-7);
}

TEST(SO3, JacobianInverseFiniteAtPi) {
  const Vector3d w = axisAngle(kPi);
  const Matrix3d jinv = SO3::leftJacobianInverse(w);
  EXPECT_TRUE(jinv.allFinite());
  EXPECT_NEAR((jinv * SO3::leftJacobian(w) - Matrix3d::Identity()).norm(), 0.0, 1e-12);
}

TEST(SO3, FromMatrixReorthonormalises) {
  for (int i = 0; i < 20; ++i) {
    const SO3 r = SO3::exp(randomVector<Vector3d>(2.0));
    const Matrix3d noisy = r.matrix() + 1e-3 * Matrix3d::Random();
    const SO3 fixed = SO3::fromMatrix(noisy);
    const Matrix3d m = fixed.matrix();
    EXPECT_NEAR((m * m.transpose() - Matrix3d::Identity()).norm(), 0.0, 1e-14);
    EXPECT_NEAR(m.determinant(), 1.0, 1e-14);
    EXPECT_NEAR((fixed * r.inverse()).log().norm(), 0.0, 3e-3);
  }
  // An exact rotation comes back unchanged.
  const SO3 r = SO3::exp(Vector3d(0.3, -0.2, 1.0));
  EXPECT_NEAR((SO3::fromMatrix(r.matrix()).matrix() - r.matrix()).norm(), 0.0, 1e-14);
  // Scaled rotation: the nearest rotation ignores a uniform scale.
  EXPECT_NEAR((SO3::fromMatrix(2.5 * r.matrix()).matrix() - r.matrix()).norm(), 0.0, 1e-14);
}

TEST(SO3, QuaternionConstructorNormalises) {
  const SO3 r(Eigen::Quaterniond(2.0, 0.0, 0.0, 2.0));
  EXPECT_NEAR(r.quaternion().norm(), 1.0, 1e-15);
  EXPECT_NEAR((r.log() - Vector3d(0, 0, kPi / 2)).norm(), 0.0, 1e-15);
}

TEST(SO3, FloatAgreesWithDouble) {
  for (int i = 0; i < 50; ++i) {
    const Vector3d w = randomVector<Vector3d>(1.5);
    const SO3f rf = SO3f::exp(w.cast<float>());
    const SO3 rd = SO3::exp(w);
    EXPECT_NEAR((rf.matrix().cast<double>() - rd.matrix()).norm(), 0.0, 1e-6);
    EXPECT_NEAR((rf.log().cast<double>() - w).norm(), 0.0, 1e-5);
    EXPECT_NEAR((rd.cast<float>().matrix() - rf.matrix()).norm(), 0.0, 1e-6);
    EXPECT_NEAR((SO3f::leftJacobian(w.cast<float>()).cast<double>() - SO3::leftJacobian(w)).norm(), 0.0, 1e-6);
    EXPECT_NEAR((SO3f::leftJacobianInverse(w.cast<float>()).cast<double>() - SO3::leftJacobianInverse(w)).norm(),
                0.0, 1e-5);
  }
  for (double angle : {0.0, 1e-7, 5e-4, 2e-3, 0.09, 0.11}) {
    const Vector3d w = axisAngle(angle);
    EXPECT_NEAR((SO3f::exp(w.cast<float>()).log().cast<double>() - w).norm(), 0.0, 1e-7 + 1e-6 * angle);
    EXPECT_NEAR((SO3f::leftJacobian(w.cast<float>()).cast<double>() - SO3::leftJacobian(w)).norm(), 0.0, 1e-6);
  }
}

}  // namespace
}  // namespace cnnslam::geometry
