#include "cnnslam/optimize/pose_graph.h"

#include <ceres/ceres.h>

#include <Eigen/Geometry>

#include "cnnslam/util/error.h"

namespace cnnslam::optimize {
namespace {

// Residual of one edge: the measured S_ij against S_i^-1 S_j, whitened.
//   s_ij = s_j / s_i, R_ij = R_i^T R_j, t_ij = R_i^T (t_j - t_i) / s_i
//   e = [ t_ij - t_m ; 2 vec(q_m^-1 q_ij) ],  r = [ U e ; (log s_ij - log s_m) / sigma_s ]
// with U^T U the rigid part's information (diag(1/sigma_t^2, 1/sigma_r^2) without a measured one).
struct EdgeCost {
  explicit EdgeCost(const PoseGraphEdge& e)
      : q_m(e.S_from_to.so3().quaternion()),
        t_m(e.S_from_to.translation()),
        log_s_m(std::log(e.S_from_to.scale())),
        U(sqrtInformation(e)),
        w_s(1.0 / e.sigma_log_scale) {}

  static Eigen::Matrix<double, 6, 6> sqrtInformation(const PoseGraphEdge& e) {
    Eigen::Matrix<double, 6, 6> U = Eigen::Matrix<double, 6, 6>::Zero();
    if (e.information) return e.information->llt().matrixU();  // checked positive definite in addEdge
    U.diagonal() << Eigen::Vector3d::Constant(1.0 / e.sigma_translation), Eigen::Vector3d::Constant(1.0 / e.sigma_rotation);
    return U;
  }

  template <typename T>
  bool operator()(const T* qi_, const T* ti_, const T* lsi, const T* qj_, const T* tj_, const T* lsj,
                  T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qi(qi_), qj(qj_);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> ti(ti_), tj(tj_);
    const Eigen::Quaternion<T> qi_inv = qi.conjugate();
    const Eigen::Quaternion<T> q_ij = qi_inv * qj;
    const Eigen::Matrix<T, 3, 1> t_ij = (qi_inv * (tj - ti)) * ceres::exp(-lsi[0]);
    const Eigen::Quaternion<T> dq = q_m.template cast<T>().conjugate() * q_ij;
    Eigen::Matrix<T, 6, 1> e;
    for (int k = 0; k < 3; ++k) e[k] = t_ij[k] - T(t_m[k]);
    // The quaternion's sign is arbitrary: keep the residual on the short way round.
    const T sign = dq.w() < T(0) ? T(-2) : T(2);
    e[3] = sign * dq.x();
    e[4] = sign * dq.y();
    e[5] = sign * dq.z();
    const Eigen::Matrix<T, 6, 1> whitened = U.template cast<T>() * e;
    for (int k = 0; k < 6; ++k) r[k] = whitened[k];
    r[6] = T(w_s) * (lsj[0] - lsi[0] - T(log_s_m));
    return true;
  }

