// The global model (paper Sec. 3.5): fused points lie on the rendered surfaces, a re-placed key-frame moves
// its points, labels are voted across key-frames, and the PLY files round-trip.
#include <gtest/gtest.h>

#include <csignal>
#include <cstring>

#include <sys/resource.h>
#include <limits>

#include <fstream>

#include <opencv2/imgproc.hpp>

#include "cnnslam/map/global_model.h"
#include "cnnslam/map/model_ply.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;

namespace {
struct Rendered {
  std::vector<data::Frame> frames;
  camera::PinholeCamera camera;
};
Rendered render(int frames) {
  synth::SynthOptions o;
  o.seed = 4;
  o.num_frames = frames;
  o.width = 160;
  o.height = 120;
  o.supersample = 1;
  return {synth::renderFrames(o), synth::synthCamera(o)};
}
cv::Mat variance(const cv::Mat& depth, double rel_sigma) { return depth.mul(depth) * (rel_sigma * rel_sigma); }
}  // namespace

TEST(GlobalModel, FusedPointsLieOnTheSurfaces) {
  const Rendered r = render(40);
  map::GlobalModel model;
  for (int i : {0, 20, 39})
    model.setKeyframe(i, *r.frames[i].T_w_c_gt, r.frames[i].depth_m, variance(r.frames[i].depth_m, 0.01),
                      r.frames[i].image_bgr, r.camera);
  map::ModelStats stats;
  const auto points = model.fuse(&stats);
  EXPECT_EQ(stats.keyframes, 3);
  ASSERT_GT(points.size(), 2000u);
  EXPECT_GT(stats.multi_view_points, points.size() / 4) << "the three views overlap";
  // Each point seen from frame 0 must be on frame 0's exact surface (to the voxel size).
  const geometry::SE3 T_c_w = r.frames[0].T_w_c_gt->inverse();
  int checked = 0, on_surface = 0, with_normal = 0;
  for (const auto& m : points) {
    const Eigen::Vector3d p = T_c_w * m.position_w.cast<double>();
    if (p.z() <= 0) continue;
    const Eigen::Vector2d uv = r.camera.project(p);
    if (!r.camera.inImage(uv, 1)) continue;
    const float d = r.frames[0].depth_m.at<float>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x())));
    if (!(d > 0) || p.z() > d * 1.05) continue;  // hidden from frame 0
    ++checked;
    if (std::abs(p.z() - d) < 2.0 * stats.element_size + 0.01 * d) ++on_surface;
    if (m.normal_w.norm() > 0.5) ++with_normal;
  }
  ASSERT_GT(checked, 1000);
  EXPECT_GT(on_surface, 0.95 * checked) << on_surface << " of " << checked;
  EXPECT_EQ(with_normal, checked) << "every point has a normal";
}

TEST(GlobalModel, UncertainPixelsAreLeftOut) {
  const Rendered r = render(1);
  map::GlobalModel model;
  model.setKeyframe(0, *r.frames[0].T_w_c_gt, r.frames[0].depth_m, variance(r.frames[0].depth_m, 0.5),
                    r.frames[0].image_bgr, r.camera);
  EXPECT_TRUE(model.fuse().empty()) << "sigma 50% of the depth is above the 15% limit";
}

TEST(GlobalModel, ReplacingAKeyframeMovesItsPoints) {
  const Rendered r = render(1);
  map::GlobalModel model;
  const cv::Mat var = variance(r.frames[0].depth_m, 0.01);
  model.setKeyframe(7, *r.frames[0].T_w_c_gt, r.frames[0].depth_m, var, r.frames[0].image_bgr, r.camera);
  const auto before = model.fuse();
  const geometry::SE3 shift(geometry::SO3(), Eigen::Vector3d(0.5, 0, 0));
  EXPECT_TRUE(model.setKeyframePose(7, geometry::Sim3::fromSE3(shift * *r.frames[0].T_w_c_gt)));
  EXPECT_FALSE(model.setKeyframePose(8, geometry::Sim3::fromSE3(shift)));
  const auto after = model.fuse();
  ASSERT_GT(before.size(), 100u);
  Eigen::Vector3d mean_before = Eigen::Vector3d::Zero(), mean_after = Eigen::Vector3d::Zero();
  for (const auto& m : before) mean_before += m.position_w.cast<double>();
  for (const auto& m : after) mean_after += m.position_w.cast<double>();
  mean_before /= static_cast<double>(before.size());
  mean_after /= static_cast<double>(after.size());
  EXPECT_NEAR((mean_after - mean_before).x(), 0.5, 0.01);
  EXPECT_NEAR((mean_after - mean_before).y(), 0.0, 0.01);

  // A scale correction moves the points along their rays from the key-frame's centre.
  const geometry::SE3& T_w_kf = *r.frames[0].T_w_c_gt;
  EXPECT_TRUE(model.setKeyframePose(7, geometry::Sim3::fromSE3(T_w_kf, 2.0)));
  const auto scaled = model.fuse();
  ASSERT_GT(scaled.size(), 100u);
  Eigen::Vector3d mean_scaled = Eigen::Vector3d::Zero();
  for (const auto& m : scaled) mean_scaled += m.position_w.cast<double>();
  mean_scaled /= static_cast<double>(scaled.size());
  const Eigen::Vector3d c = T_w_kf.translation();
  EXPECT_NEAR((mean_scaled - c).norm(), 2.0 * (mean_before - c).norm(), 0.05 * (mean_before - c).norm());
}

