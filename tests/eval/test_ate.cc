#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "cnnslam/eval/ate.h"
#include "cnnslam/util/error.h"
#include "eval_test_util.h"

namespace cnnslam::eval {
namespace {
using testing::makeLoop;
using testing::transformed;

const Alignment kAll[] = {Alignment::None, Alignment::SE3, Alignment::Sim3};

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no cnnslam::Error thrown)";
}

TEST(Ate, TrajectoryAgainstItselfIsZeroUnderEveryAlignment) {
  const auto gt = makeLoop(200);
  for (Alignment a : kAll) {
    const AteResult r = computeAte(gt, gt, {a, 0.02});
    EXPECT_EQ(r.num_matched, 200u);
    EXPECT_LT(r.error_m.rmse, 1e-12) << toString(a);
    EXPECT_LT(r.error_m.max, 1e-12) << toString(a);
    EXPECT_NEAR(r.transform.scale, 1.0, 1e-12);
  }
}

TEST(Ate, PositionsTooLargeToSquareAreAnErrorNotInf) {
  const auto gt = makeLoop(50);
  auto est = gt;
  for (auto& p : est) p.T_w_c.translation() *= 1e200;
  for (Alignment a : {Alignment::None, Alignment::SE3, Alignment::Sim3})
    EXPECT_THROW(computeAte(gt, est, {a, 0.02}), Error);
}

TEST(Ate, KnownOffsetVanishesWithAlignmentAndIsItsNormWithout) {
  const auto gt = makeLoop(150);
  const Eigen::Vector3d offset(0.3, -0.4, 1.2);  // norm 1.3
  const auto est = transformed(gt, Eigen::Quaterniond::Identity(), offset);
  EXPECT_LT(computeAte(gt, est, {Alignment::SE3}).error_m.rmse, 1e-10);
  EXPECT_LT(computeAte(gt, est, {Alignment::Sim3}).error_m.rmse, 1e-10);
  const AteResult none = computeAte(gt, est, {Alignment::None});
  EXPECT_NEAR(none.error_m.rmse, 1.3, 1e-12);
  EXPECT_NEAR(none.error_m.mean, 1.3, 1e-12);
  EXPECT_NEAR(none.error_m.stddev, 0.0, 1e-9);
  // The SE3 transform undoes the offset.
  const AteResult se3 = computeAte(gt, est, {Alignment::SE3});
  EXPECT_LT((se3.transform.t + offset).norm(), 1e-10);
  EXPECT_LT((se3.transform.R - Eigen::Matrix3d::Identity()).norm(), 1e-10);
}

TEST(Ate, ScaleTwoIsRemovedBySim3Only) {
  const auto gt = makeLoop(150);
  const auto est = transformed(gt, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                               Eigen::Vector3d(1, 2, 3), 2.0);
  const AteResult sim3 = computeAte(gt, est, {Alignment::Sim3});
  EXPECT_LT(sim3.error_m.rmse, 1e-10);
  EXPECT_NEAR(sim3.transform.scale, 0.5, 1e-12);
  const AteResult se3 = computeAte(gt, est, {Alignment::SE3});
  EXPECT_GT(se3.error_m.rmse, 0.1);
  EXPECT_DOUBLE_EQ(se3.transform.scale, 1.0);
}

TEST(Ate, RotationAboutOriginGivesAnalyticErrorWithoutAlignment) {
  const auto gt = makeLoop(120);
  const double theta = 0.3;
  const auto est =
      transformed(gt, Eigen::Quaterniond(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ())), Eigen::Vector3d::Zero());
  // |R p - p| = 2 sin(theta / 2) * (distance of p from the rotation axis).
  double sum_sq = 0.0;
  for (const auto& p : gt) sum_sq += p.T_w_c.translation().head<2>().squaredNorm();
  const double expected = 2.0 * std::sin(theta / 2) * std::sqrt(sum_sq / gt.size());
  EXPECT_NEAR(computeAte(gt, est, {Alignment::None}).error_m.rmse, expected, 1e-12);
  EXPECT_LT(computeAte(gt, est, {Alignment::SE3}).error_m.rmse, 1e-10);
}

TEST(Ate, GaussianPositionNoiseGivesSigmaTimesSqrt3) {
  const double sigma = 0.01;
  auto gt = makeLoop(6000);
  auto est = gt;
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, sigma);
  for (auto& p : est) p.T_w_c.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  for (Alignment a : kAll) {
    const AteResult r = computeAte(gt, est, {a});
    EXPECT_NEAR(r.error_m.rmse, sigma * std::sqrt(3.0), 0.03 * sigma * std::sqrt(3.0)) << toString(a);
  }
}

