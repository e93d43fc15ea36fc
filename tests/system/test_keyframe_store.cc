// The key-frame store: one record per key-frame, its first pose kept, its maps shared with the reports and
// kept as its retention says, moved by the graph's published poses, its final depth from the corrections.
#include "cnnslam/system/keyframe_store.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>

namespace cnnslam::system {
namespace {

publish::KeyframeReport report(int id, bool final, float depth, bool network = true) {
  publish::KeyframeReport r;
  r.id = id;
  r.parent_id = id - 1;
  r.final = final;
  r.frame_index = 10 * id;
  r.timestamp_s = 0.5 * id;
  r.T_w_kf = geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * id, 0, 0));
  r.depth_m = cv::Mat(30, 40, CV_32FC1, cv::Scalar(depth));
  if (network) r.network_depth_m = cv::Mat(30, 40, CV_32FC1, cv::Scalar(1.0f));
  r.depth_var_m2 = cv::Mat(30, 40, CV_32FC1, cv::Scalar(0.01f));
  r.image_bgr = cv::Mat(30, 40, CV_8UC3, cv::Scalar(10, 20, 30));
  return r;
}

depth::ChosenCorrection uniform(double factor, depth::CorrectionBase base) {
  const int gx = 4, gy = 3;
  return {depth::DepthCorrection(gx, gy, Eigen::VectorXd::Constant((gx + 1) * (gy + 1), std::log(factor))), base, 0, 0};
}

TEST(KeyframeStore, KeepsAKeyframesFirstPoseAndItsLatestFinalMapsWithoutCopies) {
  KeyframeStore store;
  store.onKeyframe(report(1, false, 2.0f));
  ASSERT_TRUE(store.find(1));
  EXPECT_FALSE(store.find(1)->final);
  EXPECT_TRUE(store.find(1)->refined_depth_m.empty()) << "a key-frame's first report has no final depth yet";
  publish::KeyframeReport done = report(1, true, 3.0f);
  done.T_w_kf = geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(9, 9, 9));
  store.onKeyframe(done);
  const StoredKeyframe k = *store.find(1);
  EXPECT_TRUE(k.final);
  EXPECT_EQ(k.frame_index, 10);
  EXPECT_EQ(k.parent_id, 0);
  EXPECT_NEAR(k.T_w_kf_odometry.translation().x(), 0.1, 1e-12) << "the pose it was made at stays";
  EXPECT_NEAR(k.S_w_kf.translation().x(), 0.1, 1e-12);
  EXPECT_EQ(k.refined_depth_m.data, done.depth_m.data) << "shared with the report, not copied";
  EXPECT_EQ(k.final_depth_m.data, done.depth_m.data);
  EXPECT_EQ(k.network_depth_m.data, done.network_depth_m.data);
  EXPECT_TRUE(k.gray8.empty() && k.depth_var_m2.empty()) << "images only for a map to save";
  EXPECT_EQ(store.size(), 1u);
  EXPECT_FALSE(store.find(2));
}

TEST(KeyframeStore, KeepsMapsAndImagesAsItsRetentionSays) {
  KeyframeStore store(KeyframeStoreRetention{false, false});
  store.onKeyframe(report(1, true, 2.0f, /*network=*/false));  // a depth sensor's key-frame
  store.onKeyframe(report(2, true, 2.0f, /*network=*/true));
  EXPECT_TRUE(store.find(1)->refined_depth_m.empty()) << "an RGB-D live run does not keep its maps";
  EXPECT_TRUE(store.find(1)->final);
  EXPECT_FALSE(store.find(2)->refined_depth_m.empty()) << "a network key-frame's are kept for its correction";
  // Not corrected: a corrected copy of each map is kept only where the maps are (the files correct themselves).
  store.applyDepthCorrections({{2, uniform(1.5, depth::CorrectionBase::Refined)}});
  EXPECT_FALSE(store.find(2)->depth_corrected);
  EXPECT_EQ(store.find(2)->final_depth_m.data, store.find(2)->refined_depth_m.data);
  // A map to save: every key-frame's depth, variance and grey images, a sensor's too.
  store.setRetention({false, true});
  EXPECT_TRUE(store.retention().images);
  store.onKeyframe(report(3, true, 2.0f, /*network=*/false));
  const StoredKeyframe k = *store.find(3);
  EXPECT_FALSE(k.refined_depth_m.empty());
  EXPECT_FALSE(k.depth_var_m2.empty());
  ASSERT_EQ(k.gray8.type(), CV_8UC1);
  EXPECT_EQ(k.gray8.size(), cv::Size(40, 30));
  EXPECT_NEAR(k.gray8.at<unsigned char>(5, 5), 0.114 * 10 + 0.587 * 20 + 0.299 * 30, 1.0) << "BGR to grey";
  // Finished again with another image: the record a reader holds keeps its own.
  publish::KeyframeReport again = report(3, true, 2.0f, /*network=*/false);
  again.image_bgr.setTo(cv::Scalar(200, 200, 200));
  store.onKeyframe(again);
  EXPECT_NEAR(k.gray8.at<unsigned char>(5, 5), 0.114 * 10 + 0.587 * 20 + 0.299 * 30, 1.0);
  EXPECT_EQ(store.find(3)->gray8.at<unsigned char>(5, 5), 200);
}

