#include <gtest/gtest.h>

#include <fstream>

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
