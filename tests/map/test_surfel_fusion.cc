// Surfel fusion (map/surfel_fusion.h, through GlobalModel): overlapping key-frames merge into one layer whose
// noise averages down; a layer placed wrongly by one key-frame and seen through by later ones goes; points
// with no surface around them go; every normal is a unit vector; key-frames with no usable depth add
// nothing and an empty model still writes a valid PLY.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "cnnslam/map/global_model.h"
#include "cnnslam/map/model_mesh.h"
#include "cnnslam/map/model_ply.h"
#include "cnnslam/map/surfel_fusion.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;

namespace {
const camera::PinholeCamera kCamera(160, 120, 120, 120, 79.5, 59.5);

// The depth of the plane z = plane_z (world) seen from a camera at (x, 0, 0) looking along +z, with
// Gaussian noise of relative sigma `noise`.
cv::Mat planeDepth(double plane_z, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  cv::Mat d(kCamera.height(), kCamera.width(), CV_32F);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) d.at<float>(y, x) = static_cast<float>(plane_z * (1.0 + noise * n(rng)));
  return d;
}
geometry::SE3 at(double x) { return geometry::SE3(geometry::SO3(), Eigen::Vector3d(x, 0, 0)); }
cv::Mat variance(const cv::Mat& depth, double rel_sigma) { return depth.mul(depth) * (rel_sigma * rel_sigma); }
const cv::Mat kGrey(kCamera.height(), kCamera.width(), CV_8UC3, cv::Scalar(90, 120, 150));
map::GlobalModelSettings surfels() {
  map::GlobalModelSettings s;
  s.fusion = "surfels";
  return s;
}
}  // namespace

TEST(SurfelFusion, OverlappingKeyframesMergeAndTheirNoiseAveragesDown) {
  const double sigma = 0.005;  // 1 cm at 2 m
  map::GlobalModel model(surfels());
  std::size_t one_keyframe = 0;
  for (int k = 0; k < 4; ++k) {
    const cv::Mat d = planeDepth(2.0, sigma, 10u + static_cast<unsigned>(k));
    model.setKeyframe(k, at(0.04 * k), d, variance(d, sigma), kGrey, kCamera);
    if (k == 0) one_keyframe = model.fuse().size();
  }
  map::ModelStats stats;
  const auto points = model.fuse(&stats);
  ASSERT_GT(one_keyframe, 3000u);
  // Four key-frames of one plane, shifted by a few per cent of the view: about one key-frame's surfels.
  EXPECT_LT(points.size(), 1.5 * one_keyframe) << "the views did not merge";
  EXPECT_GT(stats.multi_view_points, points.size() / 2);
  double sum2 = 0;
  int fused = 0, facing = 0;
  for (const auto& m : points) {
    EXPECT_NEAR(m.normal_w.norm(), 1.0, 1e-4);
    if (-m.normal_w.z() > 0.8) ++facing;  // within 37 degrees of the plane's normal (noisy depth)
    if (m.observations < 4) continue;
    sum2 += (m.position_w.z() - 2.0) * (m.position_w.z() - 2.0);
    ++fused;
  }
  EXPECT_GT(facing, 0.99 * static_cast<double>(points.size()));
  ASSERT_GT(fused, 500);
  // Four measurements of sigma 1 cm average to 0.5 cm; the test allows 0.75 cm.
  EXPECT_LT(std::sqrt(sum2 / fused), 0.75 * sigma * 2.0);
}

TEST(SurfelFusion, ALayerLaterKeyframesSeeThroughIsRemoved) {
  map::GlobalModel model(surfels());
  // Key-frame 0 places the left half of the plane 0.6 m too near (a monocular depth gone wrong there).
  cv::Mat ghost = planeDepth(2.0, 0.0, 1);
  ghost(cv::Rect(0, 0, ghost.cols / 2, ghost.rows)).setTo(1.4f);
  model.setKeyframe(0, at(0.0), ghost, variance(ghost, 0.01), kGrey, kCamera);
  ASSERT_FALSE(model.fuse().empty());
  // Later key-frames, further left, see the whole ghost in front of the plane.
  for (int k = 1; k <= 3; ++k) {
    const cv::Mat d = planeDepth(2.0, 0.0, 1);
    model.setKeyframe(k, at(-0.03 * k), d, variance(d, 0.01), kGrey, kCamera);
  }
  map::ModelStats stats;
  const auto points = model.fuse(&stats);
  int in_front = 0, left_covered = 0;
  for (const auto& m : points) {
    if (m.position_w.z() < 1.9f) ++in_front;
    if (m.position_w.x() < -0.3f && std::abs(m.position_w.z() - 2.0f) < 0.02f) ++left_covered;
  }
  EXPECT_EQ(in_front, 0) << "the ghost layer stayed";
  EXPECT_GT(stats.fusion.removed_seen_through, 1000u);
  EXPECT_GT(left_covered, 500) << "the true surface behind the ghost must be there";
}