TEST(KeyframeStore, ThePublishedPosesMoveOnlyItsKeyframes) {
  KeyframeStore store;
  store.onKeyframe(report(1, false, 2.0f));
  store.onKeyframe(report(2, false, 2.0f));
  publish::KeyframePosesReport poses;
  poses.optimisation = 3;
  poses.S_w_kf[2] = geometry::Sim3::fromSE3(geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 5, 0)), 2.0);
  poses.S_w_kf[7] = geometry::Sim3();  // a loaded map's key-frame, say
  store.onKeyframePoses(poses);
  EXPECT_EQ(store.size(), 2u);
  EXPECT_EQ(store.find(1)->optimisation, 0);
  EXPECT_EQ(store.find(2)->optimisation, 3);
  EXPECT_NEAR(store.find(2)->S_w_kf.translation().y(), 5.0, 1e-12);
  EXPECT_NEAR(store.find(2)->S_w_kf.scale(), 2.0, 1e-12);
  EXPECT_NEAR(store.find(2)->T_w_kf_odometry.translation().x(), 0.2, 1e-12) << "the odometry's pose stays";
}

TEST(KeyframeStore, ACorrectionGivesTheFinalDepthOnTheBaseItNames) {
  KeyframeStore store;
  store.onKeyframe(report(1, true, 2.0f));
  store.onKeyframe(report(2, true, 2.0f));
  store.onKeyframe(report(3, true, 2.0f, /*network=*/false));
  store.applyDepthCorrections({{1, uniform(1.5, depth::CorrectionBase::Network)},
                               {2, uniform(1.5, depth::CorrectionBase::Refined)},
                               {3, uniform(1.5, depth::CorrectionBase::Network)},
                               {9, uniform(1.5, depth::CorrectionBase::Refined)}});
  EXPECT_NEAR(store.find(1)->final_depth_m.at<float>(15, 20), 1.5f, 1e-5) << "the network's 1.0 x 1.5";
  EXPECT_NEAR(store.find(2)->final_depth_m.at<float>(15, 20), 3.0f, 1e-5) << "the refined 2.0 x 1.5";
  EXPECT_NEAR(store.find(2)->refined_depth_m.at<float>(15, 20), 2.0f, 1e-6) << "the refined depth stays";
  EXPECT_TRUE(store.find(1)->depth_corrected && store.find(2)->depth_corrected);
  EXPECT_FALSE(store.find(3)->depth_corrected) << "no network depth to correct";
  EXPECT_NEAR(store.find(3)->final_depth_m.at<float>(15, 20), 2.0f, 1e-6);
  // Finished again (it became the active key-frame once more): its new depth, not yet corrected.
  store.onKeyframe(report(2, true, 4.0f));
  EXPECT_FALSE(store.find(2)->depth_corrected);
  EXPECT_NEAR(store.find(2)->final_depth_m.at<float>(15, 20), 4.0f, 1e-6);
}

TEST(KeyframeStore, IsReadWhileItIsWritten) {
  KeyframeStore store;
  std::atomic<bool> done{false};
  // Every record read is whole: inserted with its own frame, final only with its maps, moved only by its own
  // report (under TSan in CI: no race).
  std::thread reader([&] {
    while (!done) {
      for (const StoredKeyframe& k : store.all()) {
        EXPECT_EQ(k.frame_index, 10 * k.id);
        EXPECT_EQ(k.final, !k.refined_depth_m.empty()) << k.id;
        EXPECT_TRUE(k.optimisation == 0 || k.optimisation == k.id) << k.id;
      }
      std::this_thread::yield();  // the writer gets the lock too (under TSan a spinning reader starves it)
    }
  });
  for (int id = 1; id <= 60; ++id) {
    store.onKeyframe(report(id, false, 2.0f));
    store.onKeyframe(report(id, true, 2.0f));
    publish::KeyframePosesReport poses;
    poses.optimisation = id;
    poses.S_w_kf[id] = geometry::Sim3();
    store.onKeyframePoses(poses);
  }
  done = true;
  reader.join();
  EXPECT_EQ(store.size(), 60u);
}

}  // namespace
}  // namespace cnnslam::system