  Eigen::Quaterniond q_m;
  Eigen::Vector3d t_m;
  double log_s_m;
  Eigen::Matrix<double, 6, 6> U;
  double w_s;
};

}  // namespace

void PoseGraph::addNode(int id, const geometry::Sim3& S_w_node, bool fixed) {
  Node n;
  const Eigen::Quaterniond q = S_w_node.so3().quaternion();
  n.q_xyzw = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
  n.t = S_w_node.translation();
  n.log_s = std::log(S_w_node.scale());
  n.fixed = fixed;
  nodes_[id] = n;
}

void PoseGraph::addEdge(const PoseGraphEdge& edge) {
  if (!hasNode(edge.from) || !hasNode(edge.to))
    throw Error("pose graph: edge " + std::to_string(edge.from) + " -> " + std::to_string(edge.to) +
                " names a node that is not in the graph");
  if (!(edge.sigma_translation > 0 && edge.sigma_rotation > 0 && edge.sigma_log_scale > 0))
    throw Error("pose graph: edge " + std::to_string(edge.from) + " -> " + std::to_string(edge.to) +
                " has a non-positive sigma");
  if (edge.information) {
    const Eigen::Matrix<double, 6, 6>& I = *edge.information;
    if (!I.allFinite() || (I - I.transpose()).norm() > 1e-6 * I.norm() || I.llt().info() != Eigen::Success)
      throw Error("pose graph: edge " + std::to_string(edge.from) + " -> " + std::to_string(edge.to) +
                  " has an information matrix that is not symmetric positive definite");
  }
  edges_.push_back(edge);
}

double PoseGraph::solveOnce(const PoseGraphSettings& settings, const std::vector<bool>& active,
                            PoseGraphResult& result) {
  ceres::Problem problem;
  for (std::size_t k = 0; k < edges_.size(); ++k) {
    if (!active[k]) continue;
    const PoseGraphEdge& e = edges_[k];
    Node& a = nodes_.at(e.from);
    Node& b = nodes_.at(e.to);
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 7, 4, 3, 1, 4, 3, 1>(new EdgeCost(e));
    problem.AddResidualBlock(cost, new ceres::HuberLoss(settings.huber_delta), a.q_xyzw.data(), a.t.data(),
                             &a.log_s, b.q_xyzw.data(), b.t.data(), &b.log_s);
  }
  for (auto& [id, n] : nodes_) {
    if (!problem.HasParameterBlock(n.q_xyzw.data())) continue;
    problem.SetManifold(n.q_xyzw.data(), new ceres::EigenQuaternionManifold);
    if (n.fixed) {
      problem.SetParameterBlockConstant(n.q_xyzw.data());
      problem.SetParameterBlockConstant(n.t.data());
      problem.SetParameterBlockConstant(&n.log_s);
    } else if (!settings.optimise_scale) {
      problem.SetParameterBlockConstant(&n.log_s);
    }
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = settings.max_iterations;
  options.num_threads = 1;  // small problems; deterministic
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  result.usable = summary.IsSolutionUsable();
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.iterations += static_cast<int>(summary.iterations.size());
  result.message = summary.BriefReport();
  return summary.final_cost;
}

double PoseGraph::whitenedError(const PoseGraphEdge& e) const {
  const Node& a = nodes_.at(e.from);
  const Node& b = nodes_.at(e.to);
  double r[7];
  const EdgeCost cost(e);
  cost(a.q_xyzw.data(), a.t.data(), &a.log_s, b.q_xyzw.data(), b.t.data(), &b.log_s, r);
  return Eigen::Map<const Eigen::Matrix<double, 7, 1>>(r).norm();
}

PoseGraphResult PoseGraph::optimise(const PoseGraphSettings& settings) {
  PoseGraphResult result;
  if (edges_.empty()) {
    result.usable = true;
    result.message = "no edges";
    return result;
  }
  const std::map<int, Node> initial = nodes_;
  std::vector<bool> active(edges_.size(), true);
  for (int round = 0;; ++round) {
    solveOnce(settings, active, result);
    if (!result.usable || round >= settings.max_rejections) break;
    // The removable edge the solution agrees with least; if it is far off, it is wrong: leave it out and
    // solve again from the start, so it has not bent anything.
    int worst = -1;
    double worst_error = settings.outlier_sigmas;
    for (std::size_t k = 0; k < edges_.size(); ++k) {
      if (!active[k] || !edges_[k].removable) continue;
      const double err = whitenedError(edges_[k]);
      if (err > worst_error) {
        worst_error = err;
        worst = static_cast<int>(k);
      }
    }
    if (worst < 0) break;
    active[static_cast<std::size_t>(worst)] = false;
    ++result.rejected_edges;
    nodes_ = initial;
  }
  // A failed solve leaves the poses as they were, not at its last iterate.
  if (!result.usable) nodes_ = initial;
  // A rejected edge stays out: the next optimisation starts from a solution that already disagrees with it.
  if (result.usable && result.rejected_edges > 0) {
    std::vector<PoseGraphEdge> kept;
    for (std::size_t k = 0; k < edges_.size(); ++k)
      if (active[k]) kept.push_back(edges_[k]);
    edges_ = std::move(kept);
  }
  return result;
}

geometry::Sim3 PoseGraph::pose(int id) const {
  const auto it = nodes_.find(id);
  if (it == nodes_.end()) throw Error("pose graph: no node " + std::to_string(id));
  const Node& n = it->second;
  const Eigen::Quaterniond q(n.q_xyzw[3], n.q_xyzw[0], n.q_xyzw[1], n.q_xyzw[2]);
  return geometry::Sim3(geometry::SO3(q), n.t, std::exp(n.log_s));
}

}  // namespace cnnslam::optimize
