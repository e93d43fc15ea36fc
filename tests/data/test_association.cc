#include <gtest/gtest.h>

#include "cnnslam/data/association.h"

using namespace cnnslam;

TEST(Association, GreedyNearestWithinWindowEachUsedOnce) {
  const std::vector<double> a{0.00, 0.10, 0.20, 0.30};
  const std::vector<double> b{0.005, 0.012, 0.19, 0.50};
  const auto m = data::associateTimestamps(a, b, 0.02);
  // 0.00 takes 0.005 (closest pair first); 0.012 is then left unmatched; 0.20 takes 0.19; 0.10/0.30 none.
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], std::make_pair(size_t{0}, size_t{0}));
  EXPECT_EQ(m[1], std::make_pair(size_t{2}, size_t{2}));
}

TEST(Association, ClosestPairWinsOverFirstCome) {
  // a[0] is 0.015 from b[0]; a[1] is 0.001 from b[0]: b[0] goes to a[1] (associate.py's greedy by difference).
  const auto m = data::associateTimestamps({1.000, 1.014}, {1.015}, 0.02);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].first, 1u);
}

TEST(Association, PoseAtInterpolatesAndRefusesGaps) {
  data::Trajectory t;
  t.push_back({1.0, geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0))});
  t.push_back({1.1, geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 0, 0))});
  t.push_back({3.0, geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(5, 0, 0))});
  auto p = data::poseAt(t, 1.025);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->translation().x(), 0.25, 1e-9);
  EXPECT_FALSE(data::poseAt(t, 2.0));        // inside a 1.9 s gap, far from both samples
  EXPECT_TRUE(data::poseAt(t, 3.01));        // nearest within 0.02 s
  EXPECT_FALSE(data::poseAt(t, 3.5));
  EXPECT_FALSE(data::poseAt({}, 1.0));
}
