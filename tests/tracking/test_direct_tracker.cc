// The direct tracker on rendered pairs with exact ground truth (synth module).
#include <gtest/gtest.h>

#include <random>

#include <opencv2/imgproc.hpp>

#include <spdlog/spdlog.h>

#include "cnnslam/synth/renderer.h"
#include "cnnslam/synth/scene.h"
#include "cnnslam/synth/trajectory_gen.h"
#include "cnnslam/tracking/direct_tracker.h"
#include "cnnslam/tracking/keyframe_policy.h"

using namespace cnnslam;
using geometry::SE3;

namespace {
const camera::PinholeCamera kCam(320, 240, 262.5, 262.5, 159.5, 119.5);

struct View {
  cv::Mat gray;
  cv::Mat depth_m;
  SE3 T_w_c;
};

View renderView(const synth::Scene& scene, const SE3& T_w_c) {
  const synth::RenderOutput out = synth::render(scene, kCam, T_w_c);
  View v;
  cv::cvtColor(out.bgr, v.gray, cv::COLOR_BGR2GRAY);
  v.depth_m = out.depth_m;
  v.T_w_c = T_w_c;
  return v;
}

class TrackerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new synth::Scene(synth::Scene::generate(7));
    motion_ = new synth::CameraMotion(synth::CameraMotion::create(*scene_, synth::MotionKind::Handheld, 10.0, 7));
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete motion_;
  }
  void SetUp() override {
    ref_view_ = renderView(*scene_, motion_->poseAt(2.0));
    ref_pyr_ = std::make_unique<image::Pyramid>(320, 240, 4);
    ref_pyr_->build(ref_view_.gray);
    reference_.build(*ref_pyr_, kCam, ref_view_.depth_m, cv::Mat());
    cur_pyr_ = std::make_unique<image::Pyramid>(320, 240, 4);
  }
  // Tracks the view at `T_w_c` from `init` (T_cur_ref guess); returns the result and the true T_cur_ref.
  tracking::TrackingResult trackTo(const View& cur, const SE3& init, SE3* truth = nullptr) {
    cur_pyr_->build(cur.gray);
    if (truth) *truth = cur.T_w_c.inverse() * ref_view_.T_w_c;
    return tracker_.track(reference_, *cur_pyr_, init);
  }
  static double transErr(const SE3& a, const SE3& b) { return (a.inverse() * b).translation().norm(); }
  static double rotErrDeg(const SE3& a, const SE3& b) { return (a.inverse() * b).so3().log().norm() * 180 / M_PI; }

  static synth::Scene* scene_;
  static synth::CameraMotion* motion_;
  View ref_view_;
  std::unique_ptr<image::Pyramid> ref_pyr_, cur_pyr_;
  tracking::ReferenceFrame reference_;
  tracking::DirectTracker tracker_;
};
synth::Scene* TrackerTest::scene_ = nullptr;
synth::CameraMotion* TrackerTest::motion_ = nullptr;
}  // namespace

TEST_F(TrackerTest, SelectsSpreadHighGradientPoints) {
  EXPECT_GT(reference_.level(0).size(), 1000u);
  EXPECT_LE(reference_.level(0).size(), 3100u);
  for (int l = 1; l < reference_.numLevels(); ++l) EXPECT_GT(reference_.level(l).size(), 100u) << "level " << l;
  // Spread: every quadrant of the image has points.
  int quadrant[4] = {0, 0, 0, 0};
  for (const auto& uv : reference_.level(0).uv) ++quadrant[(uv.x() > 160) + 2 * (uv.y() > 120)];
  for (int q : quadrant) EXPECT_GT(q, 50);
  EXPECT_GT(reference_.meanDepth(), 0.3);
}

