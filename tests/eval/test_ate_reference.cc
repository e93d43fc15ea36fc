// ATE against an independent numpy implementation (tests/fixtures/ate_reference.py) on the 7-Scenes
// ground truth with a known similarity, noise, timestamp jitter and dropped poses.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "cnnslam/eval/ate.h"
#include "cnnslam/io/trajectory_tum.h"
#include "test_support.h"

namespace cnnslam::eval {
namespace {

TEST(AteReference, MatchesNumpyOn7ScenesWithKnownPerturbation) {
  CNNSLAM_REQUIRE_SHARED(poses_dir, "data/7scenes-redkitchen-a/frame-000599.pose.txt");
  const std::filesystem::path python = "/usr/bin/python3";
  if (!std::filesystem::exists(python)) GTEST_SKIP() << "/usr/bin/python3 is absent: skipping the numpy reference";
  if (test::runShell("/usr/bin/python3 -c 'import numpy'").exit_code != 0)
    GTEST_SKIP() << "numpy is not installed for /usr/bin/python3 (apt install python3-numpy): skipping the reference";

  test::TempDir dir("cnnslam_ate_ref");
  const std::string script = std::string(CNNSLAM_FIXTURES_DIR) + "/ate_reference.py";
  const auto gt_path = dir / "gt.txt", est_path = dir / "est.txt";
  const auto run = test::runShell("/usr/bin/python3 '" + script + "' --poses-dir '" + poses_dir.parent_path().string() +
                                  "' --frames 600 --seed 3 --out-gt '" + gt_path.string() + "' --out-est '" +
                                  est_path.string() + "'");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json ref = nlohmann::json::parse(run.output);

  const data::Trajectory gt = io::readTrajectoryTum(gt_path);
  const data::Trajectory est = io::readTrajectoryTum(est_path);
  ASSERT_EQ(gt.size(), 600u);
  for (Alignment a : {Alignment::None, Alignment::SE3, Alignment::Sim3}) {
    const AteResult r = computeAte(gt, est, {a, 0.02});
    const nlohmann::json& e = ref[toString(a)];
    SCOPED_TRACE(toString(a));
    EXPECT_EQ(r.num_matched, ref["num_matched"].get<std::size_t>());
    EXPECT_NEAR(r.error_m.rmse, e["rmse"].get<double>(), 1e-6 * e["rmse"].get<double>());
    EXPECT_NEAR(r.error_m.mean, e["mean"].get<double>(), 1e-6 * e["mean"].get<double>());
    EXPECT_NEAR(r.error_m.median, e["median"].get<double>(), 1e-6 * e["median"].get<double>());
    EXPECT_NEAR(r.error_m.stddev, e["std"].get<double>(), 1e-6 * e["std"].get<double>());
    EXPECT_NEAR(r.transform.scale, e["scale"].get<double>(), 1e-6 * e["scale"].get<double>());
  }
  // The perturbation scaled the estimate by 0.37 with noise of 1 cm (ground-truth units): Sim3 recovers both.
  const AteResult sim3 = computeAte(gt, est, {Alignment::Sim3});
  EXPECT_NEAR(sim3.transform.scale, 1 / 0.37, 0.01);
  EXPECT_NEAR(sim3.error_m.rmse, 0.01 * std::sqrt(3.0), 0.002);
}

}  // namespace
}  // namespace cnnslam::eval