TEST(Ate, StatisticsFollowNumpyConventions) {
  const ErrorStats s = computeErrorStats({1.0, 2.0, 3.0, 10.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 4.0);
  EXPECT_DOUBLE_EQ(s.median, 2.5);  // numpy.median averages the middle two
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(114.0 / 4));
  EXPECT_DOUBLE_EQ(s.stddev, std::sqrt((9.0 + 4.0 + 1.0 + 36.0) / 4));  // population std, numpy.std
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 10.0);
  EXPECT_DOUBLE_EQ(computeErrorStats({5.0, 1.0, 3.0}).median, 3.0);
  EXPECT_EQ(computeErrorStats({}).count, 0u);
}

TEST(Ate, AssociationWithJitteredTimestampsRespectsMaxDt) {
  const auto gt = makeLoop(300);
  auto est = gt;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.012, 0.012);
  for (auto& p : est) p.timestamp_s += jitter(rng);
  // Jitter below half the 33 ms frame interval keeps every pose matched to its own ground truth.
  const auto all = associatePoses(gt, est, 0.02);
  ASSERT_EQ(all.size(), 300u);
  for (const auto& [g, e] : all) EXPECT_EQ(g, e);
  const AteResult r = computeAte(gt, est, {Alignment::SE3, 0.02});
  EXPECT_LT(r.error_m.rmse, 1e-10);

  const auto tight = associatePoses(gt, est, 0.005);
  EXPECT_LT(tight.size(), 300u);
  EXPECT_GT(tight.size(), 50u);
  for (const auto& [g, e] : tight) {
    EXPECT_EQ(g, e);
    EXPECT_LT(std::abs(gt[g].timestamp_s - est[e].timestamp_s), 0.005);
  }
}

TEST(Ate, AssociationUsesEachStampOnceNearestFirst) {
  data::Trajectory gt = {{1.00, {}}, {2.00, {}}};
  data::Trajectory est = {{0.995, {}}, {1.001, {}}, {1.99, {}}};
  const auto m = associatePoses(gt, est, 0.02);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], (std::pair<std::size_t, std::size_t>{0, 1}));  // 1.001 is nearer to 1.00 than 0.995
  EXPECT_EQ(m[1], (std::pair<std::size_t, std::size_t>{1, 2}));
}

TEST(Ate, NoOverlapThrowsNamingTheEstimate) {
  const auto gt = makeLoop(50, 30.0, 0.0);
  const auto est = makeLoop(50, 30.0, 1000.0);
  const std::string msg = errorOf([&] { computeAte(gt, est, {Alignment::SE3}, "gt.txt", "est.txt"); });
  EXPECT_NE(msg.find("est.txt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("gt.txt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("overlap"), std::string::npos) << msg;
}

TEST(Ate, TooFewMatchesForAlignmentThrows) {
  const auto gt = makeLoop(50);
  const data::Trajectory est(gt.begin(), gt.begin() + 2);
  for (Alignment a : {Alignment::SE3, Alignment::Sim3}) {
    const std::string msg = errorOf([&] { computeAte(gt, est, {a}, "gt.txt", "est.txt"); });
    EXPECT_NE(msg.find("est.txt"), std::string::npos) << msg;
    EXPECT_NE(msg.find("at least 3"), std::string::npos) << msg;
  }
  EXPECT_EQ(computeAte(gt, est, {Alignment::None}).num_matched, 2u);
}

TEST(Ate, DegenerateEstimateThrowsForSim3) {
  const auto gt = makeLoop(50);
  auto est = gt;
  for (auto& p : est) p.T_w_c.translation().setZero();
  EXPECT_THROW(computeAte(gt, est, {Alignment::Sim3}), Error);
  EXPECT_NO_THROW(computeAte(gt, est, {Alignment::None}));
}

TEST(Ate, BadInputsThrow) {
  const auto gt = makeLoop(20);
  EXPECT_THROW(computeAte(gt, {}, {}), Error);
  EXPECT_THROW(computeAte({}, gt, {}), Error);
  EXPECT_THROW(computeAte(gt, gt, {Alignment::SE3, 0.0}), Error);
  EXPECT_THROW(parseAlignment("affine"), Error);
  EXPECT_EQ(parseAlignment("SIM3"), Alignment::Sim3);
  for (Alignment a : kAll) EXPECT_EQ(parseAlignment(toString(a)), a);
}

TEST(Ate, JsonHasSummaryAndPerPoseErrors) {
  const auto gt = makeLoop(40);
  const auto est = transformed(gt, Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0.1));
  const AteResult r = computeAte(gt, est, {Alignment::None});
  const nlohmann::json j = r.toJson(true);
  EXPECT_EQ(j["alignment"], "none");
  EXPECT_EQ(j["num_matched"], 40);
  EXPECT_NEAR(j["error_m"]["rmse"].get<double>(), 0.1, 1e-12);
  EXPECT_EQ(j["pose_errors_m"].size(), 40u);
  EXPECT_EQ(j["transform"]["rotation"].size(), 3u);
  EXPECT_FALSE(r.toJson(false).contains("pose_errors_m"));
}

}  // namespace
}  // namespace cnnslam::eval