TEST(WarpResidual, JacobianMatchesNumericDerivative) {
  // A smooth image, so central-difference gradients are the true derivative and the comparison is exact
  // to first order (on rendered edges bilinear interpolation makes the local slope piecewise constant).
  cv::Mat img(240, 320, CV_32F);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      img.at<float>(y, x) = 128 + 60 * std::sin(x / 25.0f) * std::cos(y / 30.0f) + 30 * std::sin((x + y) / 40.0f);
  image::Pyramid pyr(320, 240, 3);
  pyr.build(img);
  const SE3 T(geometry::SO3::exp(Eigen::Vector3d(0.02, -0.03, 0.01)), Eigen::Vector3d(0.05, -0.02, 0.03));
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> ux(40, 280), uy(40, 200), uz(1.0f, 4.0f), ui(20, 230);
  for (int lvl : {0, 1}) {
    const auto K = tracking::levelIntrinsics(kCam, lvl);
    const auto& L = pyr.level(lvl);
    int checked = 0;
    std::vector<std::pair<Eigen::Matrix<double, 9, 1>, Eigen::Matrix<double, 9, 1>>> pairs;
    for (int trial = 0; trial < 60; ++trial) {
      const float z = uz(rng);
      const Eigen::Vector3f p((ux(rng) / (1 << lvl) - K.cx) / K.fx * z, (uy(rng) / (1 << lvl) - K.cy) / K.fy * z, z);
      const float i_ref = ui(rng), gain = 1.1f, b = 3.0f;
      tracking::WarpResidual w0;
      if (!tracking::warpResidual(p, i_ref, L, K, T.rotationMatrix().cast<float>(), T.translation().cast<float>(),
                                  gain, b, w0))
        continue;
      Eigen::Matrix<double, 9, 1> numeric, analytic;
      analytic << w0.J.cast<double>(), w0.dr_drho;
      bool ok = true;
      for (int d = 0; d < 9; ++d) {
        // Steps of one to two pixels of image motion: the numeric slope then spans several bilinear cells.
        const double h = d < 3 ? 1e-2 : d < 6 ? 5e-3 : d < 8 ? 1e-3 : 5e-3;
        auto eval = [&](double s) {
          Eigen::Matrix<double, 6, 1> xi = Eigen::Matrix<double, 6, 1>::Zero();
          float g = gain, bb = b;
          Eigen::Vector3f pp = p;
          if (d < 6) xi(d) = s;
          else if (d == 6) g = gain * std::exp(static_cast<float>(s));
          else if (d == 7) bb = b + static_cast<float>(s);
          else pp = p / (1.0f + static_cast<float>(s) * p.z());  // inverse depth 1/z + s, same ray
          const SE3 Tp = SE3::exp(xi) * T;
          tracking::WarpResidual w;
          ok = ok && tracking::warpResidual(pp, i_ref, L, K, Tp.rotationMatrix().cast<float>(),
                                            Tp.translation().cast<float>(), g, bb, w);
          return static_cast<double>(w.r);
        };
        numeric(d) = (eval(h) - eval(-h)) / (2 * h);
      }
      if (!ok) continue;
      pairs.emplace_back(analytic, numeric);
      ++checked;
    }
    EXPECT_GT(checked, 40);
    // Bilinearly interpolated central differences are not exactly the slope of the bilinear surface, so a
    // few percent of the typical magnitude remain; a wrong sign, axis or factor gives errors of order 100%.
    std::vector<double> pose_norms, rho_norms;
    for (const auto& [an, nu] : pairs) {
      pose_norms.push_back(nu.head<6>().norm());
      rho_norms.push_back(std::abs(nu(8)));
    }
    std::sort(pose_norms.begin(), pose_norms.end());
    std::sort(rho_norms.begin(), rho_norms.end());
    const double pose_scale = pose_norms[pose_norms.size() / 2], rho_scale = rho_norms[rho_norms.size() / 2];
    for (const auto& [an, nu] : pairs) {
      EXPECT_LT((an - nu).head<6>().norm(), 0.08 * std::max(nu.head<6>().norm(), pose_scale))
          << "level " << lvl << "\nanalytic " << an.transpose() << "\nnumeric  " << nu.transpose();
      EXPECT_NEAR(an(6), nu(6), 1e-2 * std::abs(nu(6)));
      EXPECT_NEAR(an(7), nu(7), 1e-2);
      EXPECT_NEAR(an(8), nu(8), 0.08 * std::max(std::abs(nu(8)), rho_scale));
    }
  }
}

