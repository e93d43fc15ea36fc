#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/depth/depth_warp.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/synth/renderer.h"
#include "cnnslam/synth/scene.h"
#include "cnnslam/synth/trajectory_gen.h"

using namespace cnnslam;

namespace {

// A rendered scene seen from two hand-held poses 0.3 s apart.
struct TwoViews {
  camera::PinholeCamera cam{320, 240, 262.5, 262.5, 159.5, 119.5};
  synth::Scene scene = synth::Scene::generate(3);
  geometry::SE3 T_w_a, T_w_b;
  TwoViews() {
    const auto motion = synth::CameraMotion::create(scene, synth::MotionKind::Handheld, 5.0, 3);
    T_w_a = motion.poseAt(1.0);
    T_w_b = motion.poseAt(1.3);
  }
};

}  // namespace

TEST(DepthWarp, RenderedDepthMovesIntoTheOtherView) {
  const TwoViews v;
  const auto& [cam, scene, T_w_a, T_w_b] = v;
  const cv::Mat da = synth::renderDepth(scene, cam, T_w_a), db = synth::renderDepth(scene, cam, T_w_b);
  cv::Mat var_a(da.size(), CV_32F, cv::Scalar(0.01)), warped, warped_var;
  depth::warpDepth(da, var_a, cam, T_w_b.inverse() * T_w_a, warped, warped_var, 1e-4);
  int n = 0, good = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      const float w = warped.at<float>(y, x), t = db.at<float>(y, x);
      if (w <= 0 || t <= 0) continue;
      ++n;
      good += std::abs(w - t) < 0.02f * t;
      // eq. (7): U_dst = (D_dst / D_src) U_src + sigma_p^2 > sigma_p^2, and of the order of U_src.
      EXPECT_GT(warped_var.at<float>(y, x), 1e-4f);
      EXPECT_LT(warped_var.at<float>(y, x), 0.03f);
    }
  EXPECT_GT(n, 240 * 320 / 2) << "most of the view is seen by both";
  EXPECT_GT(good, 0.97 * n) << "splatting to the nearest pixel, depth edges excepted";
}

TEST(DepthWarp, ZBufferKeepsTheNearerSurfaceAndLeavesHolesUnknown) {
  const camera::PinholeCamera cam(64, 48, 50, 50, 31.5, 23.5);
  cv::Mat d(48, 64, CV_32F, cv::Scalar(4.0f));
  d(cv::Rect(20, 10, 20, 20)).setTo(1.0f);  // a near square in front of a far wall
  cv::Mat out, var;
  // Move sideways: the near square shifts more than the wall and covers part of it.
  depth::warpDepth(d, cv::Mat(), cam, geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.2, 0, 0)), out,
                   var);
  EXPECT_TRUE(var.empty());
  // Square shifts by f t / z = 10 px, the wall by 2.5 px; the square now spans x = 30..49.
  EXPECT_FLOAT_EQ(out.at<float>(20, 35), 1.0f);
  EXPECT_FLOAT_EQ(out.at<float>(20, 5), 4.0f);
  // The wall behind the square's old place, left of it, was hidden: nothing lands there, it stays unknown.
  EXPECT_EQ(out.at<float>(20, 26), 0.0f);
}

TEST(DepthWarp, MedianRatioRecoversAScale) {
  cv::Mat ref(60, 80, CV_32F), est;
  cv::randu(ref, 0.5, 5.0);
  est = ref * (1.0 / 3.7);
  est(cv::Rect(0, 0, 10, 60)).setTo(0.0f);  // unknown pixels are ignored
  EXPECT_NEAR(depth::medianDepthRatio(ref, est), 3.7, 1e-4);
  EXPECT_EQ(depth::medianDepthRatio(ref, cv::Mat::zeros(60, 80, CV_32F)), 0.0);
}

TEST(DepthFusion, InverseUncertaintyWeighting) {
  cv::Mat da(1, 3, CV_32F), ua(1, 3, CV_32F), db(1, 3, CV_32F), ub(1, 3, CV_32F);
  da.at<float>(0) = 2.0f, ua.at<float>(0) = 0.04f, db.at<float>(0) = 3.0f, ub.at<float>(0) = 0.01f;
  da.at<float>(1) = 0.0f, ua.at<float>(1) = 0.0f, db.at<float>(1) = 5.0f, ub.at<float>(1) = 0.5f;  // only b
  da.at<float>(2) = 1.0f, ua.at<float>(2) = 0.1f, db.at<float>(2) = 0.0f, ub.at<float>(2) = 0.0f;  // only a
  EXPECT_EQ(depth::fuseDepth(da, ua, db, ub), 1);
  // (0.01 * 2 + 0.04 * 3) / 0.05 = 2.8, the more certain estimate dominates; U = 0.0004 / 0.05 = 0.008.
  EXPECT_NEAR(da.at<float>(0), 2.8f, 1e-6);
  EXPECT_NEAR(ua.at<float>(0), 0.008f, 1e-7);
  EXPECT_FLOAT_EQ(da.at<float>(1), 5.0f);
  EXPECT_FLOAT_EQ(ua.at<float>(1), 0.5f);
  EXPECT_FLOAT_EQ(da.at<float>(2), 1.0f);
}

