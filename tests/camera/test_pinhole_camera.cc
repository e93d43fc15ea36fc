#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/camera/undistorter.h"
#include "cnnslam/util/error.h"

using cnnslam::camera::Distortion;
using cnnslam::camera::PinholeCamera;
using cnnslam::camera::Undistorter;

TEST(PinholeCamera, ProjectUnprojectRoundTrip) {
  const PinholeCamera cam(640, 480, 525.0, 520.0, 319.5, 239.5);
  const Eigen::Vector3d p(0.3, -0.2, 2.5);
  const Eigen::Vector2d uv = cam.project(p);
  EXPECT_NEAR(uv.x(), 525.0 * 0.3 / 2.5 + 319.5, 1e-12);
  EXPECT_NEAR(uv.y(), 520.0 * -0.2 / 2.5 + 239.5, 1e-12);
  EXPECT_LT((cam.unproject(uv, 2.5) - p).norm(), 1e-12);
}

TEST(PinholeCamera, ScalingFollowsPixelCentres) {
  // 640x480 with the principal point at the image centre (319.5, 239.5) halves to (159.5, 119.5).
  const PinholeCamera cam(640, 480, 525.0, 525.0, 319.5, 239.5);
  const PinholeCamera half = cam.scaled(320, 240);
  EXPECT_DOUBLE_EQ(half.fx(), 262.5);
  EXPECT_DOUBLE_EQ(half.cx(), 159.5);
  EXPECT_DOUBLE_EQ(half.cy(), 119.5);
  // A 3D point lands at the same place relative to the image in both.
  const Eigen::Vector3d p(0.4, 0.1, 3.0);
  const Eigen::Vector2d a = cam.project(p), b = half.project(p);
  EXPECT_NEAR((a.x() + 0.5) / 2.0 - 0.5, b.x(), 1e-12);
  EXPECT_NEAR((a.y() + 0.5) / 2.0 - 0.5, b.y(), 1e-12);
}

TEST(PinholeCamera, RejectsBadIntrinsics) {
  EXPECT_THROW(PinholeCamera(0, 480, 525, 525, 320, 240), cnnslam::Error);
  EXPECT_THROW(PinholeCamera(640, 480, -525, 525, 320, 240), cnnslam::Error);
  EXPECT_THROW(PinholeCamera(640, 480, 525, std::nan(""), 320, 240), cnnslam::Error);
}

TEST(PinholeCamera, DistortionMatchesOpenCvAndInverts) {
  const Distortion d{0.2624, -0.9531, -0.0054, 0.0026, 1.1633};  // TUM fr1
  const PinholeCamera cam(640, 480, 517.3, 516.5, 318.6, 255.3, d);
  std::vector<cv::Point3d> pts;
  for (double x = -0.5; x <= 0.5; x += 0.25)
    for (double y = -0.4; y <= 0.4; y += 0.2) pts.emplace_back(x, y, 1.0);
  cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx(), 0, cam.cx(), 0, cam.fy(), cam.cy(), 0, 0, 1);
  cv::Mat D = (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
  std::vector<cv::Point2d> cv_uv;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, cv_uv);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d uv = cam.projectDistorted({pts[i].x, pts[i].y, pts[i].z});
    EXPECT_NEAR(uv.x(), cv_uv[i].x, 1e-9);
    EXPECT_NEAR(uv.y(), cv_uv[i].y, 1e-9);
    const Eigen::Vector2d xd = cam.distortNormalized({pts[i].x, pts[i].y});
    const Eigen::Vector2d xn = cam.undistortNormalized(xd);
    EXPECT_NEAR(xn.x(), pts[i].x, 1e-9);
    EXPECT_NEAR(xn.y(), pts[i].y, 1e-9);
  }
}

TEST(Undistorter, MovesADistortedDotToItsIdealPlace) {
  const Distortion d{-0.25, 0.08, 0.001, -0.0005, 0.0};
  const PinholeCamera raw(640, 480, 500.0, 500.0, 319.5, 239.5, d);
  const Undistorter und = Undistorter::toResolution(raw, 320, 240);
  const PinholeCamera& out = und.output();
  EXPECT_FALSE(out.isDistorted());
  // A bright dot drawn where a 3D point lands in the distorted image must land at its ideal projection.
  const Eigen::Vector3d p(0.45, -0.3, 1.0);
  const Eigen::Vector2d raw_uv = raw.projectDistorted(p);
  cv::Mat img(480, 640, CV_32FC1, cv::Scalar(0));
  cv::circle(img, cv::Point(cvRound(raw_uv.x() * 16), cvRound(raw_uv.y() * 16)), 4 * 16, cv::Scalar(1.0), cv::FILLED,
             cv::LINE_AA, 4);
  cv::Mat rect = und.apply(img);
  ASSERT_EQ(rect.cols, 320);
  cv::Moments m = cv::moments(rect);
  const Eigen::Vector2d ideal = out.project(p);
  EXPECT_NEAR(m.m10 / m.m00, ideal.x(), 0.3);
  EXPECT_NEAR(m.m01 / m.m00, ideal.y(), 0.3);
}

TEST(Undistorter, IdentityAndResizeAndWrongSize) {
  const PinholeCamera cam(64, 48, 50, 50, 31.5, 23.5);
  cv::Mat img(48, 64, CV_8UC1);
  cv::randu(img, 0, 255);
  const Undistorter same(cam, cam);
  EXPECT_EQ(cv::norm(same.apply(img), img, cv::NORM_INF), 0.0);
  const Undistorter half = Undistorter::toResolution(cam, 32, 24);
  EXPECT_EQ(half.apply(img).size(), cv::Size(32, 24));
  EXPECT_THROW(same.apply(cv::Mat(10, 10, CV_8UC1)), cnnslam::Error);
}
