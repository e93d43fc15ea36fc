// Tests of the synthetic sequence renderer: determinism, geometric exactness (warping one rendered frame into
// another with the exact depth and ground truth), textured vs texture-less surfaces, trajectories, and the
// TUM RGB-D folder it writes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/synth/renderer.h"
#include "cnnslam/synth/scene.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/synth/texture.h"
#include "cnnslam/synth/trajectory_gen.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

namespace {

using cnnslam::Error;
using cnnslam::camera::PinholeCamera;
using cnnslam::geometry::SE3;
using cnnslam::geometry::SO3;
using namespace cnnslam::synth;
namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

PinholeCamera smallCamera() { return PinholeCamera(320, 240, 262.5, 262.5, 159.5, 119.5); }

cv::Mat grey(const cv::Mat& bgr) {
  cv::Mat g, f;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  g.convertTo(f, CV_32F);
  return f;
}

float bilinear(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const float* r0 = img.ptr<float>(y0);
  const float* r1 = img.ptr<float>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

struct WarpStats {
  double mean_abs_error = 0;
  int count = 0;
  double fraction = 0;  // of A's pixels that were compared
};

// Warps frame A into frame B with A's depth and T_b_a; compares grey levels where the point is visible in B
// (depth test against B's depth) and away from depth edges in both images.
WarpStats warpError(const RenderOutput& a, const RenderOutput& b, const SE3& T_b_a, const PinholeCamera& cam) {
  const cv::Mat ga = grey(a.bgr), gb = grey(b.bgr);
  double sum = 0;
  int n = 0;
  for (int v = 1; v < cam.height() - 1; ++v)
    for (int u = 1; u < cam.width() - 1; ++u) {
      const float d = a.depth_m.at<float>(v, u);
      if (d <= 0) continue;
      bool edge = false;
      for (int dv = -1; dv <= 1 && !edge; ++dv)
        for (int du = -1; du <= 1 && !edge; ++du)
          edge = std::abs(a.depth_m.at<float>(v + dv, u + du) - d) > 0.02f * d;
      if (edge) continue;
      const Eigen::Vector3d pb = T_b_a * cam.unproject(Eigen::Vector2d(u, v), d);
      if (pb.z() <= 0.1) continue;
      const Eigen::Vector2d uv = cam.project(pb);
      if (!cam.inImage(uv, 1.0)) continue;
      const int x0 = static_cast<int>(std::floor(uv.x())), y0 = static_cast<int>(std::floor(uv.y()));
      bool visible = true;
      for (int dy = 0; dy <= 1 && visible; ++dy)
        for (int dx = 0; dx <= 1 && visible; ++dx)
          visible = std::abs(b.depth_m.at<float>(y0 + dy, x0 + dx) - pb.z()) < 0.02 * pb.z();
      if (!visible) continue;
      sum += std::abs(bilinear(gb, uv.x(), uv.y()) - ga.at<float>(v, u));
      ++n;
    }
  WarpStats s;
  s.count = n;
  s.mean_abs_error = n > 0 ? sum / n : 1e9;
  s.fraction = static_cast<double>(n) / (cam.width() * cam.height());
  return s;
}

SE3 perturb(const SE3& T, double dx_m, double rot_deg) {
  Eigen::Matrix<double, 6, 1> xi;
  xi << dx_m, 0, 0, 0, rot_deg * kPi / 180.0, 0;
  return SE3::exp(xi) * T;
}

// ---------------------------------------------------------------------------------------------- determinism

TEST(SynthScene, SameSeedSameImagesDifferentSeedDifferent) {
  const PinholeCamera cam = smallCamera();
  const Scene s1 = Scene::generate(7), s2 = Scene::generate(7), s3 = Scene::generate(8);
  const CameraMotion m1 = CameraMotion::create(s1, MotionKind::Handheld, 2.0, 7);
  const CameraMotion m2 = CameraMotion::create(s2, MotionKind::Handheld, 2.0, 7);
  const SE3 pose = m1.poseAt(0.5);
  EXPECT_EQ((pose.translation() - m2.poseAt(0.5).translation()).norm(), 0.0);
  const RenderOutput a = render(s1, cam, pose);
  const RenderOutput b = render(s2, cam, m2.poseAt(0.5));
  EXPECT_EQ(cv::norm(a.bgr, b.bgr, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0);
  const RenderOutput c = render(s3, cam, pose);
  EXPECT_GT(cv::norm(a.bgr, c.bgr, cv::NORM_L1) / (cam.width() * cam.height()), 5.0);
  EXPECT_NE(s1.roomHalfSize(), s3.roomHalfSize());
}

TEST(SynthScene, LayoutIsAClosedRoomWithFurniture) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Scene s = Scene::generate(seed);
    EXPECT_GE(s.boxes().size(), 4u);
    EXPECT_LE(s.boxes().size(), 8u);
    const Eigen::Vector3d lo = s.roomMin(), hi = s.roomMax();
    EXPECT_NEAR(hi.x() - lo.x(), 5.0, 0.45);
    EXPECT_NEAR(hi.y() - lo.y(), 4.0, 0.45);
    EXPECT_NEAR(hi.z(), 2.8, 0.25);
    for (const Box& b : s.boxes()) {
      EXPECT_NEAR(b.centre.z(), b.half_size.z(), 1e-12);  // standing on the floor
      // Every corner inside the room.
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d local((c & 1 ? 1 : -1) * b.half_size.x(), (c & 2 ? 1 : -1) * b.half_size.y(),
                                    (c & 4 ? 1 : -1) * b.half_size.z());
        const Eigen::Vector3d p = b.centre + Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()) * local;
        EXPECT_LE(std::abs(p.x()), hi.x() + 1e-9);
        EXPECT_LE(std::abs(p.y()), hi.y() + 1e-9);
      }
    }
  }
  EXPECT_THROW(Scene::generate(1, SceneOptions{1.5}), Error);
  EXPECT_THROW(Scene::generate(1, SceneOptions{-0.1}), Error);
}