TEST_F(TrackerTest, RecoversKnownMotionFromIdentity) {
  SE3 truth;
  const View cur = renderView(*scene_, motion_->poseAt(2.1));
  const auto r = trackTo(cur, SE3(), &truth);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_GT(truth.translation().norm(), 0.01) << "the test needs real motion";
  EXPECT_LT(transErr(r.T_cur_ref, truth), 0.002);
  EXPECT_LT(rotErrDeg(r.T_cur_ref, truth), 0.1);
  EXPECT_GT(r.usable_share, 0.8f);
  EXPECT_LT(r.residual_rms, 5.0f);
  EXPECT_GT(r.iterations[3], 0);
}

TEST_F(TrackerTest, ConvergesFromAPerturbedStart) {
  SE3 truth;
  const View cur = renderView(*scene_, motion_->poseAt(2.05));
  cur_pyr_->build(cur.gray);
  truth = cur.T_w_c.inverse() * ref_view_.T_w_c;
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.03, -0.02, 0.02, 0.02, -0.025, 0.015;  // 4 cm and about 2 degrees off
  const auto r = tracker_.track(reference_, *cur_pyr_, SE3::exp(xi) * truth);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_LT(transErr(r.T_cur_ref, truth), 0.002);
  EXPECT_LT(rotErrDeg(r.T_cur_ref, truth), 0.1);
}

TEST_F(TrackerTest, PoseInformationIsLessWhereTheDepthIsLessSureOrThePoseIsOff) {
  using Matrix6 = Eigen::Matrix<double, 6, 6>;
  // A key-frame's baseline (0.4 s of motion): the depth's error moves the warped points.
  const View far = renderView(*scene_, motion_->poseAt(2.4));
  SE3 truth;
  const auto r = trackTo(far, SE3(), &truth);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_GT(truth.translation().norm(), 0.04) << "the test needs a key-frame's baseline";
  const Matrix6 I1 = tracker_.poseInformation(reference_, *cur_pyr_, r, 0.01);
  ASSERT_EQ((Eigen::LLT<Matrix6>(I1).info()), Eigen::Success);
  // A depth 20% off (shared over image regions) leaves the pose less sure than one 1% off.
  const Matrix6 I20 = tracker_.poseInformation(reference_, *cur_pyr_, r, 0.2);
  ASSERT_EQ((Eigen::LLT<Matrix6>(I20).info()), Eigen::Success);
  EXPECT_GT(I20.inverse().trace(), 2 * I1.inverse().trace());

  // Frame to frame (a small motion) the depth hardly matters; a pose a little off the images' optimum
  // (sub-pixel: the Gauss-Newton step's reach) gets most of the offset into its covariance, where at the
  // optimum the same offset is many standard deviations away.
  const View near = renderView(*scene_, motion_->poseAt(2.1));
  const auto r0 = trackTo(near, SE3());
  ASSERT_TRUE(r0.ok) << r0.failure;
  const Matrix6 I0 = tracker_.poseInformation(reference_, *cur_pyr_, r0, 0.01);
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.0015, -0.001, 0.001, 0.001, -0.001, 0.0005;  // about 0.4 px
  tracking::TrackingResult off = r0;
  off.T_cur_ref = SE3::exp(xi) * r0.T_cur_ref;
  const Matrix6 I_off = tracker_.poseInformation(reference_, *cur_pyr_, off, 0.01);
  EXPECT_GT(xi.dot(I0 * xi), 100.0);
  EXPECT_LT(xi.dot(I_off * xi), 0.1 * xi.dot(I0 * xi));
  // Nothing to go on (a black frame): no information, and nothing undefined.
  cv::Mat black(240, 320, CV_8UC1, cv::Scalar(0));
  image::Pyramid dark(320, 240, 4);
  dark.build(black);
  const Matrix6 I_dark = tracker_.poseInformation(reference_, dark, r0);
  EXPECT_TRUE(I_dark.allFinite());
  EXPECT_LT(I_dark.norm(), 1e-6 * I0.norm());
}

