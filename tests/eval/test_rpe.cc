#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "cnnslam/eval/rpe.h"
#include "cnnslam/util/error.h"
#include "eval_test_util.h"

namespace cnnslam::eval {
namespace {
using testing::makeLoop;
using testing::transformed;

// P_{i+1} = P_i (Q_i^-1 Q_{i+1}) D: every step of the estimate is off by the same D.
data::Trajectory withDrift(const data::Trajectory& gt, const geometry::SE3& D) {
  data::Trajectory est = gt;
  for (std::size_t i = 1; i < gt.size(); ++i)
    est[i].T_w_c = est[i - 1].T_w_c * (gt[i - 1].T_w_c.inverse() * gt[i].T_w_c) * D;
  return est;
}

TEST(Rpe, RigidlyTransformedCopyHasZeroError) {
  const auto gt = makeLoop(100);
  const auto est = transformed(gt, Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 1, 0).normalized())),
                               Eigen::Vector3d(3, -2, 1));
  for (RpeErrorForm form : {RpeErrorForm::Paper, RpeErrorForm::TumScript}) {
    for (const RpeOptions& o :
         {RpeOptions{1, DeltaUnit::Frames, 1.0, form}, RpeOptions{5, DeltaUnit::Frames, 1.0, form},
          RpeOptions{0.5, DeltaUnit::Seconds, 1.0, form}}) {
      const RpeResult r = computeRpe(gt, est, o);
      EXPECT_LT(r.trans_m.max, 1e-10);
      EXPECT_LT(r.rot_deg.max, 1e-5);  // acos near 1 loses half the digits
      EXPECT_GT(r.pairs.size(), 50u);
    }
  }
}

TEST(Rpe, ADeltaLongerThanTheTrajectoryPairsNothing) {
  // Not 0 error over every pose (a float-to-int cast of 1e30 is undefined): no pair, a clear error.
  const auto gt = makeLoop(100);
  for (const RpeOptions& o : {RpeOptions{1e30, DeltaUnit::Frames, 1.0, RpeErrorForm::Paper},
                              RpeOptions{100, DeltaUnit::Frames, 1.0, RpeErrorForm::Paper},
                              RpeOptions{1e30, DeltaUnit::Seconds, 1.0, RpeErrorForm::Paper}})
    EXPECT_THROW(computeRpe(gt, gt, o), Error) << o.delta;
}

TEST(Rpe, ConstantPerFrameDriftIsRecovered) {
  const auto gt = makeLoop(90);
  const Eigen::Vector3d drift_t(0.003, -0.001, 0.002);
  const double drift_angle = 0.5 * M_PI / 180.0;
  const geometry::SE3 D(Eigen::Quaterniond(Eigen::AngleAxisd(drift_angle, Eigen::Vector3d(0, 1, 1).normalized())),
                        drift_t);
  const RpeResult r = computeRpe(gt, withDrift(gt, D), {1, DeltaUnit::Frames});
  EXPECT_NEAR(r.trans_m.rmse, drift_t.norm(), 1e-12);
  EXPECT_NEAR(r.trans_m.min, drift_t.norm(), 1e-12);
  EXPECT_NEAR(r.trans_m.max, drift_t.norm(), 1e-12);
  EXPECT_NEAR(r.rot_deg.mean, 0.5, 1e-6);
  EXPECT_NEAR(r.rot_deg.rmse, 0.5, 1e-6);

  // The script's conjugate form: same rotation error, translation differs once rotations disagree.
  const RpeResult s = computeRpe(gt, withDrift(gt, D), {1, DeltaUnit::Frames, 1.0, RpeErrorForm::TumScript});
  EXPECT_NEAR(s.rot_deg.mean, 0.5, 1e-6);
  EXPECT_EQ(s.pairs.size(), r.pairs.size());
  // Pure translational drift: both forms give |t|.
  const geometry::SE3 Dt(Eigen::Quaterniond::Identity(), drift_t);
  EXPECT_NEAR(computeRpe(gt, withDrift(gt, Dt), {1, DeltaUnit::Frames, 1.0, RpeErrorForm::TumScript}).trans_m.rmse,
              drift_t.norm(), 1e-12);
}

TEST(Rpe, RotationScaleIsHowMuchTheEstimateTurnsPerDegreeOfTheGroundTruth) {
  const auto gt = makeLoop(90);
  EXPECT_NEAR(computeRpe(gt, gt, {5, DeltaUnit::Frames}).rotation_scale, 1.0, 1e-12);
  // Every step's rotation 0.9 of the ground truth's (what a focal length 10% too long does to a rotating
  // camera), its translation kept.
  data::Trajectory est = gt;
  for (std::size_t i = 1; i < gt.size(); ++i) {
    geometry::SE3 step = gt[i - 1].T_w_c.inverse() * gt[i].T_w_c;
    step.so3() = geometry::SO3::exp(0.9 * step.so3().log());
    est[i].T_w_c = est[i - 1].T_w_c * step;
  }
  const RpeResult r = computeRpe(gt, est, {1, DeltaUnit::Frames});
  EXPECT_NEAR(r.rotation_scale, 0.9, 1e-9);
  EXPECT_NEAR(r.toJson(false)["rotation_scale"].get<double>(), 0.9, 1e-9);
  // Over longer pairs too, while the turns add up about one axis.
  EXPECT_NEAR(computeRpe(gt, est, {10, DeltaUnit::Frames}).rotation_scale, 0.9, 0.01);
  // A scale, not a ratio of angles: an estimate turning the other way is -1, whatever its angles' sizes.
  data::Trajectory back = gt;
  for (std::size_t i = 1; i < gt.size(); ++i) {
    geometry::SE3 step = gt[i - 1].T_w_c.inverse() * gt[i].T_w_c;
    step.so3() = step.so3().inverse();
    back[i].T_w_c = back[i - 1].T_w_c * step;
  }
  EXPECT_NEAR(computeRpe(gt, back, {1, DeltaUnit::Frames}).rotation_scale, -1.0, 1e-9);
  // The world's frame does not matter: a rigidly moved copy turns as much.
  const auto moved = transformed(gt, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX())),
                                 Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(computeRpe(gt, moved, {3, DeltaUnit::Frames}).rotation_scale, 1.0, 1e-9);
  // A ground truth that does not turn has no rotation scale (and no NaN in the JSON).
  data::Trajectory straight = gt;
  for (auto& p : straight) p.T_w_c.so3() = geometry::SO3();
  const RpeResult s = computeRpe(straight, straight, {1, DeltaUnit::Frames});
  EXPECT_TRUE(std::isnan(s.rotation_scale));
  EXPECT_FALSE(s.toJson(false).contains("rotation_scale"));
}