TEST(SurfelFusion, SurfelsWithNoSurfaceAroundThemAreRemoved) {
  // Samples on a plane 2 m away, every 2 cm, and two samples flung 1 m in front of it, 10 cm apart.
  const float spacing_per_depth = 0.01f;
  map::KeyframeGeometry kf;
  kf.S_w_kf = geometry::Sim3::fromSE3(geometry::SE3());
  kf.uv_from_ray = Eigen::Vector4f(1.0f, 1.0f, 0.5f, 0.5f);  // a 90-degree view
  kf.grid_intrinsics = Eigen::Vector4f(50.0f, 50.0f, 49.5f, 49.5f);
  kf.grid_width = kf.grid_height = 100;
  kf.spacing_per_depth = spacing_per_depth;
  std::vector<map::KeyframeSample> samples;
  auto add = [&](float x, float y, float z) {
    samples.push_back({Eigen::Vector3f(x, y, z), Eigen::Vector3f(0, 0, -1), cv::Vec3b(1, 2, 3), 1.0f, 0.01f});
  };
  for (int i = -20; i <= 20; ++i)
    for (int j = -20; j <= 20; ++j) add(0.02f * static_cast<float>(i), 0.02f * static_cast<float>(j), 2.0f);
  add(0.0f, 0.0f, 1.0f);
  add(0.1f, 0.0f, 1.0f);
  map::SurfelFusion fusion;
  fusion.addKeyframe(0, kf, samples);
  map::SurfelStats stats;
  const auto points = fusion.finish(&stats);
  EXPECT_EQ(stats.removed_isolated, 2u);
  EXPECT_EQ(points.size(), 41u * 41u) << "the plane's surfels, corners included, all have neighbours";
  for (const auto& m : points) EXPECT_FLOAT_EQ(m.position_w.z(), 2.0f);
}

TEST(SurfelFusion, KeyframesWithoutUsableDepthAddNothing) {
  map::GlobalModel model(surfels());
  const cv::Mat good = planeDepth(2.0, 0.0, 1);
  model.setKeyframe(0, at(0.0), good, variance(good, 0.01), kGrey, kCamera);
  const auto before = model.fuse();
  ASSERT_FALSE(before.empty());
  const cv::Mat nan(good.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  const cv::Mat zero(good.size(), CV_32F, cv::Scalar(0.0f));
  model.setKeyframe(1, at(0.0), nan, cv::Mat(), kGrey, kCamera);
  model.setKeyframe(2, at(0.0), zero, cv::Mat(), kGrey, kCamera);
  // Absurdly far, with and without a variance (which would itself overflow): no float arithmetic on them.
  int id = 3;
  for (float far_m : {1e10f, 1e18f, 1e30f}) {
    const cv::Mat far(good.size(), CV_32F, cv::Scalar(far_m));
    model.setKeyframe(id++, at(0.0), far, cv::Mat(), kGrey, kCamera);
    model.setKeyframe(id++, at(0.0), far, variance(far, 0.01), kGrey, kCamera);
  }
  map::ModelStats stats;
  const auto after = model.fuse(&stats);
  EXPECT_EQ(stats.keyframes, 9);
  EXPECT_EQ(stats.fusion.empty_keyframes, 8u);
  EXPECT_EQ(stats.fusion.registration_spread.size(), 9u);
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) ASSERT_EQ(after[i].position_w, before[i].position_w);

  // A model with no points writes a valid, empty PLY.
  test::TempDir dir;
  map::writeModelPly(dir.path() / "empty.ply", {}, map::PlyColour::Image);
  EXPECT_TRUE(map::readModelPly(dir.path() / "empty.ply").empty());
}

