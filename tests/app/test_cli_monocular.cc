// `cnnslam run` in monocular mode on a rendered sequence with the simulated network: the whole path from the
// command line to the outputs, where the truth is exact.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace fs = std::filesystem;
using namespace cnnslam::test;

TEST(CliMonocular, SimulatedNetworkOnARenderedSequence) {
  TempDir dir("cnnslam_mono");
  const auto s = runCli("synth --frames 90 --width 320 --height 240 --seed 8 --out " + (dir / "seq").string());
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const auto r = runCli("run --no-progress --depth-source simulated --anchor-to-gt --dataset " +
                        (dir / "seq").string() + " --out " + (dir / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto run = nlohmann::json::parse(std::ifstream(dir / "out" / "run.json"));
  EXPECT_EQ(run["depth_source"], "simulated");
  EXPECT_EQ(run["counts"]["lost_frames"], 0);
  const auto ev = nlohmann::json::parse(std::ifstream(dir / "out" / "eval.json"));
  EXPECT_LT(ev["ate"]["none"]["error_m"]["rmse"].get<double>(), 0.05) << "metric scale from the (simulated) network";
  const auto& kd = ev["keyframe_depth"];
  const double network = kd["network"]["run_scale"]["frame_mean"]["correct_share"].get<double>();
  const double final = kd["final"]["run_scale"]["frame_mean"]["correct_share"].get<double>();
  EXPECT_GT(final, network) << "propagation and refinement must add correct depth";
  EXPECT_TRUE(fs::exists(dir / "out" / "keyframes" / "kf_000000_depth.png"));
  // The bundle adjustment's depth correction: fitted, then applied or refused by the images (here the one fit
  // is refused: 87.2% within 10% as it is, 88.3% with it); the depth before it kept beside each corrected map,
  // and the final depth no worse than the refined where the truth is exact.
  const int corrected = run["pose_graph"]["depth_corrections"].get<int>();
  EXPECT_GT(corrected + run["pose_graph"]["depth_corrections_refused_by_images"].get<int>(), 0);
  int refined_files = 0;
  for (const auto& e : fs::directory_iterator(dir / "out" / "keyframes"))
    refined_files += e.path().filename().string().find("_refined.png") != std::string::npos;
  EXPECT_EQ(refined_files, corrected);
  EXPECT_GT(kd["final"]["keyframe_median_scale"]["frame_mean"]["correct_share"].get<double>(),
            kd["refined"]["keyframe_median_scale"]["frame_mean"]["correct_share"].get<double>() - 0.01);
  // The global model: a PLY with points, summarised in run.json, and on the rendered surfaces.
  EXPECT_GT(run["global_model"]["points"].get<int>(), 5000);
  EXPECT_GT(ev["global_model"]["within_10_percent_share"].get<double>(), 0.8);
  const auto v = runCli("view --ply " + (dir / "out" / "map.ply").string() + " --out " + (dir / "shot.png").string() +
                        " --width 320 --height 240");
  ASSERT_EQ(v.exit_code, 0) << v.output;
  EXPECT_GT(fs::file_size(dir / "shot.png"), 1000u);
}

TEST(CliMonocular, ViewNamesABadModelFile) {
  TempDir dir("cnnslam_view");
  {
    std::ofstream(dir / "bad.ply") << "ply\nformat ascii 1.0\nend_header\n";
  }
  const auto v = runCli("view --ply " + (dir / "bad.ply").string() + " --out " + (dir / "shot.png").string());
  EXPECT_EQ(v.exit_code, 1) << v.output;
  EXPECT_NE(v.output.find((dir / "bad.ply").string()), std::string::npos) << v.output;
  EXPECT_FALSE(fs::exists(dir / "shot.png"));
}
