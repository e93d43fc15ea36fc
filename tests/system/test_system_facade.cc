// cnnslam::System, the facade every front end drives: a rendered sequence through track() and finish()
// gives the trajectory against the ground truth, the same trajectory as the stages wired by hand would
// (the odometry's, before the graph), key-frame maps and a fused model; bad configurations and misuse are
// errors, not crashes.
#include "cnnslam/system/system.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "cnnslam/eval/ate.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/system/keyframe_maps.h"
#include "cnnslam/system/map_file.h"
#include "cnnslam/system/model_builder.h"
#include "cnnslam/system/system_config.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;

namespace {

std::vector<data::Frame> renders(int frames) {
  synth::SynthOptions o;
  o.seed = 3;
  o.num_frames = frames;
  o.width = 320;
  o.height = 240;
  return synth::renderFrames(o);
}

// The camera renders(...) are seen through.
camera::PinholeCamera renderCamera() {
  synth::SynthOptions o;
  o.width = 320;
  o.height = 240;
  return synth::synthCamera(o);
}

TEST(System, ARenderedSequenceTrackedThroughTheFacade) {
  synth::SynthOptions o;
  o.width = 320;
  o.height = 240;
  const auto seq = renders(90);
  ASSERT_EQ(seq.size(), 90u);
  system::SystemConfig config;
  config.depth_source = "simulated";
  config.sequential = true;
  system::SystemInput input;
  input.has_depth = true;
  system::System slam(synth::synthCamera(o), config, input);
  EXPECT_EQ(slam.mode(), "simulated");
  EXPECT_TRUE(slam.metricMap());
  struct Count : publish::OutputSink {
    int frames = 0, final_keyframes = 0;
    void onFrame(const publish::FrameReport&) override { ++frames; }
    void onKeyframe(const publish::KeyframeReport& r) override { final_keyframes += r.final; }
  } count;
  slam.addSink(&count);
  slam.setInitialPose(*seq.front().T_w_c_gt);
  int tracked = 0;
  for (const auto& f : seq) tracked += slam.track(f).tracked;
  EXPECT_THROW(slam.addSink(&count), Error);  // sinks come before the first frame
  EXPECT_EQ(slam.finish(), "");
  EXPECT_EQ(slam.buildModel(), "");
  EXPECT_EQ(tracked, 90);
  EXPECT_EQ(count.frames, 90);
  EXPECT_EQ(count.final_keyframes, slam.stats().keyframes);

  data::Trajectory gt;
  for (const auto& f : seq) gt.push_back({f.timestamp_s, *f.T_w_c_gt});
  eval::AteOptions ao;
  ao.alignment = eval::Alignment::None;
  // Metric (simulated) depth and the first frame at its true pose: no alignment. The odometry on this render
  // is within a centimetre (0.008 m); after the pose graph 0.050 m (the back end still bends good odometry
  // on renders: issue 15), so the bound on the final trajectory only catches a facade that breaks it.
  const double ate_final = eval::computeAte(gt, slam.trajectory(), ao).error_m.rmse;
  const double ate_odometry = eval::computeAte(gt, slam.odometryTrajectory(), ao).error_m.rmse;
  std::printf("ATE without alignment: odometry %.4f m, final %.4f m\n", ate_odometry, ate_final);
  EXPECT_LT(ate_odometry, 0.02);
  EXPECT_LT(ate_final, 0.08);
  EXPECT_TRUE(slam.graphUsed());
  EXPECT_EQ(slam.trajectory().size(), 90u);
  EXPECT_EQ(static_cast<int>(slam.keyframeTrajectory().size()), slam.stats().keyframes);
  EXPECT_EQ(static_cast<int>(slam.keyframePoses().size()), slam.stats().keyframes);
  // One record per key-frame, each finished with its maps and placed where the graph put it.
  const std::vector<system::StoredKeyframe> stored = slam.keyframes().all();
  EXPECT_EQ(static_cast<int>(stored.size()), slam.stats().keyframes);
  const auto poses = slam.keyframePoses();
  for (const system::StoredKeyframe& k : stored) {
    EXPECT_TRUE(k.final) << k.id;
    EXPECT_FALSE(k.final_depth_m.empty()) << k.id;
    EXPECT_GT(k.optimisation, 0) << k.id;
    ASSERT_TRUE(poses.count(k.id)) << k.id;
    EXPECT_LT((k.S_w_kf.translation() - poses.at(k.id).translation()).norm(), 1e-12) << k.id;
    EXPECT_TRUE(k.gray8.empty()) << "images are kept only for a map to save";
  }
  EXPECT_GT(slam.model().points().size(), 1000u);
  const nlohmann::json report = slam.report();
  EXPECT_EQ(report["counts"]["frames"], 90);
  EXPECT_EQ(report["depth_source"], "simulated");
  EXPECT_TRUE(report.contains("global_model"));
  EXPECT_EQ(slam.finish(), "");  // idempotent
  EXPECT_THROW(slam.track(seq.front()), Error);  // after finish()
}

TEST(System, TheRgbdModeAlsoAlignsKeyframesByTheirDepth) {
  // The sensor's depth measures the scene's shape: geometric edges between key-frames (RGB-D mode only).
  const auto seq = renders(120);
  data::Trajectory gt;
  for (const auto& f : seq) gt.push_back({f.timestamp_s, *f.T_w_c_gt});
  system::SystemInput input;
  input.has_depth = true;
  const auto run = [&](const std::string& source, bool geometric, double* ate_m) {
    system::SystemConfig config;
    config.depth_source = source;
    config.sequential = true;
    config.geometric_edges = geometric;
    system::System slam(renderCamera(), config, input);
    slam.setInitialPose(*seq.front().T_w_c_gt);
    for (const auto& f : seq) slam.track(f);
    EXPECT_EQ(slam.finish(), "");
    eval::AteOptions ao;
    ao.alignment = eval::Alignment::None;
    *ate_m = eval::computeAte(gt, slam.trajectory(), ao).error_m.rmse;
    return slam.report()["pose_graph"];
  };
  double ate_geometric = 0, ate_without = 0, ate_simulated = 0;
  const nlohmann::json with = run("sensor", true, &ate_geometric);
  const nlohmann::json without = run("sensor", false, &ate_without);
  const nlohmann::json simulated = run("simulated", true, &ate_simulated);
  std::printf("RGB-D ATE without alignment: with geometric edges %.4f m (%d of %d alignments kept), without %.4f m\n",
              ate_geometric, with["geometric_edges"].get<int>(), with["geometric_attempts"].get<int>(), ate_without);
  EXPECT_GT(with["geometric_edges"].get<int>(), 0);
  EXPECT_EQ(without["geometric_edges"].get<int>(), 0);
  EXPECT_EQ(simulated["geometric_edges"].get<int>(), 0);  // a network's depth is an estimate: not its shape
  EXPECT_LT(ate_geometric, 0.01);
  EXPECT_LT(ate_geometric, ate_without + 0.002);
}

TEST(System, AnRgbdRunSavesItsMapWhereItsMapsAreNotKept) {
  // The CLI keeps maps only for an evaluation (ForEvaluation): an RGB-D run keeps none, yet a map to save
  // holds every key-frame's depth, variance and images.
  const auto seq = renders(40);
  system::SystemConfig config;
  config.depth_source = "sensor";
  config.sequential = true;
  system::SystemInput input;
  input.has_depth = true;
  system::KeyframeMapOptions maps;
  maps.keep = system::KeyframeMapOptions::Keep::ForEvaluation;
  system::System slam(renderCamera(), config, input, maps);
  slam.recordMap();
  for (const auto& f : seq) slam.track(f);
  ASSERT_EQ(slam.finish(), "");
  test::TempDir dir;
  slam.saveMap(dir / "map");
  const system::SavedMap saved = system::loadMap(dir / "map");
  ASSERT_EQ(static_cast<int>(saved.keyframes.size()), slam.stats().keyframes);
  const auto poses = slam.keyframePoses();
  for (const system::MapKeyframe& k : saved.keyframes) {
    EXPECT_EQ(k.depth_m.size(), cv::Size(320, 240)) << k.id;
    EXPECT_EQ(k.gray8.size(), cv::Size(320, 240)) << k.id;
    EXPECT_FALSE(k.depth_var_m2.empty()) << k.id;
    EXPECT_LT((k.T_w_kf.translation() - poses.at(k.id).translation()).norm(), 1e-9) << k.id;
  }
}

TEST(System, TheStagesOwnSettingsFromAConfigurationReachThem) {
  // The same render with every tracked pose held to a camera that cannot move: from the file's
  // recovery.max_translation_per_frame, the odometry refuses frames it tracks by default.
  const auto seq = renders(30);
  system::SystemInput input;
  input.has_depth = true;
  const auto lost = [&](const std::string& yaml) {
    system::SystemConfig config;
    config.depth_source = "simulated";
    config.sequential = true;
    config.graph = false;
    system::applyConfigYaml(yaml, config, "test.yaml");
    system::System slam(renderCamera(), config, input);
    for (const auto& f : seq) slam.track(f);
    EXPECT_EQ(slam.finish(), "");
    return slam.stats().lost_frames;
  };
  EXPECT_EQ(lost(""), 0);
  EXPECT_GE(lost("recovery:\n  max_translation_per_frame: 1.0e-7\n  max_rotation_deg_per_frame: 1.0e-6\n"
                 "  relocalisation: false\n"),
            10);
}

TEST(System, ConfigurationsItCannotRunAreErrorsNamingTheSetting) {
  synth::SynthOptions o;
  o.width = 320;
  o.height = 240;
  const camera::PinholeCamera camera = synth::synthCamera(o);
  const auto errorOf = [&](system::SystemConfig c, bool has_depth) -> std::string {
    system::SystemInput input;
    input.has_depth = has_depth;
    try {
      system::System slam(camera, c, input);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  system::SystemConfig c;
  c.depth_source = "lidar";
  EXPECT_NE(errorOf(c, true).find("depth_source"), std::string::npos);
  c.depth_source = "sensor";
  EXPECT_NE(errorOf(c, false).find("needs depth images"), std::string::npos);
  c.depth_source = "simulated";
  EXPECT_NE(errorOf(c, false).find("simulated"), std::string::npos);
  c.levels = 9;
  EXPECT_NE(errorOf(c, true).find("levels"), std::string::npos);
  c = {};
  c.depth_source = "simulated";
  c.keyframes.min_overlap = 1.5;  // a file's or --set's value, checked here rather than by one front end
  EXPECT_NE(errorOf(c, true).find("keyframes.min_overlap"), std::string::npos);
  c.keyframes.min_overlap = 0.5;
  c.keyframes.max_relative_translation = 0;
  EXPECT_NE(errorOf(c, true).find("keyframes.max_relative_translation"), std::string::npos);
  c = {};
  c.depth_source = "cnn";
  c.model = "/nonexistent/card.yaml";
  EXPECT_NE(errorOf(c, true).find("/nonexistent/card.yaml"), std::string::npos);
}

}  // namespace