TEST(DepthWarp, PropagatedVarianceFollowsEquationSeven) {
  // A fronto-parallel wall at 2 m seen from 0.5 m further back: D_kj = 2, D_ki = 2.5, so U~ = 0.8 U + sigma_p^2.
  const camera::PinholeCamera cam(64, 48, 50, 50, 31.5, 23.5);
  const cv::Mat d(48, 64, CV_32F, cv::Scalar(2.0f)), u(48, 64, CV_32F, cv::Scalar(0.1f));
  cv::Mat out, var;
  depth::warpDepth(d, u, cam, geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0.5)), out, var,
                   0.001);
  EXPECT_FLOAT_EQ(out.at<float>(24, 32), 2.5f);
  EXPECT_NEAR(var.at<float>(24, 32), 0.8f * 0.1f + 0.001f, 1e-6);
}

#include <opencv2/imgproc.hpp>

#include "cnnslam/depth/epipolar_stereo.h"


namespace {
struct StereoPair {
  camera::PinholeCamera cam{320, 240, 262.5, 262.5, 159.5, 119.5};
  cv::Mat kf_gray, cur_gray, kf_depth;
  geometry::SE3 T_cur_kf;
};

StereoPair renderPair(double textured, double dt) {
  StereoPair p;
  synth::SceneOptions so;
  so.textured_fraction = textured;
  const synth::Scene scene = synth::Scene::generate(8, so);
  const auto motion = synth::CameraMotion::create(scene, synth::MotionKind::Handheld, 5.0, 8);
  const geometry::SE3 T_w_kf = motion.poseAt(1.0), T_w_cur = motion.poseAt(1.0 + dt);
  const auto a = synth::render(scene, p.cam, T_w_kf), b = synth::render(scene, p.cam, T_w_cur);
  cv::Mat ga, gb;
  cv::cvtColor(a.bgr, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b.bgr, gb, cv::COLOR_BGR2GRAY);
  ga.convertTo(p.kf_gray, CV_32F);
  gb.convertTo(p.cur_gray, CV_32F);
  p.kf_depth = a.depth_m;
  p.T_cur_kf = T_w_cur.inverse() * T_w_kf;
  return p;
}
}  // namespace

TEST(EpipolarStereo, RefinesACnnLikePriorOnTexture) {
  // About 12 cm of baseline at 1.5-4 m: a pixel of disparity is several percent of depth.
  const StereoPair p = renderPair(1.0, 0.5);
  // A CNN-like prior: 10% too far, with a 15% standard deviation.
  const cv::Mat prior = p.kf_depth * 1.1;
  const cv::Mat prior_var = (prior * 0.15).mul(prior * 0.15);
  cv::Mat d, u;
  const auto r = depth::epipolarStereo(p.kf_gray, prior, prior_var, p.cur_gray, p.cam, p.T_cur_kf, {}, d, u);
  ASSERT_TRUE(r.baseline_ok);
  EXPECT_GT(r.estimated, 0.2 * 320 * 240) << "a textured scene gives estimates on a good share of the pixels";
  int n = 0, within5 = 0;
  double consistent = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      const float est = d.at<float>(y, x), truth = p.kf_depth.at<float>(y, x);
      if (est <= 0 || truth <= 0) continue;
      ++n;
      within5 += std::abs(est - truth) < 0.05f * truth;
      // The stated uncertainty covers the error (3 sigma) for nearly all estimates.
      consistent += std::abs(est - truth) < 3 * std::sqrt(u.at<float>(y, x)) + 0.005f;
    }
  ASSERT_GT(n, 0);
  // Measured: 79% (the rest mostly at depth edges and on repetitive texture).
  EXPECT_GT(within5, 0.75 * n) << "stereo estimates within 5% of the truth (the prior: none, it is 10% off)";
  EXPECT_GT(consistent / n, 0.95);
  // Eq. 10-11: fused into the prior, the estimates pull the key-frame towards the truth.
  cv::Mat fused = prior.clone(), fused_var = prior_var.clone();
  depth::fuseDepth(fused, fused_var, d, u);
  int improved = 0, fused_pixels = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      if (d.at<float>(y, x) <= 0) continue;
      ++fused_pixels;
      const float truth = p.kf_depth.at<float>(y, x);
      improved += std::abs(fused.at<float>(y, x) - truth) < std::abs(prior.at<float>(y, x) - truth);
    }
  EXPECT_GT(improved, 0.9 * fused_pixels);
}