// ---------------------------------------------------------------------------------------------- exactness

TEST(SynthRender, DepthIsTheExactZDepthOfTheSurfaceHit) {
  const Scene scene = Scene::generate(3);
  const PinholeCamera cam = smallCamera();
  const CameraMotion motion = CameraMotion::create(scene, MotionKind::Handheld, 3.0, 3);
  const SE3 T_w_c = motion.poseAt(1.0);
  RenderOptions ro;
  ro.surface_ids = true;
  const RenderOutput out = render(scene, cam, T_w_c, ro);
  cv::RNG rng(5);
  int checked = 0;
  for (int k = 0; k < 300; ++k) {
    const int u = k == 0 ? 159 : rng.uniform(0, cam.width()), v = k == 0 ? 119 : rng.uniform(0, cam.height());
    const double d = out.depth_m.at<float>(v, u);
    ASSERT_GT(d, 0.0);
    const Eigen::Vector3d p_w = T_w_c * cam.unproject(Eigen::Vector2d(u, v), d);
    // On a surface: distance to the nearest one is ~0 (float depth: ~1e-7 relative).
    EXPECT_LT(std::abs(scene.clearance(p_w)), 1e-5 * d) << "pixel " << u << "," << v;
    // And it is the hit of the ray through the pixel centre.
    Hit hit;
    const Eigen::Vector3d dir = T_w_c.rotationMatrix() * cam.unproject(Eigen::Vector2d(u, v), 1.0);
    ASSERT_TRUE(scene.intersect(T_w_c.translation(), dir, hit));
    EXPECT_NEAR(hit.t, d, 1e-6 * d);
    EXPECT_EQ(hit.surface_id, out.surface_id.at<int>(v, u));
    ++checked;
  }
  EXPECT_EQ(checked, 300);
}