TEST_F(TrackerTest, PureRotation) {
  const SE3 T_w_ref = ref_view_.T_w_c;
  // Pan by 2.5 degrees about the camera's vertical axis, no translation, from the identity (the basin of
  // convergence from a zero-motion guess is about 3 degrees here: 75 degrees per second at 30 Hz).
  {
    const SE3 rot(geometry::SO3::exp(Eigen::Vector3d(0.01, 2.5 * M_PI / 180, 0.0)), Eigen::Vector3d::Zero());
    const View cur = renderView(*scene_, T_w_ref * rot);
    SE3 truth;
    const auto r = trackTo(cur, SE3(), &truth);
    ASSERT_TRUE(r.ok) << r.failure;
    EXPECT_LT(transErr(r.T_cur_ref, truth), 0.003);
    EXPECT_LT(rotErrDeg(r.T_cur_ref, truth), 0.1);
  }
  // 12 degrees away from the key-frame, from a guess 1 degree off (what the constant-velocity model gives).
  {
    const SE3 rot(geometry::SO3::exp(Eigen::Vector3d(0.02, 12.0 * M_PI / 180, 0.01)), Eigen::Vector3d::Zero());
    const View cur = renderView(*scene_, T_w_ref * rot);
    SE3 truth;
    cur_pyr_->build(cur.gray);
    truth = cur.T_w_c.inverse() * T_w_ref;
    const SE3 guess = SE3(geometry::SO3::exp(Eigen::Vector3d(0, 1.0 * M_PI / 180, 0)), Eigen::Vector3d::Zero()) * truth;
    const auto r = tracker_.track(reference_, *cur_pyr_, guess);
    ASSERT_TRUE(r.ok) << r.failure;
    EXPECT_LT(transErr(r.T_cur_ref, truth), 0.005);
    EXPECT_LT(rotErrDeg(r.T_cur_ref, truth), 0.1);
  }
}

TEST_F(TrackerTest, AffineBrightnessChange) {
  View cur = renderView(*scene_, motion_->poseAt(2.1));
  // The rendered views alone already fit a small gain/offset (anti-aliased texture seen at another
  // distance is not exactly the same), so the change is measured against that baseline.
  const auto base = trackTo(cur, SE3());
  ASSERT_TRUE(base.ok) << base.failure;
  cur.gray.convertTo(cur.gray, CV_8U, 0.7, 12.0);  // darker, with an offset
  SE3 truth;
  const auto r = trackTo(cur, SE3(), &truth);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_LT(transErr(r.T_cur_ref, truth), 0.003);
  EXPECT_NEAR(r.brightness_a - base.brightness_a, std::log(0.7), 0.03);
  // Without the brightness model the same pair is tracked worse (or lost).
  tracking::TrackerSettings s;
  s.estimate_brightness = false;
  tracking::DirectTracker plain(s);
  const auto r2 = plain.track(reference_, *cur_pyr_, SE3());
  EXPECT_TRUE(!r2.ok || transErr(r2.T_cur_ref, truth) > transErr(r.T_cur_ref, truth));
}

