// `cnnslam eval ...` through the built program: exit codes, tables, outputs and error messages.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "cnnslam/eval/surface_metrics.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/map/model_ply.h"
#include "eval_test_util.h"
#include "test_support.h"

namespace cnnslam::eval {
namespace {
using cnnslam::test::runCli;
using cnnslam::test::TempDir;

std::string readText(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Shell-quoted (appending, since GCC 12 warns falsely on "literal" + std::string here).
std::string q(const std::filesystem::path& p) {
  std::string s = "'";
  s += p.string();
  s += '\'';
  return s;
}

class CliEval : public ::testing::Test {
 protected:
  void SetUp() override {
    gt_ = testing::makeLoop(120);
    est_ = testing::transformed(gt_, Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY())),
                                Eigen::Vector3d(0.5, 0, 0), 0.5);
    io::writeTrajectoryTum(gt_path_, gt_);
    io::writeTrajectoryTum(est_path_, est_);
  }
  TempDir dir_{"cnnslam_cli_eval"};
  std::filesystem::path gt_path_ = dir_ / "gt.txt", est_path_ = dir_ / "est.txt";
  data::Trajectory gt_, est_;
};

TEST_F(CliEval, AtePrintsAllAlignmentsAndWritesJsonAndPlot) {
  const auto json = dir_ / "ate.json", svg = dir_ / "ate.svg";
  const auto r =
      runCli("eval ate --gt " + q(gt_path_) + " --est " + q(est_path_) + " --json " + q(json) + " --plot " + q(svg));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* name : {"none", "se3", "sim3", "rmse_m"})
    EXPECT_NE(r.output.find(name), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(readText(json));
  EXPECT_EQ(j["results"]["sim3"]["num_matched"], 120);
  EXPECT_LT(j["results"]["sim3"]["error_m"]["rmse"].get<double>(), 1e-6);
  EXPECT_GT(j["results"]["se3"]["error_m"]["rmse"].get<double>(), 0.1);
  EXPECT_NEAR(j["results"]["sim3"]["transform"]["scale"].get<double>(), 2.0, 1e-6);
  EXPECT_NE(readText(svg).find("</svg>"), std::string::npos);
}

TEST_F(CliEval, AteSingleAlignment) {
  const auto r = runCli("eval ate --gt " + q(gt_path_) + " --est " + q(gt_path_) + " --align se3 --max-dt 0.01");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("se3"), std::string::npos);
  EXPECT_EQ(r.output.find("sim3"), std::string::npos);
}

TEST_F(CliEval, MissingFileIsAnErrorNamingIt) {
  const auto r = runCli("eval ate --gt " + q(gt_path_) + " --est " + q(dir_ / "nope.txt"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("nope.txt"), std::string::npos) << r.output;
}

TEST_F(CliEval, MalformedLineIsAnErrorNamingFileAndLine) {
  const auto bad = dir_ / "bad.txt";
  std::ofstream(bad) << "# header\n1.0 0 0 0 0 0 0 1\n2.0 0 0 zero 0 0 0 1\n";
  const auto r = runCli("eval ate --gt " + q(gt_path_) + " --est " + q(bad));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad.txt"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("line 3"), std::string::npos) << r.output;
}

TEST_F(CliEval, NonOverlappingTimestampsAreAnError) {
  const auto far = dir_ / "far.txt";
  io::writeTrajectoryTum(far, testing::makeLoop(50, 30.0, 5000.0));
  const auto r = runCli("eval ate --gt " + q(gt_path_) + " --est " + q(far));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("far.txt"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("overlap"), std::string::npos) << r.output;
}

TEST_F(CliEval, TooFewPosesForAlignmentIsAnError) {
  const auto two = dir_ / "two.txt";
  io::writeTrajectoryTum(two, data::Trajectory(gt_.begin(), gt_.begin() + 2));
  const auto r = runCli("eval ate --gt " + q(gt_path_) + " --est " + q(two) + " --align sim3");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("at least 3"), std::string::npos) << r.output;
  EXPECT_EQ(runCli("eval ate --gt " + q(gt_path_) + " --est " + q(two) + " --align none").exit_code, 0);
}

TEST_F(CliEval, MissingOutputFolderIsAnErrorBeforeAnyWork) {
  const auto json = dir_ / "missing" / "out.json";
  auto r = runCli("eval ate --gt " + q(gt_path_) + " --est " + q(est_path_) + " --json " + q(json));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("missing"), std::string::npos) << r.output;
  r = runCli("eval ate --gt " + q(gt_path_) + " --est " + q(est_path_) + " --plot " + q(dir_ / "missing" / "p.svg"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("p.svg"), std::string::npos) << r.output;
}