TEST(SynthRender, WarpingWithGroundTruthIsPhotometricallyConsistent) {
  const Scene scene = Scene::generate(11);
  const PinholeCamera cam = smallCamera();
  const CameraMotion motion = CameraMotion::create(scene, MotionKind::Handheld, 4.0, 11);
  const SE3 Ta = motion.poseAt(0.5);
  const RenderOutput a = render(scene, cam, Ta);
  struct Case {
    double t_b;
    const char* what;
  };
  for (const Case& c : {Case{0.6, "small baseline"}, Case{2.0, "large baseline"}}) {
    const SE3 Tb = motion.poseAt(c.t_b);
    const RenderOutput b = render(scene, cam, Tb);
    const SE3 T_b_a = Tb.inverse() * Ta;
    const WarpStats exact = warpError(a, b, T_b_a, cam);
    const double baseline = T_b_a.translation().norm();
    const double angle_deg = T_b_a.so3().log().norm() * 180 / kPi;
    SCOPED_TRACE(std::string(c.what) + ": baseline " + std::to_string(baseline) + " m, " +
                 std::to_string(angle_deg) + " deg");
    EXPECT_GT(exact.fraction, 0.3);
    EXPECT_LT(exact.mean_abs_error, 2.0);
    // A wrong pose by 1 cm or 0.5 degrees must be clearly visible: the test can fail.
    const WarpStats shifted = warpError(a, b, perturb(T_b_a, 0.01, 0.0), cam);
    const WarpStats turned = warpError(a, b, perturb(T_b_a, 0.0, 0.5), cam);
    EXPECT_GT(shifted.mean_abs_error, 2.0 * exact.mean_abs_error + 1.0);
    EXPECT_GT(turned.mean_abs_error, 2.0 * exact.mean_abs_error + 1.0);
    std::printf("[ %s ] baseline %.3f m %.2f deg: exact %.3f, +1 cm %.3f, +0.5 deg %.3f grey levels (%.0f%% px)\n",
                c.what, baseline, angle_deg, exact.mean_abs_error, shifted.mean_abs_error, turned.mean_abs_error,
                100 * exact.fraction);
  }
}

TEST(SynthRender, SupersamplingKeepsDepthAtThePixelCentre) {
  const Scene scene = Scene::generate(4);
  const PinholeCamera cam = smallCamera();
  const SE3 pose = CameraMotion::create(scene, MotionKind::Orbit, 1.0, 4).poseAt(0.0);
  RenderOptions one, three;
  one.supersample = 1;
  three.supersample = 3;
  const RenderOutput a = render(scene, cam, pose, one), b = render(scene, cam, pose, three);
  EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth_m, renderDepth(scene, cam, pose), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.bgr, b.bgr, cv::NORM_L1), 0.0);  // anti-aliasing changes edges
  RenderOptions bad;
  bad.supersample = 0;
  EXPECT_THROW(render(scene, cam, pose, bad), Error);
}

// ---------------------------------------------------------------------------------------------- appearance

// Pixels whose 5x5 neighbourhood lies on one surface, grouped by surface, with their mean absolute gradient.
std::map<int, std::pair<int, double>> gradientBySurface(const RenderOutput& out) {
  const cv::Mat g = grey(out.bgr);
  std::map<int, std::pair<int, double>> stats;
  for (int v = 2; v < g.rows - 2; ++v)
    for (int u = 2; u < g.cols - 2; ++u) {
      const int id = out.surface_id.at<int>(v, u);
      bool same = true;
      for (int dv = -2; dv <= 2 && same; ++dv)
        for (int du = -2; du <= 2 && same; ++du) same = out.surface_id.at<int>(v + dv, u + du) == id;
      if (!same) continue;
      const double grad = std::abs(g.at<float>(v, u + 1) - g.at<float>(v, u - 1)) * 0.5 +
                          std::abs(g.at<float>(v + 1, u) - g.at<float>(v - 1, u)) * 0.5;
      auto& s = stats[id];
      s.first += 1;
      s.second += grad;
    }
  for (auto& [id, s] : stats) s.second /= std::max(1, s.first);
  return stats;
}