TEST_F(TrackerTest, BadFramesFailCleanly) {
  // All black: nothing to align.
  View black{cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), cv::Mat(), SE3()};
  const auto r = trackTo(black, SE3());
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.T_cur_ref.translation().allFinite());
  // A view of somewhere else entirely converges to something, but with a residual far above that of the
  // sequence's good frames.
  const auto good = trackTo(renderView(*scene_, motion_->poseAt(2.1)), SE3());
  ASSERT_TRUE(good.ok);
  const View far = renderView(*scene_, motion_->poseAt(8.0) * SE3(geometry::SO3::exp(Eigen::Vector3d(0, M_PI, 0)),
                                                                 Eigen::Vector3d::Zero()));
  cur_pyr_->build(far.gray);
  const auto wrong = tracker_.track(reference_, *cur_pyr_, SE3(), 0, 0, good.residual_rms);
  EXPECT_FALSE(wrong.ok);
  EXPECT_GT(wrong.residual_rms, 2.5f * good.residual_rms);
  // Another frame size.
  image::Pyramid small(160, 120, 4);
  small.build(cv::Mat(120, 160, CV_8UC1, cv::Scalar(50)));
  const auto r3 = tracker_.track(reference_, small, SE3());
  EXPECT_FALSE(r3.ok);
  EXPECT_STREQ(r3.failure, "frame size differs from the key-frame");
  // No valid depth at all: the reference has no points and tracking reports failure.
  tracking::ReferenceFrame empty;
  empty.build(*ref_pyr_, kCam, cv::Mat(240, 320, CV_32F, cv::Scalar(std::nanf(""))), cv::Mat());
  EXPECT_EQ(empty.totalPoints(), 0u);
  EXPECT_FALSE(tracker_.track(empty, *ref_pyr_, SE3()).ok);
}

TEST(KeyframePolicy, DistanceRotationOverlap) {
  tracking::KeyframePolicy p;
  EXPECT_EQ(p.reason(SE3(), 2.0, 1.0), nullptr);
  EXPECT_STREQ(p.reason(SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.4, 0, 0)), 2.0, 1.0), "translation");
  EXPECT_EQ(p.reason(SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.15, 0, 0)), 2.0, 1.0), nullptr);
  EXPECT_STREQ(p.reason(SE3(geometry::SO3::exp(Eigen::Vector3d(0, 0.3, 0)), Eigen::Vector3d::Zero()), 2.0, 1.0),
               "rotation");
  EXPECT_STREQ(p.reason(SE3(), 2.0, 0.3), "overlap");
}

// The rotation-only pre-alignment: the translation and brightness it was given stay as they are, and at
// the coarsest level it finds a 3-degree turn about the camera's y axis where a full 6-DoF step, trading
// rotation for translation, is still a degree off (measured: 0.07 against 0.96 degrees).
TEST_F(TrackerTest, RotationOnlyAlignmentKeepsTheTranslationAndFindsTheTurn) {
  const SE3 turn(geometry::SO3::exp(Eigen::Vector3d(0, 3.0 * M_PI / 180, 0)), Eigen::Vector3d::Zero());
  const View cur = renderView(*scene_, ref_view_.T_w_c * turn);
  cur_pyr_->build(cur.gray);
  const SE3 truth = cur.T_w_c.inverse() * ref_view_.T_w_c;
  const SE3 init;  // identity
  const int coarsest = reference_.numLevels() - 1;
  const tracking::TrackingResult r = tracker_.track(reference_, *cur_pyr_, init, 0.01f, 2.0f, 0, coarsest, true);
  EXPECT_EQ(r.T_cur_ref.translation(), init.translation()) << "rotation only: the translation is not estimated";
  EXPECT_EQ(r.brightness_a, 0.01f);
  EXPECT_EQ(r.brightness_b, 2.0f);
  const tracking::TrackingResult six = tracker_.track(reference_, *cur_pyr_, init, 0, 0, 0, coarsest, false);
  EXPECT_LT(rotErrDeg(r.T_cur_ref, truth), 0.3);
  EXPECT_LT(rotErrDeg(r.T_cur_ref, truth), 0.5 * rotErrDeg(six.T_cur_ref, truth));
  // And from there the full tracker converges to the truth.
  const tracking::TrackingResult full = tracker_.track(reference_, *cur_pyr_, r.T_cur_ref);
  EXPECT_TRUE(full.ok) << full.failure;
  EXPECT_LT(rotErrDeg(full.T_cur_ref, truth), 0.1);
  EXPECT_LT(transErr(full.T_cur_ref, truth), 0.003);
}