TEST(GlobalModel, LabelsAreVotedAcrossKeyframes) {
  const Rendered r = render(1);
  const cv::Mat& depth = r.frames[0].depth_m;
  const cv::Mat var = variance(depth, 0.01);
  // Three key-frames at the same pose: two say class 1 (0.7), one says class 2 (0.8): class 1 must win.
  auto probs = [&](int winner, float p) {
    std::vector<cv::Mat> m(3);
    for (int k = 0; k < 3; ++k) m[k] = cv::Mat(depth.size(), CV_32F, cv::Scalar(k == winner ? p : (1 - p) / 2));
    return m;
  };
  map::GlobalModel model;
  model.setKeyframe(0, *r.frames[0].T_w_c_gt, depth, var, r.frames[0].image_bgr, r.camera, probs(1, 0.7f));
  model.setKeyframe(1, *r.frames[0].T_w_c_gt, depth, var, r.frames[0].image_bgr, r.camera, probs(1, 0.7f));
  model.setKeyframe(2, *r.frames[0].T_w_c_gt, depth, var, r.frames[0].image_bgr, r.camera, probs(2, 0.8f));
  map::ModelStats stats;
  const auto points = model.fuse(&stats);
  ASSERT_FALSE(points.empty());
  for (const auto& m : points) {
    ASSERT_EQ(m.label, 1);
    EXPECT_EQ(m.observations, 3);
    EXPECT_FALSE(m.label_consistent);
  }
  EXPECT_EQ(stats.consistent_labels, 0u);
  EXPECT_EQ(stats.multi_view_points, points.size());
  EXPECT_THROW(model.setKeyframe(3, *r.frames[0].T_w_c_gt, depth, var, r.frames[0].image_bgr, r.camera,
                                 std::vector<cv::Mat>(2, cv::Mat(depth.size(), CV_32F, cv::Scalar(0.5)))),
               Error);
}

// A spilled model (samples in a file, issue 19's bounded memory) is the same model, bit for bit: with class
// probabilities, a replaced key-frame, a depth correction and a moved key-frame. The file is unlinked.
TEST(GlobalModel, ASpilledModelIsTheSameModelAndLeavesNoFile) {
  const Rendered r = render(30);
  test::TempDir dir("cnnslam_spill");
  map::GlobalModelSettings spill_settings;
  spill_settings.spill_dir = dir.path();
  map::GlobalModel memory, spilled(spill_settings);
  const auto probs = [&](int i) {
    std::vector<cv::Mat> m(3);
    for (int k = 0; k < 3; ++k) m[k] = cv::Mat(r.frames[i].depth_m.size(), CV_32F, cv::Scalar(0.2f + 0.1f * ((k + i) % 3)));
    return m;
  };
  for (map::GlobalModel* model : {&memory, &spilled}) {
    for (int i : {0, 10, 20, 29})
      model->setKeyframe(i, *r.frames[i].T_w_c_gt, r.frames[i].depth_m, variance(r.frames[i].depth_m, 0.02),
                         r.frames[i].image_bgr, r.camera, probs(i));
    model->setKeyframe(10, *r.frames[12].T_w_c_gt, r.frames[12].depth_m, variance(r.frames[12].depth_m, 0.02),
                       r.frames[12].image_bgr, r.camera, probs(12));
    EXPECT_TRUE(model->scaleKeyframeDepth(20, [](float u, float v) { return 0.9f + 0.2f * u * v; }));
    EXPECT_TRUE(model->setKeyframePose(29, geometry::Sim3::fromSE3(*r.frames[28].T_w_c_gt, 1.1)));
  }
  map::ModelStats a_stats, b_stats;
  const auto a = memory.fuse(&a_stats);
  const auto b = spilled.fuse(&b_stats);
  ASSERT_GT(a.size(), 1000u);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a_stats.multi_view_points, b_stats.multi_view_points);
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].position_w, b[i].position_w) << i;
    ASSERT_EQ(a[i].normal_w, b[i].normal_w) << i;
    ASSERT_EQ(a[i].colour_bgr, b[i].colour_bgr) << i;
    ASSERT_EQ(a[i].confidence, b[i].confidence) << i;
    ASSERT_EQ(a[i].label, b[i].label) << i;
    ASSERT_EQ(a[i].label_probability, b[i].label_probability) << i;
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path())) << "the spill file is unlinked";
  // A folder where no file can be made is a clear error naming it.
  map::GlobalModelSettings missing;
  missing.spill_dir = dir.path() / "missing";
  try {
    map::GlobalModel model(missing);
    FAIL() << "a missing spill folder must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("spill file"), std::string::npos) << e.what();
  }
}