TEST(SynthRender, TexturedSurfacesHaveGradientPlainOnesNone) {
  const PinholeCamera cam = smallCamera();
  RenderOptions ro;
  ro.surface_ids = true;
  for (double fraction : {1.0, 0.0}) {
    SceneOptions so;
    so.textured_fraction = fraction;
    const Scene scene = Scene::generate(21, so);
    for (int id = 0; id < scene.numSurfaces(); ++id) EXPECT_EQ(scene.material(id).textured, fraction == 1.0);
    const CameraMotion motion = CameraMotion::create(scene, MotionKind::Rotation, 10.0, 21);
    double textured_sum = 0;
    int textured_n = 0, surfaces_seen = 0;
    for (double t : {0.0, 3.0, 6.0}) {
      const RenderOutput out = render(scene, cam, motion.poseAt(t), ro);
      for (const auto& [id, s] : gradientBySurface(out)) {
        if (s.first < 400) continue;
        ++surfaces_seen;
        if (fraction == 0.0) {
          EXPECT_EQ(s.second, 0.0) << scene.surfaceName(id) << " is plain yet has gradient";
        } else {
          EXPECT_GT(s.second, 1.0) << scene.surfaceName(id);
          textured_sum += s.second * s.first;
          textured_n += s.first;
        }
      }
    }
    EXPECT_GE(surfaces_seen, 3);
    if (fraction == 1.0) {
      EXPECT_GT(textured_sum / textured_n, 3.0);
      std::printf("[ textured ] mean |gradient| %.2f grey levels / px over %d px\n", textured_sum / textured_n,
                  textured_n);
    }
  }
}

TEST(SynthTexture, PatternsAreContinuousAndInRange) {
  Material m;
  m.textured = true;
  m.base_rgb = {0.8f, 0.7f, 0.6f};
  m.second_rgb = {0.2f, 0.3f, 0.1f};
  for (int k = 0; k < 4; ++k) {
    m.pattern = static_cast<PatternKind>(k);
    m.seed = 100 + k;
    double max_step = 0;
    for (int i = 0; i < 20000; ++i) {
      const double s = -3.0 + i * 3e-4, t = 0.37 + 0.5 * s;
      const Eigen::Vector3f c0 = evaluateTexture(m, s, t), c1 = evaluateTexture(m, s + 1e-5, t);
      EXPECT_TRUE((c0.array() >= 0).all() && (c0.array() <= 1).all());
      max_step = std::max(max_step, static_cast<double>((c1 - c0).cwiseAbs().maxCoeff()));
    }
    // Edges are ramps of width 2 * kEdgeHalfWidthM: a 10 um step changes the colour by at most ~1e-5 / 8e-3.
    EXPECT_LT(max_step, 0.01) << "pattern " << k;
  }
}

// ---------------------------------------------------------------------------------------------- trajectories

TEST(SynthTrajectory, EveryKindIsSmoothInsideTheRoomAndLooksIntoIt) {
  for (uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    const Scene scene = Scene::generate(seed);
    for (MotionKind kind : {MotionKind::Handheld, MotionKind::Orbit, MotionKind::Rotation, MotionKind::Mixed}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " " + toString(kind));
      const auto traj = generateTrajectory(scene, kind, 450, 30.0, seed);
      ASSERT_EQ(traj.size(), 450u);
      double max_step_m = 0, max_step_deg = 0, max_accel = 0, min_clear = 1e9, min_view = 1e9;
      for (size_t i = 0; i < traj.size(); ++i) {
        const SE3& T = traj[i].T_w_c;
        min_clear = std::min(min_clear, scene.clearance(T.translation()));
        EXPECT_TRUE(scene.insideRoom(T.translation()));
        Hit hit;
        ASSERT_TRUE(scene.intersectGeometry(T.translation(), T.rotationMatrix().col(2), hit));
        min_view = std::min(min_view, hit.t);
        if (i == 0) continue;
        EXPECT_NEAR(traj[i].timestamp_s - traj[i - 1].timestamp_s, 1.0 / 30, 1e-9);
        const SE3 d = traj[i - 1].T_w_c.inverse() * T;
        max_step_m = std::max(max_step_m, d.translation().norm());
        max_step_deg = std::max(max_step_deg, d.so3().log().norm() * 180 / kPi);
        if (i >= 2) {
          const Eigen::Vector3d acc = traj[i].T_w_c.translation() - 2 * traj[i - 1].T_w_c.translation() +
                                      traj[i - 2].T_w_c.translation();
          max_accel = std::max(max_accel, acc.norm() * 30 * 30);
        }
      }
      EXPECT_GE(min_clear, 0.4);
      EXPECT_GT(min_view, 0.5);                 // never staring into a surface at arm's length
      EXPECT_LT(max_step_m, 0.5 / 30);          // < 0.5 m/s
      EXPECT_LT(max_step_deg, 30.0 / 30);       // < 30 deg/s
      EXPECT_LT(max_accel, 2.0);                // m/s^2 (hand shake included)
      if (kind == MotionKind::Rotation) {
        for (const auto& p : traj) EXPECT_EQ(p.T_w_c.translation(), traj[0].T_w_c.translation());
        EXPECT_GT(max_step_deg, 0.05);
      } else {
        EXPECT_GT(max_step_m, 0.05 / 30);  // it does move
      }
    }
  }
}

