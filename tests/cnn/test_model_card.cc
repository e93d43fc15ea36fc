#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <regex>
#include <sstream>

#include <opencv2/core.hpp>

#include "cnn_test_util.h"
#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/cnn/model_card.h"
#include "cnnslam/util/error.h"

namespace cnnslam::cnn {
namespace {
namespace fs = std::filesystem;
using testing::cardPath;

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The PyDNet card with the weights as an absolute path, so it can be written anywhere.
std::string pydnetCardText(const fs::path& weights) {
  std::string t = readText(cardPath("pydnet-matterport.yaml"));
  return std::regex_replace(t, std::regex("weights: .*"), "weights: " + weights.string());
}

void expectCardError(const std::string& text, const std::string& field) {
  const fs::path card = "/some/where/bad-card.yaml";
  try {
    parseModelCard(text, card);
    FAIL() << "no error for a bad '" << field << "'";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(card.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(field), std::string::npos) << msg;
  }
}

TEST(ModelCard, ProjectCardsLoad) {
  CNNSLAM_REQUIRE_SHARED(models, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  const ModelCard p = loadModelCard(cardPath("pydnet-matterport.yaml"));
  EXPECT_EQ(p.name, "pydnet-matterport");
  EXPECT_EQ(p.task, Task::Depth);
  EXPECT_EQ(p.input_width, 640);
  EXPECT_EQ(p.input_height, 448);
  EXPECT_EQ(p.channel_order, ChannelOrder::Rgb);
  EXPECT_NEAR(p.scale, 1.0 / 255, 1e-12);
  EXPECT_EQ(p.output_kind, DepthOutput::Relative);
  EXPECT_NEAR(p.output_scale, 0.148, 1e-12);
  EXPECT_FALSE(p.train_focal_px);
  EXPECT_FALSE(p.isMetric());
  ASSERT_EQ(p.ignore_pixels.size(), 1u);
  EXPECT_EQ(p.ignore_pixels[0], cv::Point(0, 0));
  EXPECT_TRUE(fs::is_regular_file(p.weights));
  // The weights are referenced in ../shared, not copied into the project.
  EXPECT_EQ(p.weights.string().find(fs::weakly_canonical(cardPath("")).string()), std::string::npos);

  for (const char* f : {"espnetv2-pascal-s2.yaml", "espnetv2-pascal-s1.yaml"}) {
    const ModelCard s = loadModelCard(cardPath(f));
    EXPECT_EQ(s.task, Task::Segmentation);
    EXPECT_EQ(s.class_names.size(), 21u);
    EXPECT_EQ(s.palette_bgr.size(), 21u);
    EXPECT_EQ(s.class_names[20], "tvmonitor");
    EXPECT_EQ(s.palette_bgr[1], cv::Vec3b(0, 0, 128));  // aeroplane, RGB (128,0,0) stored as BGR
  }
  const ModelCard c = loadModelCard(cardPath("espnet-cityscapes.yaml"));
  EXPECT_EQ(c.input_width, 512);
  EXPECT_EQ(c.input_height, 256);
  EXPECT_EQ(c.channel_order, ChannelOrder::Bgr);
  EXPECT_EQ(c.class_names.size(), 20u);
  EXPECT_EQ(c.class_names[6], "traffic light");
}

TEST(ModelCard, WithNoneNamedEveryProjectCardIsListedInOrder) {
  const std::vector<fs::path> all = modelCards({});
  ASSERT_GE(all.size(), 2u);
  EXPECT_TRUE(std::is_sorted(all.begin(), all.end()));
  bool found = false;
  for (const fs::path& c : all) {
    EXPECT_EQ(c.extension(), ".yaml") << c;
    found |= fs::equivalent(c, cardPath("pydnet-matterport.yaml"));
  }
  EXPECT_TRUE(found) << "the project's pydnet-matterport.yaml is not among " << all.size() << " cards";
  const std::vector<fs::path> named = modelCards({cardPath("pydnet-matterport.yaml").string()});
  ASSERT_EQ(named.size(), 1u);
  EXPECT_TRUE(fs::equivalent(named[0], cardPath("pydnet-matterport.yaml")));
}

TEST(ModelCard, BadCardsNameFileAndField) {
  CNNSLAM_REQUIRE_SHARED(weights, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  const std::string good = pydnetCardText(weights);
  EXPECT_NO_THROW(parseModelCard(good, "/some/where/bad-card.yaml"));
  // Missing fields.
  expectCardError(std::regex_replace(good, std::regex("\nname: .*"), ""), "name");
  expectCardError(std::regex_replace(good, std::regex("\nlicence: [^\n]*\n[^\n]*\n[^\n]*"), "\n"), "licence");
  expectCardError(std::regex_replace(good, std::regex("  channel_order: rgb\n"), ""), "input.channel_order");
  expectCardError(std::regex_replace(good, std::regex("  train_focal_px: none.*\n"), ""), "output.train_focal_px");
  // Wrong types / values.
  expectCardError(std::regex_replace(good, std::regex("width: 640 "), "width: wide "), "input.width");
  expectCardError(std::regex_replace(good, std::regex("mean: \\[0, 0, 0\\]"), "mean: 0"), "input.mean");
  expectCardError(std::regex_replace(good, std::regex("task: depth"), "task: colour"), "task");
  expectCardError(std::regex_replace(good, std::regex("kind: relative"), "kind: sideways"), "output.kind");
  expectCardError(std::regex_replace(good, std::regex("train_focal_px: none"), "train_focal_px: 500"),
                  "output.train_focal_px");  // relative networks have none
  expectCardError(std::regex_replace(good, std::regex("kind: relative"), "kind: metric"),
                  "output.train_focal_px");  // metric networks need one
  expectCardError(std::regex_replace(good, std::regex("scale: 1/255"), "scale: 1/zero"), "input.scale");
  // Weights missing.
  expectCardError(std::regex_replace(good, std::regex("weights: .*"), "weights: no-such-net.onnx"), "weights");
  // A card file that does not exist.
  EXPECT_THROW(loadModelCard("/no/such/card.yaml"), Error);
}

TEST(ModelCard, OutputShapeMismatchIsReported) {
  CNNSLAM_REQUIRE_SHARED(weights, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  std::string text = pydnetCardText(weights);
  text = std::regex_replace(text, std::regex("output:\n  width: 640\n  height: 448"), "output:\n  width: 320\n  height: 240");
  const fs::path card = "/some/where/pydnet-320x240.yaml";
  try {
    // Refused when loaded (one forward pass then), not at the first key-frame.
    OnnxDepthPredictor net(parseModelCard(text, card), {2});
    FAIL() << "no error for a wrong output shape";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(card.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find("1x1x448x640"), std::string::npos) << msg;
    EXPECT_NE(msg.find("1x1x240x320"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace cnnslam::cnn