TEST_F(CliEval, RpeWithScaleCorrection) {
  const auto json = dir_ / "rpe.json";
  auto r = runCli("eval rpe --gt " + q(gt_path_) + " --est " + q(est_path_) + " --delta 2 --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("trans [m]"), std::string::npos) << r.output;
  EXPECT_GT(nlohmann::json::parse(readText(json))["trans_m"]["rmse"].get<double>(), 1e-3);  // scale 0.5 shows
  r = runCli("eval rpe --gt " + q(gt_path_) + " --est " + q(est_path_) +
             " --delta 0.5 --delta-unit seconds --correct-scale --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(readText(json));
  EXPECT_LT(j["trans_m"]["rmse"].get<double>(), 1e-6);
  EXPECT_NEAR(j["scale"].get<double>(), 2.0, 1e-6);
}

TEST_F(CliEval, DepthSingleAndFolderMode) {
  cv::Mat gt(48, 64, CV_32F, cv::Scalar(2.0f));
  cv::Mat est = gt.clone();
  est.rowRange(0, 24) *= 1.2f;  // half off by 20 %
  std::filesystem::create_directories(dir_ / "gt");
  std::filesystem::create_directories(dir_ / "est");
  io::writeDepthPng(dir_ / "gt" / "frame-000001.depth.png", gt, 1000.0);
  io::writeDepthPng(dir_ / "gt" / "frame-000002.depth.png", gt, 1000.0);
  io::writeDepthPng(dir_ / "est" / "frame-000001.png", est, 5000.0);
  io::writeDepthPng(dir_ / "est" / "frame-000002.png", gt, 5000.0);

  const auto json = dir_ / "depth.json";
  auto r = runCli("eval depth --gt " + q(dir_ / "gt" / "frame-000001.depth.png") + " --gt-scale 1000 --est " +
                  q(dir_ / "est" / "frame-000001.png") + " --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("50.00"), std::string::npos) << r.output;
  EXPECT_NEAR(nlohmann::json::parse(readText(json))["summary"]["pixel_weighted"]["correct_share"].get<double>(), 0.5,
              1e-9);

  r = runCli("eval depth --gt-dir " + q(dir_ / "gt") + " --est-dir " + q(dir_ / "est") + " --gt-scale 1000 --json " +
             q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(readText(json));
  EXPECT_EQ(j["summary"]["frames"], 2);
  EXPECT_NEAR(j["summary"]["pixel_weighted"]["correct_share"].get<double>(), 0.75, 1e-9);
  EXPECT_NEAR(j["summary"]["frame_mean"]["correct_share"].get<double>(), 0.75, 1e-9);

  // An estimate without ground truth of the same name.
  io::writeDepthPng(dir_ / "est" / "frame-000003.png", gt, 5000.0);
  r = runCli("eval depth --gt-dir " + q(dir_ / "gt") + " --est-dir " + q(dir_ / "est"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("frame-000003.png"), std::string::npos) << r.output;

  r = runCli("eval depth --gt " + q(dir_ / "gt" / "none.png") + " --est " + q(dir_ / "est" / "frame-000001.png"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("none.png"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace cnnslam::eval

namespace cnnslam::eval {
namespace {
// The acceptance path end to end: `cnnslam synth` writes a sequence, `cnnslam eval ate` gives 0 for
// its ground truth against itself and the expected values for a known similarity of it.
TEST(CliSynthEval, GroundTruthAgainstItselfAndAKnownSimilarity) {
  TempDir dir("cnnslam_synth_eval");
  const auto seq = dir / "seq";
  auto r = test::runCli("synth --out " + seq.string() + " --frames 30 --width 64 --height 48 --seed 5 -q");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto gt_file = seq / "groundtruth.txt";
  r = test::runCli("eval ate --gt " + gt_file.string() + " --est " + gt_file.string() + " --json " +
                   (dir / "self.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto self = nlohmann::json::parse(std::ifstream(dir / "self.json"));
  for (const char* a : {"none", "se3", "sim3"})
    EXPECT_LT(self["results"][a]["error_m"]["rmse"].get<double>(), 1e-6) << a;

  // Scale 2, a rotation and an offset: Sim(3) removes all of it; SE(3) cannot undo the scale; no alignment
  // leaves the full displacement.
  const data::Trajectory gt = io::readTrajectoryTum(gt_file);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()));
  const data::Trajectory est = testing::transformed(gt, q, Eigen::Vector3d(1.0, -0.5, 0.2), 2.0);
  io::writeTrajectoryTum(dir / "est.txt", est);
  r = test::runCli("eval ate --gt " + gt_file.string() + " --est " + (dir / "est.txt").string() + " --json " +
                   (dir / "sim.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(std::ifstream(dir / "sim.json"))["results"];
  EXPECT_LT(j["sim3"]["error_m"]["rmse"].get<double>(), 1e-6);
  EXPECT_NEAR(j["sim3"]["transform"]["scale"].get<double>(), 0.5, 1e-6);
  EXPECT_GT(j["se3"]["error_m"]["rmse"].get<double>(), 0.01);
  EXPECT_GT(j["none"]["error_m"]["rmse"].get<double>(), 0.5);
}

// `eval surface` on a "run" whose model is the dataset's own surface (every 3rd frame's depth), both model and
// trajectory moved into another frame by scale 2, a rotation and an offset: the Sim(3) alignment must bring the
// model back onto the reference (every 5th frame's depth).
TEST(CliSurfaceEval, TrueSurfaceInAnotherFrameIsAccurateAndComplete) {
  TempDir dir("cnnslam_surface_eval");
  const auto seq = dir / "seq", run = dir / "run";
  auto r = test::runCli("synth --quiet --frames 30 --width 160 --height 120 --seed 4 --out " + q(seq));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::filesystem::create_directory(run);
  const auto dataset = io::openDataset(seq);
  SurfaceReferenceSettings s;
  s.frame_stride = 3;
  const SurfaceReference truth = buildSurfaceReference(*dataset, s);
  const Eigen::Quaterniond rot(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()));
  const Eigen::Vector3d offset(1.0, -0.5, 0.2);
  std::vector<map::ModelPoint> model(truth.points_w.size());
  for (std::size_t i = 0; i < model.size(); ++i)
    model[i].position_w = (2.0 * (rot * truth.points_w[i].cast<double>()) + offset).cast<float>();
  map::writeModelPly(run / "map.ply", model, map::PlyColour::Image);
  io::writeTrajectoryTum(run / "trajectory.txt", testing::transformed(dataset->groundTruth(), rot, offset, 2.0));

  const auto json = dir / "surface.json";
  r = test::runCli("eval surface --dataset " + q(seq) + " --run " + q(run) + " --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("completeness"), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(readText(json));
  EXPECT_NEAR(j["alignment"]["scale"].get<double>(), 0.5, 1e-6);
  EXPECT_EQ(j["model"]["points"], model.size());
  EXPECT_EQ(j["reference"]["frames_used"], 6);  // frames 0, 5, ..., 25
  // Frames 3, 9, ... see a little the reference's frames do not (and the depth is noisy): not all within 2 cm.
  EXPECT_GT(j["model"]["within"][0]["share"].get<double>(), 0.95) << r.output;
  EXPECT_GT(j["model"]["within"][1]["share"].get<double>(), 0.99) << r.output;
  EXPECT_LT(j["model"]["median_m"].get<double>(), 0.01);
  EXPECT_GT(j["model"]["completeness_share"].get<double>(), 0.99);

  // Without the alignment the model stays where it was moved: far from the reference.
  r = test::runCli("eval surface --align none --dataset " + q(seq) + " --run " + q(run) + " --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_LT(nlohmann::json::parse(readText(json))["model"]["within"][2]["share"].get<double>(), 0.1);
}

TEST(CliSurfaceEval, MissingModelOrTrajectoryIsAnErrorNamingIt) {
  TempDir dir("cnnslam_surface_eval_bad");
  const auto seq = dir / "seq", run = dir / "run";
  ASSERT_EQ(test::runCli("synth --quiet --frames 10 --width 64 --height 48 --out " + q(seq)).exit_code, 0);
  std::filesystem::create_directory(run);
  auto r = test::runCli("eval surface --dataset " + q(seq) + " --run " + q(run));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("map.ply: model file does not exist"), std::string::npos) << r.output;

  map::writeModelPly(run / "map.ply", {}, map::PlyColour::Image);  // an empty model
  r = test::runCli("eval surface --dataset " + q(seq) + " --run " + q(run));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("map.ply: the model has no points"), std::string::npos) << r.output;

  std::vector<map::ModelPoint> one(1);
  map::writeModelPly(run / "map.ply", one, map::PlyColour::Image);
  r = test::runCli("eval surface --dataset " + q(seq) + " --run " + q(run));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("trajectory.txt"), std::string::npos) << r.output;
}
}  // namespace
}  // namespace cnnslam::eval
