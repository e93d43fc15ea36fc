#pragma once
// A pose graph over key-frames (paper end of Sec. 3.3; LSD-SLAM's Sim(3) graph): nodes are key-frame poses,
// edges relative measurements between them (from tracking, or from aligning two key-frames that see the same
// place), optimised globally with Ceres. Poses are similarities, so scale drift of a relative-depth map can be
// corrected; with optimise_scale = false (a metric network) only the rigid part moves. Every edge has a robust
// (Huber) loss, and a loop edge that stays inconsistent with the rest is rejected and the graph solved again
// without it, so a wrong edge does not bend the trajectory.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cnnslam/geometry/sim3.h"

namespace cnnslam::optimize {

struct PoseGraphEdge {
  int from = 0, to = 0;
  geometry::Sim3 S_from_to;  // measured: maps `to`'s frame into `from`'s
  // Standard deviations of the measurement: translation (in `from`'s units), rotation (rad), log scale.
  double sigma_translation = 0.01, sigma_rotation = 0.01, sigma_log_scale = 0.01;
  // Where the measurement gives one: the information (inverse covariance) of its rigid part, in the edge's
  // residual coordinates [translation (`from`'s units, `from`'s frame); rotation (rad, perturbing
  // R_from_to on the right)]; it replaces sigma_translation and sigma_rotation (correlations included).
  std::optional<Eigen::Matrix<double, 6, 6>> information;
  // A loop or view-overlap edge, which may be wrong: rejected when, after optimisation, it stays further
  // than PoseGraphSettings::outlier_sigmas from the solution. Tracking edges (the backbone) are never removed.
  bool removable = false;
};

struct PoseGraphSettings {
  bool optimise_scale = true;
  double huber_delta = 2.0;      // Huber loss on the whitened residual norm (in sigmas)
  double outlier_sigmas = 10.0;  // a removable edge left further off than this is rejected (then re-solve)
  int max_rejections = 3;
  int max_iterations = 100;
};

struct PoseGraphResult {
  bool usable = false;  // the solver ended with a usable solution
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
  int rejected_edges = 0;  // removable edges found inconsistent with the rest, left out and removed from the graph
  std::string message;
};

class PoseGraph {
 public:
  // S_w_node maps the node's frame into the world. A fixed node anchors the gauge (at least one should be).
  void addNode(int id, const geometry::Sim3& S_w_node, bool fixed = false);
  // Throws cnnslam::Error for an edge to an unknown node or with a non-positive sigma.
  void addEdge(const PoseGraphEdge& edge);
  PoseGraphResult optimise(const PoseGraphSettings& settings = {});

  geometry::Sim3 pose(int id) const;
  bool hasNode(int id) const { return nodes_.count(id) > 0; }
  int numNodes() const { return static_cast<int>(nodes_.size()); }
  int numEdges() const { return static_cast<int>(edges_.size()); }

 private:
  struct Node {
    Eigen::Vector4d q_xyzw;  // Eigen's quaternion storage order, for EigenQuaternionManifold
    Eigen::Vector3d t;
    double log_s = 0;
    bool fixed = false;
  };
  std::map<int, Node> nodes_;
  std::vector<PoseGraphEdge> edges_;
  double solveOnce(const PoseGraphSettings& settings, const std::vector<bool>& active, PoseGraphResult& result);
  double whitenedError(const PoseGraphEdge& e) const;
};

}  // namespace cnnslam::optimize