// A spill file that cannot take a key-frame (a full disk; here a file-size limit) keeps it in memory: the
// model is still whole and the same.
// A key-frame reported again (its depth refined since) reuses its region of the spill file where it fits, so
// re-reports do not grow the file; the model is that of the latest report.
TEST(GlobalModel, AKeyframeReportedAgainReusesItsSpillRegion) {
  const Rendered r = render(1);
  const cv::Mat& depth = r.frames[0].depth_m;
  const cv::Mat var = variance(depth, 0.01);
  test::TempDir dir;
  map::GlobalModelSettings settings;
  settings.spill_dir = dir.path();
  map::GlobalModel model(settings);
  cv::Mat half = depth.clone();
  half(cv::Rect(0, 0, depth.cols / 2, depth.rows)).setTo(0.0f);
  model.setKeyframe(1, *r.frames[0].T_w_c_gt, depth, var, r.frames[0].image_bgr, r.camera);
  const std::int64_t one = model.spillFileBytes();
  ASSERT_GT(one, 0);
  model.setKeyframe(1, *r.frames[0].T_w_c_gt, half, var, r.frames[0].image_bgr, r.camera);
  EXPECT_EQ(model.spillFileBytes(), one) << "fewer samples fit in the old region";
  const auto halved = model.fuse();
  model.setKeyframe(1, *r.frames[0].T_w_c_gt, depth, var, r.frames[0].image_bgr, r.camera);
  EXPECT_EQ(model.spillFileBytes(), one) << "as many as the region was made for";
  const auto whole = model.fuse();
  ASSERT_GT(whole.size(), 1000u);
  EXPECT_LT(halved.size(), 0.7 * static_cast<double>(whole.size())) << "the latest report is the model";
  model.setKeyframe(2, *r.frames[0].T_w_c_gt, depth, var, r.frames[0].image_bgr, r.camera);
  EXPECT_GT(model.spillFileBytes(), one) << "another key-frame takes a region of its own";
}

TEST(GlobalModel, ASpillFileThatCannotTakeMoreKeepsTheKeyframesInMemory) {
  const Rendered r = render(20);
  test::TempDir dir("cnnslam_spill_full");
  map::GlobalModelSettings spill_settings;
  spill_settings.spill_dir = dir.path();
  map::GlobalModel memory, spilled(spill_settings);
  for (int i : {0, 19}) {
    memory.setKeyframe(i, *r.frames[i].T_w_c_gt, r.frames[i].depth_m, variance(r.frames[i].depth_m, 0.02),
                       r.frames[i].image_bgr, r.camera);
  }
  // Writes past 4 kB fail with EFBIG (SIGXFSZ ignored) while the limit holds.
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  for (int i : {0, 19})
    spilled.setKeyframe(i, *r.frames[i].T_w_c_gt, r.frames[i].depth_m, variance(r.frames[i].depth_m, 0.02),
                        r.frames[i].image_bgr, r.camera);
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  const auto a = memory.fuse();
  const auto b = spilled.fuse();
  ASSERT_GT(a.size(), 500u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i].position_w, b[i].position_w) << i;
}