TEST(SynthTrajectory, MixedHasStillAndMovingPartsAndOrbitCircles) {
  const Scene scene = Scene::generate(9);
  const auto mixed = generateTrajectory(scene, MotionKind::Mixed, 450, 30.0, 9);
  int still = 0, moving = 0;
  for (size_t i = 1; i < mixed.size(); ++i) {
    const double step = (mixed[i].T_w_c.translation() - mixed[i - 1].T_w_c.translation()).norm();
    if (step == 0.0) ++still;
    if (step > 0.005) ++moving;
  }
  EXPECT_GT(still, 30);   // a pure-rotation stretch
  EXPECT_GT(moving, 100);
  const auto orbit = generateTrajectory(scene, MotionKind::Orbit, 300, 30.0, 9);
  const Box& centre = scene.boxes()[static_cast<size_t>(scene.centrePieceIndex())];
  double rmin = 1e9, rmax = 0;
  for (const auto& p : orbit) {
    const double r = (p.T_w_c.translation() - centre.centre).head<2>().norm();
    rmin = std::min(rmin, r);
    rmax = std::max(rmax, r);
  }
  EXPECT_LT(rmax - rmin, 1e-6);
}

TEST(SynthTrajectory, PathLengthOptionAndBadInput) {
  const Scene scene = Scene::generate(6);
  MotionOptions mo;
  mo.path_length_m = 3.0;
  const auto traj = generateTrajectory(scene, MotionKind::Handheld, 300, 30.0, 6, mo);
  double length = 0;
  for (size_t i = 1; i < traj.size(); ++i)
    length += (traj[i].T_w_c.translation() - traj[i - 1].T_w_c.translation()).norm();
  EXPECT_NEAR(length, 3.0, 0.25);
  EXPECT_NEAR(traj.front().timestamp_s, 1000.0, 1e-12);
  EXPECT_THROW(generateTrajectory(scene, MotionKind::Handheld, 0, 30.0, 1), Error);
  EXPECT_THROW(generateTrajectory(scene, MotionKind::Handheld, 10, 0.0, 1), Error);
  EXPECT_EQ(parseMotionKind("Orbit"), MotionKind::Orbit);
  try {
    parseMotionKind("spin");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("spin"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------------- sequences

std::vector<std::string> readLines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

TEST(SynthSequence, WritesATumRgbdFolderThatReloads) {
  cnnslam::test::TempDir tmp("synth_seq");
  SynthOptions o;
  o.seed = 5;
  o.num_frames = 4;
  o.width = 160;
  o.height = 120;
  o.motion = MotionKind::Handheld;
  const fs::path dir = tmp / "seq";  // created: its parent exists
  const SequenceSummary summary = writeSequence(dir, o);
  EXPECT_EQ(summary.num_frames, 4);

  const auto gt = cnnslam::io::readTrajectoryTum(dir / "groundtruth.txt");
  ASSERT_EQ(gt.size(), 4u);
  const Scene scene = synthScene(o);
  const CameraMotion motion = synthMotion(scene, o);
  const auto expected = sampleTrajectory(motion, o.num_frames, o.fps, o.t0_s);
  for (size_t i = 0; i < gt.size(); ++i) {
    EXPECT_NEAR(gt[i].timestamp_s, expected[i].timestamp_s, 1e-6);
    EXPECT_LT((gt[i].T_w_c.translation() - expected[i].T_w_c.translation()).norm(), 1e-8);
  }

  const auto rgb = readLines(dir / "rgb.txt");
  ASSERT_EQ(rgb.size(), 3u + 4u);
  EXPECT_EQ(rgb[2], "# timestamp filename");
  EXPECT_EQ(rgb[3], "1000.000000 rgb/1000.000000.png");
  EXPECT_EQ(readLines(dir / "depth.txt").size(), 7u);
  EXPECT_EQ(readLines(dir / "depth.txt")[4], "1000.033333 depth/1000.033333.png");

  const PinholeCamera cam = cnnslam::camera::loadCameraYaml(dir / "camera.yaml");
  EXPECT_EQ(cam.width(), 160);
  EXPECT_DOUBLE_EQ(cam.fx(), 525.0 * 160 / 640);
  EXPECT_DOUBLE_EQ(cam.cx(), 79.5);

  std::ifstream js(dir / "synth.json");
  const auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j["seed"].get<uint64_t>(), 5u);
  EXPECT_EQ(j["motion"], "handheld");

  for (int i = 0; i < 4; ++i) {
    const std::string name = rgb[3 + static_cast<size_t>(i)].substr(0, 11);
    const FrameImages f = renderFrame(scene, motion, o, i);
    const cv::Mat png = cv::imread((dir / "rgb" / (name + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(png.type(), CV_8UC3);
    EXPECT_EQ(cv::norm(png, f.bgr, cv::NORM_INF), 0.0);
    const cv::Mat exact = cv::imread((dir / "depth_exact" / (name + ".tiff")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(exact.type(), CV_32FC1);
    EXPECT_EQ(std::memcmp(exact.data, f.depth_m.data, exact.total() * sizeof(float)), 0);  // bit-exact
    const cv::Mat d16 = cv::imread((dir / "depth" / (name + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(d16.type(), CV_16UC1);
    cv::Mat d16m;
    d16.convertTo(d16m, CV_32F, 1.0 / 5000.0);
    EXPECT_LT(cv::norm(d16m, exact, cv::NORM_INF), 0.0002);
  }
}

TEST(SynthSequence, OpensAsATumRgbdDataset) {
  cnnslam::test::TempDir tmp("synth_open");
  SynthOptions o;
  o.seed = 2;
  o.num_frames = 3;
  o.width = 96;
  o.height = 72;
  o.motion = MotionKind::Orbit;
  writeSequence(tmp / "seq", o);
  const auto ds = cnnslam::io::openDataset(tmp / "seq");
  ASSERT_EQ(ds->size(), 3u);
  EXPECT_TRUE(ds->hasDepth());
  EXPECT_TRUE(ds->hasGroundTruth());
  EXPECT_EQ(ds->camera().width(), 96);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), synthCamera(o).fx());
  const Scene scene = synthScene(o);
  const CameraMotion motion = synthMotion(scene, o);
  const cnnslam::data::Frame f = ds->frame(2);
  const FrameImages expected = renderFrame(scene, motion, o, 2);
  EXPECT_EQ(cv::norm(f.image_bgr, expected.bgr, cv::NORM_INF), 0.0);
  ASSERT_EQ(f.depth_m.type(), CV_32FC1);
  EXPECT_LT(cv::norm(f.depth_m, expected.depth_m, cv::NORM_INF), 0.00011);
  ASSERT_TRUE(f.T_w_c_gt.has_value());
  EXPECT_LT((f.T_w_c_gt->translation() - motion.poseAt(2 / o.fps).translation()).norm(), 1e-8);
}

TEST(SynthSequence, NoiseExposureAndBlurLeaveDepthAlone) {
  SynthOptions o;
  o.seed = 12;
  o.num_frames = 30;
  o.width = 160;
  o.height = 120;
  const Scene scene = synthScene(o);
  const CameraMotion motion = synthMotion(scene, o);
  const FrameImages clean = renderFrame(scene, motion, o, 10);

  SynthOptions noisy = o;
  noisy.noise_sigma = 4.0;
  const FrameImages n1 = renderFrame(scene, motion, noisy, 10), n2 = renderFrame(scene, motion, noisy, 10);
  EXPECT_EQ(cv::norm(n1.bgr, n2.bgr, cv::NORM_INF), 0.0);  // deterministic
  cv::Mat diff;
  cv::subtract(n1.bgr, clean.bgr, diff, cv::noArray(), CV_32F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(diff.reshape(1), mean, stddev);
  EXPECT_NEAR(stddev[0], 4.0, 0.4);
  EXPECT_NEAR(mean[0], 0.0, 0.3);
  EXPECT_EQ(cv::norm(n1.depth_m, clean.depth_m, cv::NORM_INF), 0.0);

  SynthOptions exposed = o;
  exposed.exposure_change = 0.3;
  bool changed = false;
  for (int i : {0, 10, 20}) {
    const Exposure e = exposureAt(exposed, i);
    EXPECT_NEAR(e.gain, 1.0, 0.3 + 1e-12);
    const FrameImages c = renderFrame(scene, motion, o, i), x = renderFrame(scene, motion, exposed, i);
    cv::Mat expect;
    c.bgr.convertTo(expect, CV_8UC3, e.gain, e.offset);
    EXPECT_LE(cv::norm(expect, x.bgr, cv::NORM_INF), 1.0);  // one grey level of double rounding
    changed = changed || std::abs(e.gain - 1.0) > 0.02;
  }
  EXPECT_TRUE(changed);
  EXPECT_EQ(exposureAt(o, 5).gain, 1.0);

  SynthOptions blurred = o;
  blurred.motion_blur = 4;
  blurred.shutter_fraction = 1.0;
  const FrameImages b = renderFrame(scene, motion, blurred, 10);
  EXPECT_EQ(cv::norm(b.depth_m, clean.depth_m, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(b.bgr, clean.bgr, cv::NORM_L1), 0.0);
}

TEST(SynthSequence, BadInputNamesTheProblem) {
  cnnslam::test::TempDir tmp("synth_bad");
  SynthOptions o;
  o.num_frames = 2;
  o.width = 32;
  o.height = 24;
  const fs::path missing = tmp / "no_such_parent" / "seq";
  try {
    writeSequence(missing, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(missing.parent_path()));
  std::ofstream(tmp / "a_file") << "x";
  EXPECT_THROW(writeSequence(tmp / "a_file", o), Error);
  SynthOptions bad = o;
  bad.textured_fraction = 2;
  EXPECT_THROW(writeSequence(tmp / "x", bad), Error);
  bad = o;
  bad.num_frames = 0;
  EXPECT_THROW(validate(bad), Error);
  bad = o;
  bad.exposure_change = 1.0;
  EXPECT_THROW(validate(bad), Error);
}

TEST(SynthCli, WritesASequenceAndRejectsBadInput) {
  auto cli = [](const std::string& args) { return cnnslam::test::runCli(args); };
  cnnslam::test::TempDir tmp("synth_cli");
  const fs::path out = tmp / "cli_seq";
  auto r = cli("synth --out " + out.string() + " --frames 3 --width 64 --height 48 --motion orbit --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(out.string()), std::string::npos) << r.output;
  EXPECT_EQ(cnnslam::io::readTrajectoryTum(out / "groundtruth.txt").size(), 3u);
  r = cli("synth --out " + (tmp / "nope" / "x").string() + " --frames 2");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("nope"), std::string::npos) << r.output;
  r = cli("synth --out " + out.string() + " --motion spin");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("spin"), std::string::npos) << r.output;
}

}  // namespace
