// Place recognition: two rendered views of one place 15 degrees apart are matched with the right relative
// pose (rotation from the essential matrix, translation length from the exact depth); a view of another
// scene is not matched; only key-frames up to max_id are searched.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "cnnslam/loop/loop_detector.h"
#include "orbit_views.h"

using namespace cnnslam;

namespace {
cv::Mat gray(const cv::Mat& bgr) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  return g;
}
double angleDeg(const geometry::SO3& r) { return r.log().norm() * 180.0 / 3.14159265358979323846; }
}  // namespace

TEST(LoopDetector, FindsTheSamePlaceWithItsRelativePose) {
  const test::Orbit orbit = test::renderOrbit(2, 15.0);
  const auto& a = orbit.views[0];
  const auto& b = orbit.views[1];
  loop::LoopDetector detector;
  detector.add(3, detector.extract(gray(a.bgr), a.depth_m, orbit.camera));
  const auto query = detector.extract(gray(b.bgr), b.depth_m, orbit.camera);
  const auto found = detector.query(query, orbit.camera, 3);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].pose.id, 3);
  EXPECT_GE(found[0].pose.inliers, 25);
  const geometry::SE3 truth = b.T_w_c.inverse() * a.T_w_c;  // T_query_candidate
  ASSERT_GT(angleDeg(truth.so3()), 10.0);
  // The essential matrix from a few dozen ORB inliers at 320x240: 1-2 degrees (no refinement on all inliers).
  EXPECT_LT(angleDeg(found[0].pose.T_query_candidate.so3() * truth.so3().inverse()), 3.0);
  EXPECT_LT((found[0].pose.T_query_candidate.translation() - truth.translation()).norm(),
            0.2 * truth.translation().norm());

  // Only key-frames up to max_id are candidates.
  EXPECT_TRUE(detector.query(query, orbit.camera, 2).empty());

  // The translation is in the candidate's units: its depth twice as large, the translation twice as long.
  loop::LoopDetector doubled;
  doubled.add(3, doubled.extract(gray(a.bgr), a.depth_m * 2.0, orbit.camera));
  const auto found2 = doubled.query(query, orbit.camera, 3);
  ASSERT_EQ(found2.size(), 1u);
  EXPECT_LT((found2[0].pose.T_query_candidate.translation() - 2.0 * truth.translation()).norm(),
            0.4 * truth.translation().norm());
}

TEST(LoopDetector, DoesNotMatchAnotherScene) {
  const test::Orbit here = test::renderOrbit(1, 0.0, 320, 240, 4);
  const test::Orbit elsewhere = test::renderOrbit(1, 0.0, 320, 240, 9);
  loop::LoopDetector detector;
  detector.add(0, detector.extract(gray(here.views[0].bgr), here.views[0].depth_m, here.camera));
  const auto query = detector.extract(gray(elsewhere.views[0].bgr), elsewhere.views[0].depth_m, elsewhere.camera);
  EXPECT_TRUE(detector.query(query, elsewhere.camera, 10).empty());
}

TEST(LoopDetector, RelativePoseOfOneKeyframeFromAnImageTwiceTheDepthsSize) {
  // Features on 640x480 (the key-frames' input-resolution image), depth at 320x240: the 3D points are
  // sampled at the scaled positions, so the translation still comes out in the depth's units.
  const test::Orbit orbit = test::renderOrbit(2, 15.0, 320, 240, 4, 2);
  const camera::PinholeCamera detail = orbit.camera.scaled(640, 480);
  const auto& a = orbit.views[0];
  const auto& b = orbit.views[1];
  ASSERT_EQ(a.gray8_detail.cols, 640);
  loop::LoopDetector detector;
  detector.add(3, detector.extract(a.gray8_detail, a.depth_m, detail));
  const auto query = detector.extract(b.gray8_detail, b.depth_m, detail);
  EXPECT_FALSE(detector.relativePose(query, 4, detail)) << "no key-frame 4";
  const auto pose = detector.relativePose(query, 3, detail);
  ASSERT_TRUE(pose);
  EXPECT_EQ(pose->id, 3);
  const geometry::SE3 truth = b.T_w_c.inverse() * a.T_w_c;
  // The rotation is what the graph's feature rotations use; the translation (loops only) is looser: 29% off
  // here, from the essential matrix's direction.
  EXPECT_LT(angleDeg(pose->T_query_candidate.so3() * truth.so3().inverse()), 2.0);
  EXPECT_LT((pose->T_query_candidate.translation() - truth.translation()).norm(), 0.4 * truth.translation().norm());
  // The same answer as a loop query gets for that key-frame.
  const auto found = detector.query(query, detail, 3);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT(angleDeg(found[0].pose.T_query_candidate.so3() * pose->T_query_candidate.so3().inverse()), 1e-9);
  EXPECT_EQ(found[0].pose.inliers, pose->inliers);
  EXPECT_EQ(found[0].inliers, detector.inlierMatches(query, 3, detail)->inliers) << "the matches come with it";
}
