#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "cnnslam/eval/plot_svg.h"
#include "cnnslam/util/error.h"
#include "eval_test_util.h"
#include "test_support.h"

namespace cnnslam::eval {
namespace {
using testing::makeLoop;

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto pos = s.find(what); pos != std::string::npos; pos = s.find(what, pos + 1)) ++n;
  return n;
}

TEST(PlotSvg, TopViewPicksTheAxesOfLargestExtent) {
  // makeLoop moves in x (3 m) and z (2 m), little in y.
  EXPECT_EQ(topViewAxes(makeLoop(100)), (std::pair<int, int>{0, 2}));
  data::Trajectory vertical;
  for (int i = 0; i < 10; ++i)
    vertical.push_back({i * 0.1, geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.01 * i, i, 0.5 * i))});
  EXPECT_EQ(topViewAxes(vertical), (std::pair<int, int>{1, 2}));
}

TEST(PlotSvg, HasBothTrajectoriesAxesAndColourBar) {
  const auto gt = makeLoop(100);
  auto est = gt;
  for (std::size_t i = 0; i < est.size(); ++i) est[i].T_w_c.translation().x() += 0.001 * i;
  const AteResult ate = computeAte(gt, est, {Alignment::SE3});
  const std::string svg = trajectoryPlotSvg(ate, gt, "ATE <se3> & test");
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("x [m]"), std::string::npos);
  EXPECT_NE(svg.find("z [m]"), std::string::npos);
  EXPECT_NE(svg.find("error [m]"), std::string::npos);
  EXPECT_NE(svg.find("ATE &lt;se3&gt; &amp; test"), std::string::npos);
  EXPECT_EQ(count(svg, "<polyline"), 1u);  // ground truth
  EXPECT_GE(count(svg, "<line "), 99u);    // estimate segments (plus grid)
  EXPECT_NE(svg.find("linearGradient"), std::string::npos);
  EXPECT_EQ(svg.find("nan"), std::string::npos);
}

TEST(PlotSvg, TheEstimateAloneWithoutGroundTruth) {
  const std::string svg = trajectoryPlotSvg(makeLoop(100), "run without ground truth");
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("x [m]"), std::string::npos);
  EXPECT_NE(svg.find("z [m]"), std::string::npos) << "the view follows the estimate's extent";
  EXPECT_NE(svg.find("no ground truth"), std::string::npos);
  EXPECT_EQ(svg.find("linearGradient"), std::string::npos) << "no errors, no colour bar";
  EXPECT_GE(count(svg, "<line "), 99u);
  EXPECT_EQ(svg.find("nan"), std::string::npos);
}

TEST(PlotSvg, WritesAtomicallyAndRejectsMissingFolder) {
  const auto gt = makeLoop(20);
  const AteResult ate = computeAte(gt, gt, {Alignment::None});
  cnnslam::test::TempDir dir;
  const auto path = dir / "plot.svg";
  writeTrajectoryPlotSvg(path, ate, gt, "t");
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_NE(ss.str().find("</svg>"), std::string::npos);
  try {
    writeTrajectoryPlotSvg(dir / "no_such_folder" / "plot.svg", ate, gt, "t");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_folder"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cnnslam::eval
