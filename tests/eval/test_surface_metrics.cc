#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "cnnslam/eval/surface_metrics.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/util/error.h"

namespace cnnslam::eval {
namespace {

std::vector<Eigen::Vector3f> randomPoints(std::size_t n, float lo, float hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<Eigen::Vector3f> out(n);
  for (auto& p : out) p = {u(rng), u(rng), u(rng)};
  return out;
}

std::pair<std::uint32_t, float> bruteNearest(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& q) {
  std::uint32_t best = PointIndex::kNone;
  float best_d = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const float d = (points[i] - q).norm();
    if (d < best_d) {
      best_d = d;
      best = static_cast<std::uint32_t>(i);
    }
  }
  return {best, best_d};
}

TEST(PointIndex, MatchesBruteForce) {
  const auto points = randomPoints(3000, 0.0f, 1.0f, 1);
  const auto queries = randomPoints(600, -0.5f, 1.5f, 2);  // inside and well outside the cloud
  const PointIndex index(points);
  ASSERT_EQ(index.size(), points.size());
  for (const auto& q : queries) {
    const auto [i, d] = bruteNearest(points, q);
    const auto n = index.nearest(q);
    EXPECT_EQ(n.index, i);
    EXPECT_NEAR(n.distance_m, d, 1e-6f);
    // With a cap: found exactly when the true nearest is closer than the cap.
    const auto capped = index.nearest(q, 0.05f);
    if (d < 0.05f - 1e-6f) {
      EXPECT_EQ(capped.index, i);
    } else if (d > 0.05f + 1e-6f) {
      EXPECT_EQ(capped.index, PointIndex::kNone);
      EXPECT_TRUE(std::isinf(capped.distance_m));
    }
  }
}

TEST(PointIndex, ManyEqualCoordinatesAndParallelQueries) {
  // A grid: every split value is shared by many points (the ties nth_element leaves on both sides).
  std::vector<Eigen::Vector3f> points;
  for (int x = 0; x < 20; ++x)
    for (int y = 0; y < 20; ++y)
      for (int z = 0; z < 5; ++z) points.emplace_back(0.1f * x, 0.1f * y, 0.1f * z);
  const PointIndex index(points);
  const auto queries = randomPoints(20000, -0.3f, 2.2f, 3);
  const std::vector<float> d = nearestDistances(index, queries, 0.5f);
  ASSERT_EQ(d.size(), queries.size());
  for (std::size_t k = 0; k < queries.size(); k += 7) {
    const float truth = bruteNearest(points, queries[k]).second;
    if (truth < 0.5f - 1e-6f) {
      EXPECT_NEAR(d[k], truth, 1e-6f) << k;
    } else if (truth > 0.5f + 1e-6f) {
      EXPECT_TRUE(std::isinf(d[k])) << k;
    }
  }
}

TEST(PointIndex, EmptyFindsNothing) {
  const PointIndex index({});
  EXPECT_EQ(index.nearest({0, 0, 0}).index, PointIndex::kNone);
}

TEST(VoxelDownsample, OneMeanPerVoxel) {
  const std::vector<Eigen::Vector3f> points = {
      {0.001f, 0.001f, 0.001f}, {0.019f, 0.011f, 0.005f}, {0.031f, 0.0f, 0.0f}, {-0.001f, 0.0f, 0.0f}};
  const auto out = voxelDownsample(points, 0.02);
  ASSERT_EQ(out.size(), 3u);  // voxels (0,0,0) twice, (1,0,0), (-1,0,0)
  bool found_mean = false;
  for (const auto& p : out)
    if ((p - Eigen::Vector3f(0.010f, 0.006f, 0.003f)).norm() < 1e-6f) found_mean = true;
  EXPECT_TRUE(found_mean);
  EXPECT_THROW(voxelDownsample(points, 0.0), Error);
}

// The plane z = 0 over [0, 1] x [0, 1], every 1 cm.
std::vector<Eigen::Vector3f> planeGrid() {
  std::vector<Eigen::Vector3f> out;
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 100; ++j) out.emplace_back(0.01f * i, 0.01f * j, 0.0f);
  return out;
}