// The mesh (map/model_mesh.h): the TSDF of three key-frames of a plane 2 m away is a surface on that plane,
// coloured by the key-frames and labelled by the nearest surfel, and map_mesh.ply reads back.
TEST(ModelMesh, ThreeViewsOfAPlaneMeshIntoThePlane) {
  map::GlobalModel model(surfels());
  // Class 1 on the left of x = 0 (world), class 0 on the right: the vertices take the nearest point's.
  std::vector<cv::Mat> classes = {cv::Mat(kCamera.height(), kCamera.width(), CV_32F, cv::Scalar(0.2f)),
                                  cv::Mat(kCamera.height(), kCamera.width(), CV_32F, cv::Scalar(0.8f))};
  for (int k = 0; k < 3; ++k) {
    const cv::Mat d = planeDepth(2.0, 0.002, 20u + static_cast<unsigned>(k));
    // The column of world x = 0 in this key-frame (camera at x = 0.05 k, depth 2 m).
    const int split = static_cast<int>(std::lround(kCamera.cx() - kCamera.fx() * 0.05 * k / 2.0));
    std::vector<cv::Mat> c = {classes[0].clone(), classes[1].clone()};
    c[0](cv::Rect(split, 0, kCamera.width() - split, kCamera.height())).setTo(0.8f);
    c[1](cv::Rect(split, 0, kCamera.width() - split, kCamera.height())).setTo(0.2f);
    model.setKeyframe(k, at(0.05 * k), d, variance(d, 0.002), kGrey, kCamera, c);
  }
  map::ModelStats stats;
  const auto points = model.fuse(&stats);
  const map::ModelMesh mesh = map::buildMesh(model, points, stats.sample_spacing);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  ASSERT_GT(mesh.vertices.size(), 500u);
  EXPECT_NEAR(mesh.voxel_size, 2.0 * stats.sample_spacing, 1e-9);
  int on_plane = 0, labelled = 0, clear = 0;
  for (const auto& v : mesh.vertices) {
    if (std::abs(v.position_w.z() - 2.0f) < 0.5 * mesh.voxel_size) ++on_plane;
    if (std::abs(v.position_w.x()) < 0.05f) continue;  // near the class boundary
    ++clear;
    if (v.label == (v.position_w.x() < 0 ? 1 : 0)) ++labelled;
    EXPECT_NEAR(v.colour_bgr[0], 90, 2);
    EXPECT_NEAR(v.colour_bgr[2], 150, 2);
  }
  EXPECT_GT(on_plane, 0.95 * static_cast<double>(mesh.vertices.size()));
  ASSERT_GT(clear, 500);
  EXPECT_GT(labelled, 0.98 * clear);
  for (const auto& t : mesh.triangles)
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(t[i] >= 0 && t[i] < static_cast<int>(mesh.vertices.size()));

  test::TempDir dir;
  map::writeMeshPly(dir.path() / "map_mesh.ply", mesh, map::PlyColour::Image);
  const auto back = map::readModelPly(dir.path() / "map_mesh.ply");
  ASSERT_EQ(back.size(), mesh.vertices.size());
  EXPECT_EQ(back[0].position_w, mesh.vertices[0].position_w);
  // An empty model meshes to nothing, and that is a valid file too.
  EXPECT_TRUE(map::buildMesh(map::GlobalModel(), {}, 0.0).triangles.empty());
  map::writeMeshPly(dir.path() / "empty_mesh.ply", {}, map::PlyColour::Image);
  EXPECT_TRUE(map::readModelPly(dir.path() / "empty_mesh.ply").empty());
}

// The voxels' isolated-point rule (global_model.isolated_min_neighbours): a patch flung in front of a wall
// goes when it is on, and stays when it is off (the default).
TEST(GlobalModel, AnIsolatedPatchGoesFromTheVoxelsWhenAsked) {
  cv::Mat d = planeDepth(2.0, 0.0, 1);
  d(cv::Rect(80, 60, 5, 5)).setTo(0.5f);
  auto count_in_front = [&](int min_neighbours) {
    map::GlobalModelSettings settings;
    settings.isolated_min_neighbours = min_neighbours;
    map::GlobalModel model(settings);
    model.setKeyframe(0, at(0.0), d, variance(d, 0.01), kGrey, kCamera);
    map::ModelStats stats;
    const auto points = model.fuse(&stats);
    EXPECT_GT(points.size(), 1000u);
    int in_front = 0;
    for (const auto& m : points) in_front += m.position_w.z() < 1.0f;
    return std::make_pair(in_front, stats.fusion.removed_isolated);
  };
  const auto [kept, none_removed] = count_in_front(0);
  EXPECT_GT(kept, 0);
  EXPECT_EQ(none_removed, 0u);
  const auto [left, removed] = count_in_front(4);
  EXPECT_EQ(left, 0);
  EXPECT_GT(removed, 0u);
}

TEST(GlobalModel, AnUnknownFusionIsAnErrorNamingTheKey) {
  map::GlobalModelSettings settings;
  settings.fusion = "octree";
  try {
    map::GlobalModel model(settings);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("global_model.fusion"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("octree"), std::string::npos) << e.what();
  }
}