TEST(DepthResidual, JacobianMatchesNumericDerivative) {
  // A smooth depth surface, so central differences are the true slope to first order.
  cv::Mat depth(240, 320, CV_32F);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      depth.at<float>(y, x) = 2.0f + 0.4f * std::sin(x / 35.0f) * std::cos(y / 45.0f) + 0.002f * x;
  image::Pyramid pyr(320, 240, 3);
  pyr.build(cv::Mat(240, 320, CV_8UC1, cv::Scalar(100)));
  pyr.buildDepth(depth);
  const SE3 T(geometry::SO3::exp(Eigen::Vector3d(0.02, -0.03, 0.01)), Eigen::Vector3d(0.05, -0.02, 0.03));
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(40, 280), uy(40, 200), uz(1.0f, 4.0f);
  for (int lvl : {0, 1}) {
    const auto K = tracking::levelIntrinsics(kCam, lvl);
    const auto& L = pyr.level(lvl);
    int checked = 0;
    for (int trial = 0; trial < 60; ++trial) {
      const float z = uz(rng);
      const Eigen::Vector3f p((ux(rng) / (1 << lvl) - K.cx) / K.fx * z, (uy(rng) / (1 << lvl) - K.cy) / K.fy * z, z);
      tracking::DepthResidual d0;
      if (!tracking::depthResidual(p, L, K, T.rotationMatrix().cast<float>(), T.translation().cast<float>(), d0))
        continue;
      Eigen::Matrix<double, 6, 1> numeric;
      bool ok = true;
      for (int d = 0; d < 6; ++d) {
        const double h = d < 3 ? 1e-2 : 5e-3;
        auto eval = [&](double s) {
          Eigen::Matrix<double, 6, 1> xi = Eigen::Matrix<double, 6, 1>::Zero();
          xi(d) = s;
          const SE3 Tp = SE3::exp(xi) * T;
          tracking::DepthResidual dr;
          ok = ok && tracking::depthResidual(p, L, K, Tp.rotationMatrix().cast<float>(),
                                             Tp.translation().cast<float>(), dr);
          return static_cast<double>(dr.r);
        };
        numeric(d) = (eval(h) - eval(-h)) / (2 * h);
      }
      if (!ok) continue;
      ++checked;
      // The z-translation entry is about -1 whatever the surface; a wrong sign or axis is off by order 1.
      EXPECT_LT((d0.J.cast<double>() - numeric).norm(), 0.05 * std::max(1.0, numeric.norm()))
          << "level " << lvl << "\nanalytic " << d0.J.transpose() << "\nnumeric  " << numeric.transpose();
    }
    EXPECT_GT(checked, 40);
  }
}