// Random points of the plane's square [x0, x1] x [0, 1] at height z.
std::vector<Eigen::Vector3f> planeSamples(std::size_t n, float x0, float x1, float z, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(x0, x1), uy(0.0f, 1.0f);
  std::vector<Eigen::Vector3f> out(n);
  for (auto& p : out) p = {ux(rng), uy(rng), z};
  return out;
}

TEST(SurfaceMetrics, PointsOnThePlane) {
  const auto reference = planeGrid();
  const SurfaceMetrics m = compareToSurface(planeSamples(5000, 0, 1, 0, 4), reference);
  EXPECT_EQ(m.points, 5000u);
  EXPECT_EQ(m.reference_points, reference.size());
  ASSERT_EQ(m.within_share.size(), 3u);
  EXPECT_DOUBLE_EQ(m.within_share[0], 1.0);  // at most 0.71 cm from a 1 cm grid point
  EXPECT_LT(m.median_m, 0.0071);
  EXPECT_LT(m.max_m, 0.0071);
  EXPECT_DOUBLE_EQ(m.far_share, 0.0);
  EXPECT_EQ(m.beyond_cap, 0u);
  EXPECT_GT(m.completeness_share, 0.999);
}

TEST(SurfaceMetrics, PointsSevenCentimetresOff) {
  const SurfaceMetrics m = compareToSurface(planeSamples(5000, 0, 1, 0.07f, 5), planeGrid());
  EXPECT_DOUBLE_EQ(m.within_share[0], 0.0);
  EXPECT_DOUBLE_EQ(m.within_share[1], 0.0);
  EXPECT_DOUBLE_EQ(m.within_share[2], 1.0);
  EXPECT_NEAR(m.median_m, 0.07, 0.001);
  EXPECT_NEAR(m.p90_m, 0.07, 0.001);
  EXPECT_DOUBLE_EQ(m.completeness_share, 0.0);  // nothing within 5 cm of the reference
}

TEST(SurfaceMetrics, HalfThePlaneIsHalfComplete) {
  const SurfaceMetrics m = compareToSurface(planeSamples(20000, 0, 0.5f, 0, 6), planeGrid());
  EXPECT_DOUBLE_EQ(m.within_share[0], 1.0);
  // Reference points with x <= 0.5 + 5 cm are reached: 56 of 101 columns.
  EXPECT_NEAR(m.completeness_share, 56.0 / 101.0, 0.01);
}

TEST(SurfaceMetrics, FarAndBeyondTheCap) {
  auto points = planeSamples(800, 0, 1, 0, 7);
  for (int k = 0; k < 100; ++k) points.emplace_back(0.5f, 0.5f, 1.5f);  // 1.5 m off: far, within the cap
  for (int k = 0; k < 100; ++k) points.emplace_back(0.5f, 0.5f, 3.0f);  // beyond the 2 m cap
  const SurfaceMetrics m = compareToSurface(points, planeGrid());
  EXPECT_DOUBLE_EQ(m.far_share, 0.2);
  EXPECT_EQ(m.beyond_cap, 100u);
  EXPECT_DOUBLE_EQ(m.max_m, 2.0);
  EXPECT_TRUE(m.atCap(m.max_m));
  EXPECT_NEAR(m.p90_m, 1.5, 1e-5);  // rank floor(0.9 * 999) = 899: the last of the 1.5 m points
  EXPECT_NEAR(m.within_share[2], 0.8, 1e-12);
  const nlohmann::json j = m.toJson();
  EXPECT_EQ(j["beyond_cap"], 100);
  EXPECT_EQ(j["within"].size(), 3u);
  EXPECT_NE(formatSurfaceTable(m).find(">= 2.000"), std::string::npos) << formatSurfaceTable(m);
}

