// ViewerState: the viewer's trajectory and points follow the key-frames' latest poses (a loop closure shows at
// once), and a finished run's folder loads or is a clear error.
#include "cnnslam/viewer/viewer_state.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "cnnslam/map/model_ply.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;

namespace {

publish::KeyframeReport keyframe(int id, const geometry::SE3& T_w_kf, bool final) {
  publish::KeyframeReport r;
  r.id = id;
  r.final = final;
  r.T_w_kf = T_w_kf;
  if (final) {
    r.depth_m = cv::Mat(24, 32, CV_32FC1, cv::Scalar(2.0f));
    r.image_bgr = cv::Mat(24, 32, CV_8UC3, cv::Scalar(0, 0, 255));
  }
  return r;
}

publish::FrameReport frame(int index, int keyframe_id, const geometry::SE3& T_w_c) {
  publish::FrameReport r;
  r.index = index;
  r.keyframe_id = keyframe_id;
  r.T_w_c = T_w_c;
  r.tracked = true;
  return r;
}

TEST(ViewerState, TrajectoryAndPointsFollowTheKeyframesLatestPoses) {
  viewer::ViewerSettings settings;
  settings.point_stride_px = 4;
  viewer::ViewerState s(camera::PinholeCamera(32, 24, 30, 30, 15.5, 11.5), settings);
  const geometry::SE3 I;
  const geometry::SE3 T_w_kf1(geometry::SO3(), Eigen::Vector3d(1, 0, 0));
  s.onKeyframe(keyframe(0, I, false));
  s.onFrame(frame(0, 0, I));
  s.onKeyframe(keyframe(1, T_w_kf1, false));
  s.onFrame(frame(1, 1, geometry::SE3(geometry::SO3(), Eigen::Vector3d(1.5, 0, 0))));
  s.onKeyframe(keyframe(1, T_w_kf1, true));
  nlohmann::json j = s.state();
  ASSERT_EQ(j["frames"], 2);
  EXPECT_NEAR(j["trajectory"][1][0].get<double>(), 1.5, 1e-9);
  const std::size_t n = j["points"].get<std::size_t>();
  EXPECT_EQ(n, 8u * 6u);  // 32 x 24 every 4th pixel
  std::string bin = s.pointsBinary();
  ASSERT_EQ(bin.size(), n * 6 * sizeof(float));
  float p[6];
  std::memcpy(p, bin.data(), sizeof p);
  EXPECT_NEAR(p[2], 2.0f, 1e-6);          // depth 2 along the key-frame's axis
  EXPECT_NEAR(p[3], 1.0f, 1e-6);          // red (the image's BGR 0, 0, 255)
  // An optimisation moves key-frame 1 by +1 in y and doubles its scale: its frame and its points follow.
  publish::KeyframePosesReport poses;
  poses.optimisation = 1;
  poses.S_w_kf[0] = geometry::Sim3::fromSE3(I);
  poses.S_w_kf[1] = geometry::Sim3(geometry::SO3(), Eigen::Vector3d(1, 1, 0), 2.0);
  s.onKeyframePoses(poses);
  j = s.state();
  EXPECT_NEAR(j["trajectory"][1][0].get<double>(), 1.0 + 2.0 * 0.5, 1e-9);
  EXPECT_NEAR(j["trajectory"][1][1].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(j["trajectory"][0][0].get<double>(), 0.0, 1e-9);
  bin = s.pointsBinary();
  std::memcpy(p, bin.data(), sizeof p);
  EXPECT_NEAR(p[2], 4.0f, 1e-5);  // scale 2
  EXPECT_GT(j["version"].get<long>(), 0);
}

TEST(ViewerState, AFinishedRunLoadsOrIsAClearError) {
  test::TempDir dir("cnnslam_viewer");
  try {
    viewer::ViewerState::fromRunFolder(dir.path());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("trajectory.txt"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "trajectory.txt") << "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";
  std::ofstream(dir / "keyframes.txt") << "0 0 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";
  std::ofstream(dir / "run.json") << R"({"ended": "completed", "counts": {"lost_frames": 1}, "timing": {"fps": 31.5}})";
  const auto s = viewer::ViewerState::fromRunFolder(dir.path());
  const nlohmann::json j = s->state();
  EXPECT_EQ(j["frames"], 3);
  EXPECT_EQ(j["keyframes"], 2);
  EXPECT_EQ(j["lost"], 1);
  EXPECT_DOUBLE_EQ(j["fps"].get<double>(), 31.5);
  std::ofstream(dir / "run.json") << "{not json";
  EXPECT_THROW(viewer::ViewerState::fromRunFolder(dir.path()), Error);
}

TEST(ViewerState, AFinishedRunsModelIsShownByClassWithItsLegend) {
  test::TempDir dir("cnnslam_viewer");
  std::ofstream(dir / "trajectory.txt") << "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n";
  std::ofstream(dir / "run.json")
      << R"({"ended": "completed", "global_model": {"semantic": {"classes": ["background", "chair", "table"]}}})";
  std::vector<map::ModelPoint> model(4);
  const int labels[] = {1, 2, 2, -1};
  for (int i = 0; i < 4; ++i) {
    model[static_cast<std::size_t>(i)].position_w = Eigen::Vector3f(static_cast<float>(i), 0, 1);
    model[static_cast<std::size_t>(i)].normal_w = Eigen::Vector3f(0, 0, -1);
    model[static_cast<std::size_t>(i)].colour_bgr = cv::Vec3b(255, 255, 255);  // white in the image
    model[static_cast<std::size_t>(i)].label = labels[i];
  }
  const std::vector<cv::Vec3b> palette = {{0, 0, 0}, {0, 0, 255}, {255, 0, 0}};  // BGR: -, red, blue
  map::writeModelPly(dir / "map.ply", model, map::PlyColour::Image);
  map::writeModelPly(dir / "map_semantic.ply", model, map::PlyColour::Class, palette);

  const auto s = viewer::ViewerState::fromRunFolder(dir.path());
  const nlohmann::json classes = s->state()["classes"];
  ASSERT_EQ(classes.size(), 2u);  // the classes that have points; unlabelled points are not one
  EXPECT_EQ(classes[0]["name"], "chair");
  EXPECT_EQ(classes[0]["points"], 1);
  EXPECT_EQ(classes[0]["colour"], nlohmann::json({1.0, 0.0, 0.0}));
  EXPECT_EQ(classes[1]["name"], "table");
  EXPECT_EQ(classes[1]["points"], 2);
  EXPECT_EQ(classes[1]["colour"], nlohmann::json({0.0, 0.0, 1.0}));
  const auto colours = [](const std::string& bin) {
    std::vector<float> f(bin.size() / sizeof(float));
    std::memcpy(f.data(), bin.data(), bin.size());
    std::vector<Eigen::Vector3f> c;
    for (std::size_t i = 0; i + 6 <= f.size(); i += 6) c.emplace_back(f[i + 3], f[i + 4], f[i + 5]);
    return c;
  };
  const auto by_image = colours(s->pointsBinary(false)), by_class = colours(s->pointsBinary(true));
  ASSERT_EQ(by_image.size(), 4u);
  ASSERT_EQ(by_class.size(), 4u);
  for (const auto& c : by_image) EXPECT_EQ(c, Eigen::Vector3f(1, 1, 1));
  EXPECT_EQ(by_class[0], Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(by_class[1], Eigen::Vector3f(0, 0, 1));
  EXPECT_EQ(by_class[2], Eigen::Vector3f(0, 0, 1));
  EXPECT_NE(by_class[3], Eigen::Vector3f(1, 1, 1));  // no class: grey, not the image's colour

  // A map_semantic.ply of another model is a clear error, not a wrong picture.
  model.pop_back();
  map::writeModelPly(dir / "map_semantic.ply", model, map::PlyColour::Class, palette);
  try {
    viewer::ViewerState::fromRunFolder(dir.path());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("map_semantic.ply"), std::string::npos) << e.what();
  }
  // Without semantics: no legend, and by class is the image's colours.
  std::filesystem::remove(dir / "map_semantic.ply");
  const auto plain = viewer::ViewerState::fromRunFolder(dir.path());
  EXPECT_TRUE(plain->state()["classes"].empty());
  EXPECT_EQ(colours(plain->pointsBinary(true)), colours(plain->pointsBinary(false)));
}

}  // namespace

// The run's model (live, then final): its points stand for the key-frames fused into it, newer key-frames
// show their own; with labels, the points by class and the legend.
TEST(ViewerState, TheRunsModelStandsForItsKeyframesAndGivesTheLegend) {
  viewer::ViewerSettings settings;
  settings.point_stride_px = 4;
  viewer::ViewerState s(camera::PinholeCamera(32, 24, 30, 30, 15.5, 11.5), settings);
  const geometry::SE3 I;
  s.onKeyframe(keyframe(0, I, false));
  s.onKeyframe(keyframe(0, I, true));
  s.onKeyframe(keyframe(1, I, false));
  s.onKeyframe(keyframe(1, I, true));
  EXPECT_TRUE(s.state()["model"].is_null());
  EXPECT_EQ(s.state()["points"], 2u * 48u);

  publish::ModelReport m;
  m.optimisation = 3;
  m.keyframe_ids = {0};  // key-frame 1 came after the fusion
  m.positions_w = {Eigen::Vector3f(5, 0, 0), Eigen::Vector3f(6, 0, 0), Eigen::Vector3f(7, 0, 0)};
  m.colours_bgr = {cv::Vec3b(255, 0, 0), cv::Vec3b(255, 0, 0), cv::Vec3b(255, 0, 0)};
  m.labels = {1, 1, -1};
  m.class_names = {"background", "chair"};
  m.palette_bgr = {cv::Vec3b(0, 0, 0), cv::Vec3b(0, 255, 0)};
  const long points_before = s.state()["points_version"].get<long>();
  s.onFrame(frame(0, 1, I));
  EXPECT_EQ(s.state()["points_version"].get<long>(), points_before) << "a frame does not change the points";
  s.onModel(m);
  nlohmann::json j = s.state();
  EXPECT_GT(j["points_version"].get<long>(), points_before) << "a model does";
  ASSERT_FALSE(j["model"].is_null());
  EXPECT_EQ(j["model"]["points"], 3u);
  EXPECT_EQ(j["model"]["keyframes"], 1u);
  EXPECT_EQ(j["model"]["final"], false);
  EXPECT_EQ(j["points"], 3u + 48u);  // the model, and key-frame 1's own points
  ASSERT_EQ(j["classes"].size(), 1u);
  EXPECT_EQ(j["classes"][0]["name"], "chair");
  EXPECT_EQ(j["classes"][0]["points"], 2u);

  std::string bin = s.pointsBinary();
  ASSERT_EQ(bin.size(), (3u + 48u) * 6 * sizeof(float));
  float p[6];
  std::memcpy(p, bin.data(), sizeof p);
  EXPECT_FLOAT_EQ(p[0], 5.0f);
  EXPECT_FLOAT_EQ(p[5], 1.0f);  // blue: the image's colour (BGR 255, 0, 0)
  bin = s.pointsBinary(true);
  std::memcpy(p, bin.data(), sizeof p);
  EXPECT_FLOAT_EQ(p[4], 1.0f);  // green: the chair's palette colour
  std::memcpy(p, bin.data() + 2 * sizeof p, sizeof p);
  EXPECT_FLOAT_EQ(p[3], 0.5f);  // no class: grey

  // The final model holds both key-frames.
  m.final = true;
  m.keyframe_ids = {0, 1};
  s.onModel(m);
  j = s.state();
  EXPECT_EQ(j["model"]["final"], true);
  EXPECT_EQ(j["points"], 3u);
}