// RGB-D: where the images carry no texture (noise only), the sensor's depth alone gives the pose; without
// the depth residual the same tracking finds nothing.
TEST_F(TrackerTest, TheSensorsDepthTracksWhereTheImagesHaveNoTexture) {
  const View cur = renderView(*scene_, motion_->poseAt(2.05));
  const SE3 truth = cur.T_w_c.inverse() * ref_view_.T_w_c;
  std::mt19937 rng(11);
  auto noise_image = [&] {
    cv::Mat img(240, 320, CV_32F);
    std::normal_distribution<float> n(128.0f, 1.0f);
    for (int y = 0; y < 240; ++y)
      for (int x = 0; x < 320; ++x) img.at<float>(y, x) = n(rng);
    return img;
  };
  image::Pyramid ref_pyr(320, 240, 4), cur_pyr(320, 240, 4);
  ref_pyr.build(noise_image());
  cur_pyr.build(noise_image());
  cur_pyr.buildDepth(cur.depth_m);
  tracking::SelectionSettings every_cell;
  every_cell.min_gradient = 0;  // no texture to choose by: one point per cell wherever there is depth
  const cv::Mat var(240, 320, CV_32F, cv::Scalar(0.005f * 0.005f));  // 5 mm, a Kinect's at 1.5 m
  tracking::ReferenceFrame reference;
  reference.build(ref_pyr, kCam, ref_view_.depth_m, var, every_cell);
  ASSERT_GT(reference.level(0).size(), 1000u);
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.03, -0.02, 0.02, 0.02, -0.025, 0.015;  // 4 cm and about 2 degrees off
  const SE3 start = SE3::exp(xi) * truth;
  tracking::TrackerSettings rgbd;
  rgbd.depth_residual = true;
  const auto r = tracking::DirectTracker(rgbd).track(reference, cur_pyr, start);
  EXPECT_LT(transErr(r.T_cur_ref, truth), 0.002);  // measured 0.3 mm and 0.006 degrees
  EXPECT_LT(rotErrDeg(r.T_cur_ref, truth), 0.05);
  const auto p = tracking::DirectTracker().track(reference, cur_pyr, start);
  // Measured: 0.3 m off, and the photometric tests still call it good (the noise matches noise).
  EXPECT_GT(transErr(p.T_cur_ref, truth), 0.01) << "the test needs images that say nothing about the pose";
}