TEST(EpipolarStereo, TexturelessAndNoBaselineGiveNoEstimates) {
  {
    const StereoPair p = renderPair(0.0, 0.2);  // every surface plain
    cv::Mat prior = p.kf_depth.clone(), var = (prior * 0.15).mul(prior * 0.15), d, u;
    const auto r = depth::epipolarStereo(p.kf_gray, prior, var, p.cur_gray, p.cam, p.T_cur_kf, {}, d, u);
    // Only the edges between plain surfaces carry information: a small share of the image.
    EXPECT_LT(r.estimated, 0.1 * 320 * 240);
    const auto textured = renderPair(1.0, 0.2);
    cv::Mat prior2 = textured.kf_depth.clone(), var2 = (prior2 * 0.15).mul(prior2 * 0.15);
    const auto r2 =
        depth::epipolarStereo(textured.kf_gray, prior2, var2, textured.cur_gray, textured.cam, textured.T_cur_kf, {}, d, u);
    EXPECT_GT(r2.estimated, 3 * r.estimated);
  }
  {
    // Pure rotation: no baseline, nothing to triangulate; the key-frame keeps its prior.
    const StereoPair p = renderPair(1.0, 0.2);
    const geometry::SE3 rotation(p.T_cur_kf.so3(), Eigen::Vector3d::Zero());
    cv::Mat prior = p.kf_depth.clone(), var = (prior * 0.15).mul(prior * 0.15), d, u;
    const auto r = depth::epipolarStereo(p.kf_gray, prior, var, p.cur_gray, p.cam, rotation, {}, d, u);
    EXPECT_FALSE(r.baseline_ok);
    EXPECT_EQ(r.estimated, 0);
  }
}

TEST(DepthWarp, WarpedDepthIsDroppedWhereTheImagesDisagreeWhateverTheExposure) {
  const TwoViews v;
  const auto& [cam, scene, T_w_a, T_w_b] = v;
  const synth::RenderOutput a = synth::render(scene, cam, T_w_a), b = synth::render(scene, cam, T_w_b);
  cv::Mat grey_a, grey_b;
  cv::cvtColor(a.bgr, grey_a, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b.bgr, grey_b, cv::COLOR_BGR2GRAY);
  grey_b.convertTo(grey_b, -1, 1.4, 0);  // the exposure changed between the views (saturating)
  const cv::Rect block(100, 0, 80, 240);  // and a dark object walked into the second
  grey_b(block).setTo(30);
  image::Pyramid pa(320, 240, 1), pb(320, 240, 1);
  pa.build(grey_a);
  pb.build(grey_b);
  cv::Mat var_a(a.depth_m.size(), CV_32F, cv::Scalar(0.01)), warped, warped_var;
  depth::warpDepth(a.depth_m, var_a, cam, T_w_b.inverse() * T_w_a, warped, warped_var);
  cv::Mat checked = warped.clone(), checked_var = warped_var.clone();
  const int dropped = depth::dropChangedPixels(checked, checked_var, cam, T_w_a.inverse() * T_w_b,
                                               pa.level(0).intensity, pb.level(0).intensity, pb.level(0).grad_mag);
  int in = 0, in_dropped = 0, out = 0, out_dropped = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      if (!(warped.at<float>(y, x) > 0)) continue;
      const bool gone = checked.at<float>(y, x) == 0;
      EXPECT_EQ(gone, checked_var.at<float>(y, x) == 0);
      if (block.contains(cv::Point(x, y))) {
        ++in;
        in_dropped += gone;
      } else {
        ++out;
        out_dropped += gone;
      }
    }
  EXPECT_EQ(dropped, in_dropped + out_dropped);
  ASSERT_GT(in, 5000);
  EXPECT_GT(in_dropped, 0.9 * in) << "the object is not the surface the first view saw";
  EXPECT_LT(out_dropped, 0.05 * out) << "the rest agrees once the gain is taken out";
}