TEST(Rpe, PairingFollowsTheScript) {
  const auto gt = makeLoop(10);
  // Frames: j = i + delta, and the script drops the pair ending on the last pose.
  const RpeResult f = computeRpe(gt, gt, {1, DeltaUnit::Frames});
  EXPECT_EQ(f.pairs.size(), 8u);
  EXPECT_EQ(computeRpe(gt, gt, {3, DeltaUnit::Frames}).pairs.size(), 6u);
  // Seconds: j is the pose nearest to t_i + delta; 2.1 frames at 30 Hz -> j = i + 2.
  const RpeResult s = computeRpe(gt, gt, {2.1 / 30.0, DeltaUnit::Seconds});
  ASSERT_EQ(s.pairs.size(), 7u);
  for (const RpePair& p : s.pairs) EXPECT_NEAR(p.est_t1_s - p.est_t0_s, 2.0 / 30.0, 1e-9);
}

TEST(Rpe, ScaleOptionCorrectsAScaledEstimate) {
  const auto gt = makeLoop(60);
  const auto est = transformed(gt, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 2.0);
  EXPECT_GT(computeRpe(gt, est, {1, DeltaUnit::Frames}).trans_m.rmse, 0.01);
  EXPECT_LT(computeRpe(gt, est, {1, DeltaUnit::Frames, 0.5}).trans_m.rmse, 1e-12);
}

TEST(Rpe, PairsWithoutGroundTruthNearbyAreSkipped) {
  const auto gt = makeLoop(60);  // 100 s to ~102 s
  auto est = gt;
  for (auto& p : est) p.timestamp_s += 0.001;
  // Ten more estimated poses long after the ground truth ends.
  for (const auto& p : makeLoop(10, 30.0, 110.0)) est.push_back(p);
  const RpeResult r = computeRpe(gt, est, {1, DeltaUnit::Frames});
  // Pairs (i, i + 1) for i < 68; only those with both ends in the first 60 have ground truth.
  EXPECT_EQ(r.pairs.size(), 59u);
  for (const RpePair& p : r.pairs) EXPECT_LT(p.est_t1_s, 105.0);
}

TEST(Rpe, RotationAngle) {
  EXPECT_NEAR(
      rotationAngleDeg(Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix()),
      30.0, 1e-9);
  EXPECT_NEAR(rotationAngleDeg(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix()), 180.0, 1e-6);
  // Rounding can push the trace past 3: the argument is clamped, never NaN.
  EXPECT_EQ(rotationAngleDeg(Eigen::Matrix3d::Identity() * (1 + 1e-12)), 0.0);
}

TEST(Rpe, BadInputsThrowNamingTheFile) {
  const auto gt = makeLoop(30, 30.0, 0.0);
  const auto far = makeLoop(30, 30.0, 500.0);
  try {
    computeRpe(gt, far, {}, "gt.txt", "est.txt");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("est.txt"), std::string::npos) << e.what();
  }
  EXPECT_THROW(computeRpe(data::Trajectory(gt.begin(), gt.begin() + 1), gt, {}), Error);
  EXPECT_THROW(computeRpe(gt, gt, {0.0, DeltaUnit::Frames}), Error);
  EXPECT_THROW(computeRpe(gt, gt, {1.5, DeltaUnit::Frames}), Error);
  EXPECT_THROW(computeRpe(gt, gt, {1, DeltaUnit::Frames, -1.0}), Error);
  EXPECT_THROW(computeRpe(gt, gt, {100, DeltaUnit::Frames}), Error);  // longer than the trajectory
  EXPECT_THROW(parseDeltaUnit("metres"), Error);
  EXPECT_EQ(parseDeltaUnit("s"), DeltaUnit::Seconds);
}

TEST(Rpe, Json) {
  const auto gt = makeLoop(20);
  const nlohmann::json j = computeRpe(gt, gt, {2, DeltaUnit::Frames}).toJson(true);
  EXPECT_EQ(j["metric"], "rpe");
  EXPECT_EQ(j["delta_unit"], "frames");
  EXPECT_EQ(j["num_pairs"], 17);
  EXPECT_EQ(j["pairs"].size(), 17u);
  EXPECT_TRUE(j["trans_m"].contains("rmse"));
}

}  // namespace
}  // namespace cnnslam::eval