// A block crossing the view (a person walking past): the key-frame's points it covers stay outliers, are left
// out of the estimate after occlusion_frames tracked frames, and come back once it has gone. A mask over most
// of the image is not used: then it is the pose that is in doubt.
TEST_F(TrackerTest, PointsThatStayOutliersAreLeftOutUntilTheyFitAgain) {
  tracking::TrackerSettings settings;
  settings.occlusion_frames = 2;
  tracking::DirectTracker masking(settings);
  tracking::OcclusionMask mask;
  const cv::Rect block(40, 30, 110, 180);  // in the current image, about a third of it
  // The share of the key-frame's level-0 points the block covers, and of the others, that are masked.
  const auto masked_shares = [&](const SE3& truth) {
    const tracking::LevelPoints& pts = reference_.level(0);
    const tracking::LevelIntrinsics K = tracking::levelIntrinsics(kCam, 0);
    int covered = 0, covered_masked = 0, other = 0, other_masked = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d p = truth * pts.p_ref[i].cast<double>();
      const double u = K.fx * p.x() / p.z() + K.cx, v = K.fy * p.y() / p.z() + K.cy;
      const bool in_block = block.contains(cv::Point(static_cast<int>(u), static_cast<int>(v)));
      const bool m = mask.masks(0, pts.uv[i], settings.occlusion_frames);
      (in_block ? covered : other) += 1;
      (in_block ? covered_masked : other_masked) += m;
    }
    EXPECT_GT(covered, 100) << "the test needs the block over textured points";
    return std::pair<double, double>(double(covered_masked) / covered, double(other_masked) / other);
  };
  SE3 truth;
  double rms_plain = 0, rms_masked = 0, err_plain = 0, err_masked = 0;
  for (const double t_s : {2.02, 2.04, 2.06}) {
    View cur = renderView(*scene_, motion_->poseAt(t_s));
    cur.gray(block).setTo(20);
    cur_pyr_->build(cur.gray);
    truth = cur.T_w_c.inverse() * ref_view_.T_w_c;
    const auto plain = tracker_.track(reference_, *cur_pyr_, SE3());
    const auto r = masking.track(reference_, *cur_pyr_, SE3(), 0, 0, 0, 0, false, &mask);
    ASSERT_TRUE(r.ok) << r.failure;
    ASSERT_TRUE(plain.ok) << plain.failure;
    rms_plain = plain.residual_rms;
    rms_masked = r.residual_rms;
    err_plain = transErr(plain.T_cur_ref, truth);
    err_masked = transErr(r.T_cur_ref, truth);
    masking.updateOcclusion(reference_, *cur_pyr_, r, mask);
  }
  // After two updates the third frame was tracked without the block's points.
  const auto [covered_share, other_share] = masked_shares(truth);
  EXPECT_GT(covered_share, 0.6);  // not all: the block is as dark as some of the texture it covers
  EXPECT_LT(other_share, 0.05);
  // The estimate without them is closer (0.6 against 0.8 mm when written), and the quality figures still
  // count them (left out of the rms as well, it would halve).
  EXPECT_LT(err_masked, err_plain);
  EXPECT_LT(err_masked, 0.002);
  EXPECT_NEAR(rms_masked, rms_plain, 0.1 * rms_plain);

  // The block has gone: one tracked frame brings its points back.
  {
    const View cur = renderView(*scene_, motion_->poseAt(2.08));
    cur_pyr_->build(cur.gray);
    const auto r = masking.track(reference_, *cur_pyr_, SE3(), 0, 0, 0, 0, false, &mask);
    ASSERT_TRUE(r.ok) << r.failure;
    masking.updateOcclusion(reference_, *cur_pyr_, r, mask);
    truth = cur.T_w_c.inverse() * ref_view_.T_w_c;
    const auto [covered_after, other_after] = masked_shares(truth);
    EXPECT_LT(covered_after, 0.05);
    EXPECT_LT(other_after, 0.05);
  }

  // The key-frame's points selected again without those under the block (its depth refined away there): the
  // pixels that lost their point keep no run for a point selected there later.
  {
    tracking::OcclusionMask again;
    View cur = renderView(*scene_, motion_->poseAt(2.04));
    cur.gray(block).setTo(20);
    cur_pyr_->build(cur.gray);
    tracking::TrackingResult r;
    r.T_cur_ref = cur.T_w_c.inverse() * ref_view_.T_w_c;
    masking.updateOcclusion(reference_, *cur_pyr_, r, again);
    ASSERT_GT(cv::countNonZero(again.runs[0](block)), 50);
    cv::Mat depth = ref_view_.depth_m.clone();
    depth(block).setTo(0);
    tracking::ReferenceFrame without;
    without.build(*ref_pyr_, kCam, depth, cv::Mat());
    masking.updateOcclusion(without, *cur_pyr_, r, again);
    // (The key-frame moved little: its block area is about the current image's.)
    EXPECT_LT(cv::countNonZero(again.runs[0](cv::Rect(50, 40, 90, 160))), 5);
  }

  // Most of the image covered twice: the mask would drop more than half the points, so it is not used.
  tracking::OcclusionMask big;
  const cv::Rect most(0, 0, 250, 240);
  for (const double t_s : {2.02, 2.04}) {
    View cur = renderView(*scene_, motion_->poseAt(t_s));
    cur.gray(most).setTo(20);
    cur_pyr_->build(cur.gray);
    tracking::TrackingResult r;
    r.T_cur_ref = cur.T_w_c.inverse() * ref_view_.T_w_c;  // even at the true pose
    masking.updateOcclusion(reference_, *cur_pyr_, r, big);
  }
  // Either past half the points (the level's mask is not used) or by its robust scale being the block's own.
  ASSERT_FALSE(big.masked.empty());
  EXPECT_TRUE(!big.active[0] || big.masked[0] < 0.05 * static_cast<double>(reference_.level(0).size()));
  EXPECT_LT(big.maskedPoints(), 0.05 * static_cast<double>(reference_.totalPoints()));
}