TEST(SurfaceMetrics, BadInputIsAnError) {
  const auto reference = planeGrid();
  try {
    compareToSurface({}, reference, {}, "map.ply");
    FAIL() << "no error for an empty model";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("map.ply"), std::string::npos) << e.what();
  }
  EXPECT_THROW(compareToSurface(planeSamples(10, 0, 1, 0, 8), {}), Error);
  auto bad = planeSamples(10, 0, 1, 0, 8);
  bad[3].x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(compareToSurface(bad, reference), Error);
  SurfaceMetricsOptions o;
  o.search_cap_m = 0.5;  // below the 1 m far distance
  EXPECT_THROW(compareToSurface(planeSamples(10, 0, 1, 0, 8), reference, o), Error);
}

TEST(SurfaceMetrics, TransformPointsAppliesTheSimilarity) {
  AlignmentTransform T;
  T.R = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.t = {1, 2, 3};
  T.scale = 2;
  const auto out = transformPoints({{1, 0, 0}}, T);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR((out[0] - Eigen::Vector3f(1, 4, 3)).norm(), 0.0f, 1e-6f);
}

// A wall at z = 2 m in front of cameras that slide along x; a frame without ground truth in the middle.
class WallDataset : public io::Dataset {
 public:
  WallDataset() : camera_(64, 48, 200, 200, 31.5, 23.5) {}  // 1 cm pixels at 2 m
  size_t size() const override { return 12; }
  bool hasDepth() const override { return true; }
  bool hasGroundTruth() const override { return true; }
  const camera::PinholeCamera& camera() const override { return camera_; }
  std::string describe() const override { return "wall"; }

 protected:
  data::Frame load(size_t i, bool /*with_depth*/) const override {
    data::Frame f;
    f.index = static_cast<int>(i);
    f.timestamp_s = i / 30.0;
    f.image_bgr = cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(128));
    f.depth_m = cv::Mat(48, 64, CV_32F, cv::Scalar(2.0));
    f.depth_m.at<float>(0, 0) = 0.0f;  // invalid
    f.depth_m.at<float>(0, 1) = 9.0f;  // beyond max_depth_m
    if (i != 5) f.T_w_c_gt = geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * i, 0, 0.5));
    return f;
  }

 private:
  camera::PinholeCamera camera_;
};

TEST(SurfaceReference, WallFromDepthAndPoses) {
  const WallDataset dataset;
  const SurfaceReference r = buildSurfaceReference(dataset);
  EXPECT_EQ(r.frames_used, 2u);           // frames 0 and 10 (5 has no pose)
  EXPECT_EQ(r.frames_without_pose, 1u);
  EXPECT_EQ(r.depth_samples, 2u * (64 * 48 - 2));
  ASSERT_FALSE(r.points_w.empty());
  float x_min = 1e9f, x_max = -1e9f;
  for (const auto& p : r.points_w) {
    EXPECT_NEAR(p.z(), 2.5f, 1e-5f);  // the wall, placed by the poses' z = 0.5
    x_min = std::min(x_min, p.x());
    x_max = std::max(x_max, p.x());
  }
  // Frame 0 sees x in [-0.315, 0.315] m, frame 10 the same 1 m on: 32 x 24 voxels of 2 cm each, the outer ones
  // the mean of their two pixel columns.
  EXPECT_NEAR(x_min, -0.31f, 1e-5f);
  EXPECT_NEAR(x_max, 1.31f, 1e-5f);
  EXPECT_EQ(r.points_w.size(), 2u * 32 * 24);
  EXPECT_EQ(r.toJson()["points"], r.points_w.size());

  SurfaceReferenceSettings s;
  s.frame_stride = 0;
  EXPECT_THROW(buildSurfaceReference(dataset, s), Error);
  s.frame_stride = 5;
  s.max_depth_m = 1.0;  // the wall is beyond it: no points
  EXPECT_THROW(buildSurfaceReference(dataset, s), Error);
}

}  // namespace
}  // namespace cnnslam::eval
