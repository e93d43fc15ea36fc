// The key-frame pose graph: a loop edge removes drift (rigid and scale), a planted wrong edge does not make
// the trajectory worse than the odometry alone, fixed nodes stay, and bad edges are clear errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "cnnslam/optimize/pose_graph.h"
#include "cnnslam/util/error.h"

using namespace cnnslam;
using geometry::Sim3;
using geometry::SO3;

namespace {

// Key-frames on a circle of radius 1 m looking inwards: a loop.
std::vector<Sim3> truth(int n) {
  std::vector<Sim3> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    poses.emplace_back(SO3::exp(Eigen::Vector3d(0, -a, 0)), Eigen::Vector3d(std::sin(a), 0, std::cos(a)), 1.0);
  }
  return poses;
}

double rmse(const optimize::PoseGraph& g, const std::vector<Sim3>& gt) {
  double sum = 0;
  for (int i = 0; i < static_cast<int>(gt.size()); ++i)
    sum += (g.pose(i).translation() - gt[static_cast<size_t>(i)].translation()).squaredNorm();
  return std::sqrt(sum / static_cast<double>(gt.size()));
}

// Odometry with a rotation error and a scale drift per step; the graph starts from its chained poses.
struct Drifted {
  optimize::PoseGraph graph;
  std::vector<Sim3> gt;
  double initial_rmse = 0;
};
Drifted build(int n, double scale_drift, double yaw_error, bool loop) {
  Drifted d;
  d.gt = truth(n);
  std::vector<optimize::PoseGraphEdge> odo;
  for (int i = 0; i + 1 < n; ++i) {
    optimize::PoseGraphEdge e;
    e.from = i;
    e.to = i + 1;
    const Sim3 rel = d.gt[static_cast<size_t>(i)].inverse() * d.gt[static_cast<size_t>(i + 1)];
    e.S_from_to = Sim3(SO3::exp(Eigen::Vector3d(0, yaw_error, 0)) * rel.so3(), rel.translation() * scale_drift,
                       scale_drift);
    odo.push_back(e);
  }
  Sim3 chained = d.gt[0];
  d.graph.addNode(0, chained, true);
  for (int i = 1; i < n; ++i) {
    chained = chained * odo[static_cast<size_t>(i - 1)].S_from_to;
    d.graph.addNode(i, chained);
  }
  for (const auto& e : odo) d.graph.addEdge(e);
  if (loop) {
    optimize::PoseGraphEdge e;  // the last key-frame seen again from the first, measured exactly
    e.from = n - 1;
    e.to = 0;
    e.S_from_to = d.gt[static_cast<size_t>(n - 1)].inverse() * d.gt[0];
    e.sigma_translation = e.sigma_rotation = e.sigma_log_scale = 0.001;
    e.removable = true;
    d.graph.addEdge(e);
  }
  d.initial_rmse = rmse(d.graph, d.gt);
  return d;
}

}  // namespace

TEST(PoseGraph, ALoopEdgeRemovesRotationAndScaleDrift) {
  Drifted d = build(24, 1.02, 0.01, true);
  ASSERT_GT(d.initial_rmse, 0.2) << "the chained odometry drifts";
  const auto r = d.graph.optimise();
  ASSERT_TRUE(r.usable) << r.message;
  EXPECT_LT(r.final_cost, r.initial_cost);
  const double after = rmse(d.graph, d.gt);
  std::printf("loop closure: position RMSE %.3f m chained, %.4f m optimised\n", d.initial_rmse, after);
  EXPECT_LT(after, 0.3 * d.initial_rmse) << "before " << d.initial_rmse << " m, after " << after << " m";
  EXPECT_EQ(r.rejected_edges, 0) << "the true loop edge is kept";
  EXPECT_NEAR(d.graph.pose(0).translation().x(), d.gt[0].translation().x(), 1e-12) << "the fixed node stays";
}

TEST(PoseGraph, WithoutScaleTheGraphMovesOnlyTheRigidPart) {
  Drifted d = build(24, 1.02, 0.01, true);
  optimize::PoseGraphSettings s;
  s.optimise_scale = false;
  const double s5 = d.graph.pose(5).scale();
  ASSERT_TRUE(d.graph.optimise(s).usable);
  EXPECT_DOUBLE_EQ(d.graph.pose(5).scale(), s5);
}

TEST(PoseGraph, APlantedWrongEdgeDoesNotDegradeTheTrajectory) {
  // Good odometry (small noise), plus one wrong "loop" edge claiming key-frames 3 and 15 are 2 m apart the
  // wrong way: the robust loss must keep the result about as good as the odometry alone.
  Drifted d = build(24, 1.0, 0.0, false);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.002);
  optimize::PoseGraphEdge bad;
  bad.from = 3;
  bad.to = 15;
  const Sim3 rel = d.gt[3].inverse() * d.gt[15];
  bad.S_from_to = Sim3(rel.so3(), rel.translation() + Eigen::Vector3d(2.0, 0.5, -1.0), 1.0);
  bad.removable = true;
  d.graph.addEdge(bad);
  const double before = rmse(d.graph, d.gt);
  const auto r = d.graph.optimise();
  ASSERT_TRUE(r.usable);
  EXPECT_EQ(r.rejected_edges, 1);
  const double after = rmse(d.graph, d.gt);
  EXPECT_LT(after, before + 0.01) << "before " << before << " m, after " << after << " m";
  // Without the rejection the same edge pulls the loop apart: the check above has teeth.
  Drifted plain = build(24, 1.0, 0.0, false);
  plain.graph.addEdge(bad);
  optimize::PoseGraphSettings s;
  s.max_rejections = 0;
  ASSERT_TRUE(plain.graph.optimise(s).usable);
  EXPECT_GT(rmse(plain.graph, plain.gt), after + 0.1);
}

