// ModelBuilder's live model: fused while the run goes at the graph's latest poses (a key-frame not yet in the
// graph placed from its parent), and without effect on the final model.
#include "cnnslam/system/model_builder.h"

#include <gtest/gtest.h>

#include <memory>

#include "cnnslam/util/error.h"

using namespace cnnslam;

namespace {

const camera::PinholeCamera kCamera(32, 24, 30, 30, 15.5, 11.5);

publish::KeyframeReport keyframe(int id, int parent_id, const geometry::SE3& T_w_kf) {
  publish::KeyframeReport r;
  r.id = id;
  r.parent_id = parent_id;
  r.final = true;
  r.frame_index = 10 * id;
  r.T_w_kf = T_w_kf;
  r.depth_m = cv::Mat(24, 32, CV_32FC1, cv::Scalar(2.0f));
  r.depth_var_m2 = cv::Mat(24, 32, CV_32FC1, cv::Scalar(1e-4f));
  r.image_bgr = cv::Mat(24, 32, CV_8UC3, cv::Scalar(0, 0, 255));
  return r;
}

system::ModelBuilder builder(bool live) {
  system::LiveModelSettings l;
  l.enabled = live;
  l.max_cpu_share = 1.0;  // no wait between live fusions
  return system::ModelBuilder(kCamera, nullptr, {}, std::nullopt, l);
}

}  // namespace

TEST(ModelBuilder, TheLiveModelFollowsTheGraphAndLeavesTheFinalModelAsItIs) {
  system::ModelBuilder live = builder(true), plain = builder(false);
  const geometry::SE3 I, T_w_1(geometry::SO3(), Eigen::Vector3d(1, 0, 0));
  long serial = 0;
  std::shared_ptr<const publish::ModelReport> m;
  EXPECT_FALSE(live.latestLiveModel(serial, m));

  for (system::ModelBuilder* b : {&live, &plain}) b->onKeyframe(keyframe(0, -1, I));
  ASSERT_TRUE(live.latestLiveModel(serial, m));
  EXPECT_FALSE(m->final);
  EXPECT_EQ(m->keyframe_ids, std::vector<int>{0});
  ASSERT_FALSE(m->positions_w.empty());
  EXPECT_EQ(m->positions_w.size(), m->colours_bgr.size());
  EXPECT_TRUE(m->labels.empty());  // no segmenter
  EXPECT_FALSE(live.latestLiveModel(serial, m));  // nothing newer
  long none = 0;
  std::shared_ptr<const publish::ModelReport> unused;
  EXPECT_FALSE(plain.latestLiveModel(none, unused));

  // The graph moves key-frame 0 by +10 in y before key-frame 1 is in it: 1 follows its parent.
  for (system::ModelBuilder* b : {&live, &plain}) b->onKeyframe(keyframe(1, 0, T_w_1));
  publish::KeyframePosesReport poses;
  poses.optimisation = 1;
  poses.S_w_kf[0] = geometry::Sim3(geometry::SO3(), Eigen::Vector3d(0, 10, 0), 1.0);
  for (system::ModelBuilder* b : {&live, &plain}) b->onKeyframePoses(poses);
  ASSERT_TRUE(live.latestLiveModel(serial, m));
  EXPECT_EQ(m->optimisation, 1);
  EXPECT_EQ(m->keyframe_ids, (std::vector<int>{0, 1}));
  float min_x = 1e9f, max_x = -1e9f;
  for (const Eigen::Vector3f& p : m->positions_w) {
    EXPECT_GT(p.y(), 8.0f);  // both key-frames moved
    min_x = std::min(min_x, p.x());
    max_x = std::max(max_x, p.x());
  }
  EXPECT_GT(max_x - min_x, 2.0f);  // the 1 m between them kept (each spans about 2 m at 2 m depth)

  // After the run: the final poses and the fusion are those of a builder that made no live model.
  const std::map<int, geometry::Sim3> final_poses = {{0, geometry::Sim3::fromSE3(I)}, {1, geometry::Sim3::fromSE3(T_w_1)}};
  for (system::ModelBuilder* b : {&live, &plain}) {
    b->setKeyframePoses(final_poses);
    b->fuse();
  }
  ASSERT_EQ(live.points().size(), plain.points().size());
  for (std::size_t i = 0; i < live.points().size(); ++i)
    ASSERT_EQ(live.points()[i].position_w, plain.points()[i].position_w) << i;
  const publish::ModelReport f = live.finalReport();
  EXPECT_TRUE(f.final);
  EXPECT_EQ(f.positions_w.size(), live.points().size());
  // No live model once the run is over.
  live.onKeyframePoses(poses);
  EXPECT_FALSE(live.latestLiveModel(serial, m));
}

TEST(ModelBuilder, ALiveShareOutsideZeroToOneIsAnError) {
  system::LiveModelSettings l;
  l.enabled = true;
  l.max_cpu_share = 0;
  EXPECT_THROW(system::ModelBuilder(kCamera, nullptr, {}, std::nullopt, l), Error);
}