// A depth correction whose write-back fails keeps the corrected key-frame, its class probabilities too, in
// memory: the same model as one never spilled.
TEST(GlobalModel, ACorrectionTheSpillFileCannotTakeStaysInMemory) {
  const Rendered r = render(20);
  test::TempDir dir("cnnslam_spill_correct");
  map::GlobalModelSettings spill_settings;
  spill_settings.spill_dir = dir.path();
  map::GlobalModel memory, spilled(spill_settings);
  std::vector<cv::Mat> probs(3);
  for (int k = 0; k < 3; ++k) probs[k] = cv::Mat(r.frames[0].depth_m.size(), CV_32F, cv::Scalar(0.1f + 0.3f * k));
  for (map::GlobalModel* model : {&memory, &spilled})
    for (int i : {0, 19})
      model->setKeyframe(i, *r.frames[i].T_w_c_gt, r.frames[i].depth_m, variance(r.frames[i].depth_m, 0.02),
                         r.frames[i].image_bgr, r.camera, probs);
  const auto correction = [](float u, float v) { return 0.8f + 0.3f * u + 0.1f * v; };
  EXPECT_TRUE(memory.scaleKeyframeDepth(19, correction));
  // Key-frame 19 lies past the first 4 kB of the file: its write-back fails with EFBIG.
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const bool scaled = spilled.scaleKeyframeDepth(19, correction);
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_TRUE(scaled);
  const auto a = memory.fuse();
  const auto b = spilled.fuse();
  ASSERT_GT(a.size(), 500u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].position_w, b[i].position_w) << i;
    ASSERT_EQ(a[i].label, b[i].label) << i;
    ASSERT_EQ(a[i].label_probability, b[i].label_probability) << i;
  }
}

TEST(ModelPly, RoundTripsAndNamesATruncatedFile) {
  test::TempDir dir("cnnslam_ply");
  std::vector<map::ModelPoint> points(3);
  for (int i = 0; i < 3; ++i) {
    points[i].position_w = Eigen::Vector3f(i, 2 * i, -i);
    points[i].normal_w = Eigen::Vector3f(0, 0, 1);
    points[i].colour_bgr = cv::Vec3b(10, 20, static_cast<uchar>(30 + i));
    points[i].confidence = 0.5f * i;
    points[i].label = i - 1;
  }
  const auto path = dir / "map.ply";
  map::writeModelPly(path, points, map::PlyColour::Image);
  const auto back = map::readModelPly(path);
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].position_w, points[i].position_w);
    EXPECT_EQ(back[i].colour_bgr, points[i].colour_bgr);
    EXPECT_EQ(back[i].label, points[i].label);
    EXPECT_FLOAT_EQ(back[i].confidence, points[i].confidence);
  }
  map::writeModelPly(dir / "sem.ply", points, map::PlyColour::Class, {cv::Vec3b(0, 0, 0), cv::Vec3b(1, 2, 3)});
  const auto sem = map::readModelPly(dir / "sem.ply");
  EXPECT_EQ(sem[0].colour_bgr, cv::Vec3b(128, 128, 128)) << "no class: grey";
  EXPECT_EQ(sem[2].colour_bgr, cv::Vec3b(1, 2, 3));
  // Truncate the body.
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 5);
  try {
    map::readModelPly(path);
    FAIL() << "a truncated PLY must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos);
  }
}

TEST(ModelPly, AHugeAnnouncedCountOrABadHeaderIsAnErrorNotAnAllocation) {
  test::TempDir dir("cnnslam_ply");
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return dir / name;
  };
  const std::string props =
      "property float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
      "property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "property float confidence\nproperty int class\n";
  const auto huge = write("huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n" + props +
                                          "end_header\n");
  const auto bad_count = write("count.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 12x\n" + props +
                                               "end_header\n");
  const auto no_end = write("noend.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 0\n" + props);
  const auto not_ply = write("notply.ply", "hello\n");
  // One point whose x is NaN: accepted until the fuzz target checked it (a viewer's bounds and a mesher take
  // positions as finite).
  std::string nan_point(35, '\0');
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan_point.data(), &nan, sizeof nan);
  const auto nan_ply = write("nan.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1\n" + props +
                                            "end_header\n" + nan_point);
  for (const auto& [path, words] : std::vector<std::pair<std::filesystem::path, std::string>>{
           {huge, "truncated"}, {bad_count, "vertex count"}, {no_end, "end_header"}, {not_ply, "not a PLY"},
           {nan_ply, "point 0 has a non-finite position"}}) {
    try {
      map::readModelPly(path);
      ADD_FAILURE() << path << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  }
}