TEST(PoseGraph, ATrueLoopEdgeIsKeptWhileAWrongOneIsRejected) {
  Drifted d = build(24, 1.02, 0.01, true);  // drift plus an exact loop edge
  optimize::PoseGraphEdge bad;
  bad.from = 3;
  bad.to = 15;
  const Sim3 rel = d.gt[3].inverse() * d.gt[15];
  bad.S_from_to = Sim3(rel.so3(), rel.translation() + Eigen::Vector3d(1.5, 0, 0), 1.0);
  bad.removable = true;
  d.graph.addEdge(bad);
  const auto r = d.graph.optimise();
  ASSERT_TRUE(r.usable);
  EXPECT_EQ(r.rejected_edges, 1);
  EXPECT_LT(rmse(d.graph, d.gt), 0.3 * d.initial_rmse);
}

TEST(PoseGraph, AMeasuredInformationWeighsEachDirectionAsItSays) {
  // Two measurements of one relative pose: one sure of x and not of y, the other the other way round.
  optimize::PoseGraph g;
  g.addNode(0, Sim3(), true);
  g.addNode(1, Sim3(SO3(), Eigen::Vector3d(0.5, 0.5, 0), 1.0));
  auto edge = [](const Eigen::Vector3d& t, const Eigen::Vector3d& info_t) {
    optimize::PoseGraphEdge e;
    e.from = 0;
    e.to = 1;
    e.S_from_to = Sim3(SO3(), t, 1.0);
    Eigen::Matrix<double, 6, 6> I = Eigen::Matrix<double, 6, 6>::Zero();
    I.diagonal() << info_t, Eigen::Vector3d::Constant(1e6);
    e.information = I;
    return e;
  };
  g.addEdge(edge(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1e6, 1, 1e6)));
  g.addEdge(edge(Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 1e6, 1e6)));
  ASSERT_TRUE(g.optimise().usable);
  EXPECT_LT((g.pose(1).translation() - Eigen::Vector3d(1, 1, 0)).norm(), 1e-3) << g.pose(1).translation().transpose();

  // The same information as sigmas gives the same solution as the sigmas.
  optimize::PoseGraph a, b;
  for (optimize::PoseGraph* p : {&a, &b}) {
    p->addNode(0, Sim3(), true);
    p->addNode(1, Sim3());
  }
  optimize::PoseGraphEdge e1, e2;
  e1.from = e2.from = 0;
  e1.to = e2.to = 1;
  e1.S_from_to = Sim3(SO3::exp(Eigen::Vector3d(0.1, 0, 0)), Eigen::Vector3d(1, 0, 0), 1.0);
  e2.S_from_to = Sim3(SO3::exp(Eigen::Vector3d(0, 0.1, 0)), Eigen::Vector3d(0, 1, 0), 1.0);
  e1.sigma_translation = 0.1;
  e1.sigma_rotation = 0.05;
  e2.sigma_translation = 0.2;
  e2.sigma_rotation = 0.02;
  a.addEdge(e1);
  a.addEdge(e2);
  for (optimize::PoseGraphEdge e : {e1, e2}) {
    Eigen::Matrix<double, 6, 6> I = Eigen::Matrix<double, 6, 6>::Zero();
    I.diagonal() << Eigen::Vector3d::Constant(1 / (e.sigma_translation * e.sigma_translation)),
        Eigen::Vector3d::Constant(1 / (e.sigma_rotation * e.sigma_rotation));
    e.information = I;
    e.sigma_translation = e.sigma_rotation = 123;  // not used
    b.addEdge(e);
  }
  ASSERT_TRUE(a.optimise().usable);
  ASSERT_TRUE(b.optimise().usable);
  EXPECT_LT((a.pose(1).translation() - b.pose(1).translation()).norm(), 1e-9);
  EXPECT_LT((a.pose(1).so3().inverse() * b.pose(1).so3()).log().norm(), 1e-9);
}

TEST(PoseGraph, BadEdgesAreClearErrors) {
  optimize::PoseGraph g;
  g.addNode(0, Sim3(), true);
  optimize::PoseGraphEdge e;
  e.from = 0;
  e.to = 7;
  EXPECT_THROW(g.addEdge(e), Error);
  g.addNode(7, Sim3());
  e.sigma_rotation = 0;
  EXPECT_THROW(g.addEdge(e), Error);
  e.sigma_rotation = 0.01;
  Eigen::Matrix<double, 6, 6> I = Eigen::Matrix<double, 6, 6>::Identity();
  I(5, 5) = -1;  // not positive definite
  e.information = I;
  EXPECT_THROW(g.addEdge(e), Error);
  I(5, 5) = 1;
  I(0, 1) = 0.5;  // not symmetric
  e.information = I;
  EXPECT_THROW(g.addEdge(e), Error);
  EXPECT_THROW(g.pose(3), Error);
  EXPECT_TRUE(g.optimise().usable) << "no edges: nothing to do";
}
