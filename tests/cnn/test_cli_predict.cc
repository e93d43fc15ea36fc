#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cnn_test_util.h"
#include "cnnslam/io/image_io.h"

namespace cnnslam::cnn {
namespace {

TEST(CliPredict, WritesDepthLabelsAndAccuracy) {
  CNNSLAM_REQUIRE_SHARED(weights, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  CNNSLAM_REQUIRE_SHARED(seg, "models/espnetv2-pascal/espnetv2_s1.0_pascal_384x384.onnx");
  CNNSLAM_REQUIRE_SHARED(data, "data/7scenes-redkitchen-a");
  test::TempDir tmp;
  const auto out = tmp / "pred";
  const auto r = test::runCli("predict --dataset " + data.string() + " --model " +
                              testing::cardPath("pydnet-matterport.yaml").string() + " --segment " +
                              testing::cardPath("espnetv2-pascal-s1.yaml").string() +
                              " --every 300 --max-frames 2 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("best per frame"), std::string::npos) << r.output;
  for (const char* f : {"frame-000000.depth.png", "frame-000000.depth_color.png", "frame-000300.labels.png",
                        "frame-000300.overlay.png", "predict.json"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  const cv::Mat d = io::readDepthImage(out / "frame-000000.depth.png", 5000.0);
  EXPECT_GT(cv::countNonZero(d), 0.99 * d.total());
  std::ifstream in(out / "predict.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frames"].size(), 2u);
  EXPECT_EQ(j["metric"], false);
  EXPECT_GT(j["accuracy"]["best_per_frame_scale"]["frame_mean"]["correct_share"].get<double>(), 0.15);
}

TEST(CliPredict, BadCardIsOneLineError) {
  test::TempDir tmp;
  const auto r = test::runCli("predict x.jpg --model " + (tmp / "missing.yaml").string() + " --out " + tmp.path().string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("missing.yaml"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace cnnslam::cnn
