#include <gtest/gtest.h>

#include <fstream>

#include "cnnslam/io/live_trajectory.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;

static void writeText(const std::filesystem::path& p, const std::string& s) { std::ofstream(p) << s; }

TEST(TrajectoryTum, RoundTripKeepsPoses) {
  test::TempDir dir;
  data::Trajectory t;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(0.3, 1, -0.2).normalized()));
    t.push_back({1305031102.175304 + i / 30.0, geometry::SE3(q, Eigen::Vector3d(0.1 * i, -0.2, 1.5 + i))});
  }
  io::writeTrajectoryTum(dir / "t.txt", t, "test");
  const auto back = io::readTrajectoryTum(dir / "t.txt");
  ASSERT_EQ(back.size(), t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(back[i].timestamp_s, t[i].timestamp_s, 1e-6);
    EXPECT_LT((back[i].T_w_c.translation() - t[i].T_w_c.translation()).norm(), 1e-8);
    EXPECT_LT(back[i].T_w_c.quaternion().angularDistance(t[i].T_w_c.quaternion()), 1e-8);
  }
}

TEST(TrajectoryTum, ParsesCommentsAndNormalisesQuaternions) {
  const auto t = io::parseTrajectoryTum("# header\n\n1.0 1 2 3 0 0 0 2\n2.0,1,2,3,0,0,0,1\n", "mem");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_NEAR(t[0].T_w_c.quaternion().w(), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(t[1].T_w_c.translation().z(), 3.0);
}

TEST(TrajectoryTum, BadInputNamesFileAndLine) {
  test::TempDir dir;
  auto expectError = [&](const std::string& text, const std::string& needle) {
    writeText(dir / "bad.txt", text);
    try {
      io::readTrajectoryTum(dir / "bad.txt");
      FAIL() << "expected an error for: " << text;
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("bad.txt"), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    }
  };
  expectError("1.0 1 2 3 0 0 0 1\n2.0 1 2 3 0 0 1\n", "line 2: expected 8 numbers");
  expectError("1.0 1 2 3 0 0 0 1 7\n", "line 1: expected 8 numbers");
  expectError("1.0 a 2 3 0 0 0 1\n", "line 1");
  expectError("1.0 1 2 3 0 0 0 0\n", "zero norm");
  expectError("1.0 1 2 nan 0 0 0 1\n", "non-finite");
  expectError("2.0 1 2 3 0 0 0 1\n1.0 1 2 3 0 0 0 1\n", "unsorted");
  expectError("2.0 1 2 3 0 0 0 1\n2.0 1 2 3 0 0 0 1\n", "duplicate");
  EXPECT_THROW(io::readTrajectoryTum(dir / "missing.txt"), Error);
  EXPECT_THROW(io::writeTrajectoryTum(dir / "nope" / "t.txt", {}), Error);
}

namespace cnnslam {
TEST(LiveTrajectory, WholeLinesAsTheRunGoesThenReadableAsTum) {
  test::TempDir dir;
  const auto path = dir / "trajectory.txt";
  io::LiveTrajectoryWriter writer(path, "written as the run goes", /*flush_every_s=*/1e9);
  publish::FrameReport r;
  for (int i = 0; i < 5; ++i) {
    r.timestamp_s = 0.1 * i;
    r.T_w_c = geometry::SE3(geometry::SO3::exp(Eigen::Vector3d(0.01 * i, 0, 0)), Eigen::Vector3d(i, 2, 3));
    writer.onFrame(r);
  }
  r.timestamp_s = 0.4;  // a repeated timestamp is left out (TUM files are strictly increasing)
  writer.onFrame(r);
  // Nothing but the header before a flush; a key-frame flushes.
  EXPECT_TRUE(io::readTrajectoryTum(path).empty());
  writer.onKeyframe(publish::KeyframeReport{});
  const data::Trajectory t = io::readTrajectoryTum(path);
  ASSERT_EQ(t.size(), 5u);
  EXPECT_NEAR(t[3].T_w_c.translation().x(), 3.0, 1e-9);
  EXPECT_EQ(writer.close(), "");
  writer.onFrame(r);  // after close: ignored
  EXPECT_EQ(io::readTrajectoryTum(path).size(), 5u);
}
}  // namespace cnnslam
