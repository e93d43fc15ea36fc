#include "cnnslam/optimize/bundle_adjustment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Cholesky>

#include "cnnslam/util/error.h"

namespace cnnslam::optimize {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFocal = 500;

double angleDeg(const geometry::SO3& r) { return r.log().norm() * 180.0 / kPi; }

// Five key-frames 0.1 m apart, turning a little, looking at points 1.5-4 m away; each point hosted by one
// key-frame and seen by all others with 0.5 px noise; a share of the observations replaced by wrong ones.
struct Window {
  std::vector<geometry::SE3> truth;
  std::vector<BundleKeyframe> keyframes;
  std::vector<BundlePoint> points;
  std::vector<double> true_depth;
  std::vector<BundleObservation> observations;
  std::vector<bool> wrong;
};

Window makeWindow(double prior_sigma, double wrong_share, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Window w;
  for (int k = 0; k < 5; ++k)
    w.truth.push_back(geometry::SE3(geometry::SO3::exp(Eigen::Vector3d(0.01 * k, 0.03 * k, -0.005 * k)),
                                    Eigen::Vector3d(0.1 * k, 0.02 * k, 0.01 * k)));
  for (int k = 0; k < 5; ++k) {
    BundleKeyframe kf;
    kf.fixed = k == 0;
    kf.T_w_c = w.truth[static_cast<std::size_t>(k)];
    if (k > 0)  // a start 2 degrees and 3 cm off, as the odometry's might be
      kf.T_w_c = geometry::SE3(geometry::SO3::exp(Eigen::Vector3d(0.02, -0.025, 0.01)), Eigen::Vector3d(0.03, -0.02, 0.02)) *
                 kf.T_w_c;
    w.keyframes.push_back(kf);
  }
  while (w.points.size() < 400) {
    const int host = static_cast<int>(w.points.size() % 5);
    const geometry::SE3& T_w_h = w.truth[static_cast<std::size_t>(host)];
    const Eigen::Vector2d xn(uni(rng) * 0.8 - 0.4, uni(rng) * 0.6 - 0.3);
    const double depth = 1.5 + 2.5 * uni(rng);
    const Eigen::Vector3d X_w = T_w_h * (Eigen::Vector3d(xn.x(), xn.y(), 1.0) * depth);
    BundlePoint p;
    p.host = host;
    p.xn_host = xn;
    p.depth_prior = p.depth = depth * std::exp(prior_sigma * noise(rng));
    const int index = static_cast<int>(w.points.size());
    for (int k = 0; k < 5; ++k) {
      if (k == host) continue;
      const Eigen::Vector3d X = w.truth[static_cast<std::size_t>(k)].inverse() * X_w;
      BundleObservation o;
      o.point = index;
      o.keyframe = k;
      o.xn = X.head<2>() / X.z() + Eigen::Vector2d(noise(rng), noise(rng)) * (0.5 / kFocal);
      const bool wrong = uni(rng) < wrong_share;
      if (wrong) o.xn += Eigen::Vector2d(uni(rng) - 0.5, uni(rng) - 0.5) * 0.2;  // tens of pixels off
      w.observations.push_back(o);
      w.wrong.push_back(wrong);
    }
    w.points.push_back(p);
    w.true_depth.push_back(depth);
  }
  return w;
}

BundleSettings settings() {
  BundleSettings s;
  s.focal_px = kFocal;
  return s;
}

TEST(BundleAdjustment, RecoversTheRelativePosesFromAStartTwoDegreesOffWithDepthPriorsQuarterOff) {
  const Window w = makeWindow(0.25, 0.05, 3);
  const BundleResult r = bundleAdjust(w.keyframes, w.points, w.observations, settings());
  ASSERT_TRUE(r.usable) << r.message;
  EXPECT_LT(r.final_rms_px, 1.0);
  EXPECT_GT(r.initial_rms_px, 5.0);
  for (int k = 1; k < 5; ++k) {
    const geometry::SE3 truth = w.truth[0].inverse() * w.truth[static_cast<std::size_t>(k)];
    const geometry::SE3 start = w.keyframes[0].T_w_c.inverse() * w.keyframes[static_cast<std::size_t>(k)].T_w_c;
    const geometry::SE3 est = r.T_w_c[0].inverse() * r.T_w_c[static_cast<std::size_t>(k)];
    const double direction_deg =
        std::acos(std::clamp(est.translation().normalized().dot(truth.translation().normalized()), -1.0, 1.0)) * 180 / kPi;
    const double start_direction_deg =
        std::acos(std::clamp(start.translation().normalized().dot(truth.translation().normalized()), -1.0, 1.0)) * 180 / kPi;
    EXPECT_LT(angleDeg(est.so3().inverse() * truth.so3()), 0.1) << "key-frame " << k;
    EXPECT_GT(angleDeg(start.so3().inverse() * truth.so3()), 1.0) << "key-frame " << k;
    EXPECT_LT(direction_deg, 1.0) << "key-frame " << k;
    EXPECT_GT(start_direction_deg, 3.0) << "key-frame " << k;
    // The window's scale is the priors' average: 400 points a quarter off each.
    EXPECT_NEAR(est.translation().norm() / truth.translation().norm(), 1.0, 0.05) << "key-frame " << k;
  }
  // The refined depths are the triangulated ones, far better than the priors.
  double prior_err = 0, est_err = 0;
  for (std::size_t p = 0; p < w.points.size(); ++p) {
    prior_err += std::abs(std::log(w.points[p].depth_prior / w.true_depth[p]));
    if (r.depth[p] > 0) est_err += std::abs(std::log(r.depth[p] / w.true_depth[p]));
  }
  EXPECT_LT(est_err, 0.25 * prior_err);
  // The wrong observations are the ones dropped.
  int wrong_kept = 0, right_dropped = 0, wrong = 0;
  for (std::size_t i = 0; i < w.observations.size(); ++i) {
    wrong += w.wrong[i];
    if (w.wrong[i] && r.inlier[i]) ++wrong_kept;
    if (!w.wrong[i] && !r.inlier[i]) ++right_dropped;
  }
  ASSERT_GT(wrong, 40);
  EXPECT_LE(wrong_kept, wrong / 20);
  EXPECT_LT(right_dropped, 10);
}

TEST(BundleAdjustment, TheRelativePoseCovarianceMatchesTheScatterOfIndependentWindows) {
  // Windows with fresh points and noise each: the estimate's error against the truth, weighed by the
  // covariance the window reports, averages the 6 of a chi-square with 6 degrees of freedom when the
  // covariance is honest (more: too sure; less: too shy).
  BundleSettings s = settings();
  s.sigma_px = 0.5;  // the windows' pixel noise
  double nees = 0;
  int n = 0;
  for (unsigned seed = 10; seed < 30; ++seed) {
    const Window w = makeWindow(0.25, 0.0, seed);
    const BundleResult r = bundleAdjust(w.keyframes, w.points, w.observations, s);
    ASSERT_TRUE(r.usable) << r.message;
    const std::optional<Eigen::Matrix<double, 6, 6>> C = relativePoseCovariance(r, 0, 4);
    ASSERT_TRUE(C.has_value()) << "seed " << seed;
    ASSERT_EQ((Eigen::LLT<Eigen::Matrix<double, 6, 6>>(*C).info()), Eigen::Success);
    const geometry::SE3 est = r.T_w_c[0].inverse() * r.T_w_c[4];
    const geometry::SE3 truth = w.truth[0].inverse() * w.truth[4];
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = truth.translation() - est.translation();
    e.tail<3>() = (est.so3().inverse() * truth.so3()).log();
    nees += e.dot(C->ldlt().solve(e));
    ++n;
  }
  nees /= n;
  EXPECT_GT(nees, 6.0 / 3) << "the covariance is far too large";
  EXPECT_LT(nees, 6.0 * 3) << "the covariance is far too small";
  // Out of range, or the same key-frame twice: none.
  const Window w = makeWindow(0.25, 0.0, 3);
  const BundleResult r = bundleAdjust(w.keyframes, w.points, w.observations, s);
  EXPECT_FALSE(relativePoseCovariance(r, 0, 5).has_value());
  EXPECT_FALSE(relativePoseCovariance(r, 2, 2).has_value());
}

TEST(BundleAdjustment, WithoutViewsOfAPointItsDepthIsItsPrior) {
  Window w = makeWindow(0.25, 0.0, 4);
  w.observations.erase(std::remove_if(w.observations.begin(), w.observations.end(),
                                      [](const BundleObservation& o) { return o.point == 7; }),
                       w.observations.end());
  const BundleResult r = bundleAdjust(w.keyframes, w.points, w.observations, settings());
  ASSERT_TRUE(r.usable);
  EXPECT_EQ(r.depth[7], 0.0);  // no observation left: not estimated
  EXPECT_GT(r.depth[8], 0.0);
}

TEST(BundleAdjustment, BadInputIsAnErrorNamingTheProblem) {
  Window w = makeWindow(0.25, 0.0, 5);
  std::vector<BundleObservation> own = w.observations;
  own[0].keyframe = w.points[static_cast<std::size_t>(own[0].point)].host;
  EXPECT_THROW(bundleAdjust(w.keyframes, w.points, own, settings()), Error);
  std::vector<BundlePoint> bad = w.points;
  bad[3].depth_prior = std::nan("");
  EXPECT_THROW(bundleAdjust(w.keyframes, bad, w.observations, settings()), Error);
  std::vector<BundleObservation> out_of_range = w.observations;
  out_of_range[0].keyframe = 5;
  EXPECT_THROW(bundleAdjust(w.keyframes, w.points, out_of_range, settings()), Error);
}

}  // namespace
}  // namespace cnnslam::optimize
