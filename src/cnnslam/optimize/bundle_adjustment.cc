#include "cnnslam/optimize/bundle_adjustment.h"

#include <ceres/ceres.h>

#include <cmath>

#include <Eigen/Geometry>

#include "cnnslam/util/error.h"

namespace cnnslam::optimize {
namespace {

// Reprojection of a point hosted by key-frame h into key-frame o, in pixels over sigma:
//   X_h = [xn_h; 1] exp(log_depth),  X_o = q_o^-1 (q_h X_h + t_h - t_o),  r = f (X_o.xy / X_o.z - xn_o) / sigma.
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& xn_host, const Eigen::Vector2d& xn, double scale)
      : xn_host(xn_host), xn(xn), scale(scale) {}
  template <typename T>
  bool operator()(const T* qh_, const T* th_, const T* qo_, const T* to_, const T* log_depth, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qh(qh_), qo(qo_);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> th(th_), to(to_);
    const Eigen::Matrix<T, 3, 1> X_h = Eigen::Matrix<T, 3, 1>(T(xn_host.x()), T(xn_host.y()), T(1)) * ceres::exp(log_depth[0]);
    const Eigen::Matrix<T, 3, 1> X_o = qo.conjugate() * (qh * X_h + th - to);
    // Behind the camera (only while far off): a large residual pointing the right way, no division by ~0.
    const T z = X_o.z() > T(1e-6) ? X_o.z() : T(1e-6);
    r[0] = T(scale) * (X_o.x() / z - T(xn.x()));
    r[1] = T(scale) * (X_o.y() / z - T(xn.y()));
    return true;
  }
  Eigen::Vector2d xn_host, xn;
  double scale;  // focal / sigma
};

struct DepthPriorCost {
  DepthPriorCost(double log_prior, double weight) : log_prior(log_prior), weight(weight) {}
  template <typename T>
  bool operator()(const T* log_depth, T* r) const {
    r[0] = T(weight) * (log_depth[0] - T(log_prior));
    return true;
  }
  double log_prior, weight;
};

struct PoseBlock {
  Eigen::Vector4d q_xyzw;
  Eigen::Vector3d t;
};

geometry::SE3 toPose(const PoseBlock& b) {
  return geometry::SE3(Eigen::Quaterniond(b.q_xyzw[3], b.q_xyzw[0], b.q_xyzw[1], b.q_xyzw[2]), b.t);
}

// Pixel error of one observation at the current estimate.
double errorPx(const std::vector<PoseBlock>& poses, const std::vector<double>& log_depth,
               const std::vector<BundlePoint>& points, const BundleObservation& o, double focal_px) {
  const BundlePoint& p = points[static_cast<std::size_t>(o.point)];
  const geometry::SE3 T_w_h = toPose(poses[static_cast<std::size_t>(p.host)]);
  const geometry::SE3 T_w_o = toPose(poses[static_cast<std::size_t>(o.keyframe)]);
  const Eigen::Vector3d X_h = Eigen::Vector3d(p.xn_host.x(), p.xn_host.y(), 1.0) * std::exp(log_depth[static_cast<std::size_t>(o.point)]);
  const Eigen::Vector3d X_o = T_w_o.inverse() * (T_w_h * X_h);
  if (X_o.z() <= 1e-6) return 1e9;
  return focal_px * (X_o.head<2>() / X_o.z() - o.xn).norm();
}

// The free key-frame poses' joint covariance in the solver's tangent coordinates (6 per key-frame); empty
// when the solver cannot give it (a gauge left free, too few points).
Eigen::MatrixXd poseCovariance(ceres::Problem& problem, std::vector<PoseBlock>& poses,
                               const std::vector<BundleKeyframe>& keyframes) {
  const int nk = static_cast<int>(poses.size());
  std::vector<const double*> blocks;
  std::vector<int> slot;  // per block: its first row in the 6 nk matrix
  for (int k = 0; k < nk; ++k) {
    PoseBlock& b = poses[static_cast<std::size_t>(k)];
    if (keyframes[static_cast<std::size_t>(k)].fixed || !problem.HasParameterBlock(b.q_xyzw.data())) continue;
    blocks.push_back(b.q_xyzw.data());
    slot.push_back(6 * k);
    blocks.push_back(b.t.data());
    slot.push_back(6 * k + 3);
  }
  Eigen::MatrixXd out;
  if (blocks.empty()) return out;
  std::vector<std::pair<const double*, const double*>> pairs;
  for (std::size_t a = 0; a < blocks.size(); ++a)
    for (std::size_t b = a; b < blocks.size(); ++b) pairs.emplace_back(blocks[a], blocks[b]);
  ceres::Covariance::Options options;
  options.num_threads = 1;
  ceres::Covariance covariance(options);
  if (!covariance.Compute(pairs, &problem)) return out;
  out = Eigen::MatrixXd::Zero(6 * nk, 6 * nk);
  for (std::size_t a = 0; a < blocks.size(); ++a)
    for (std::size_t b = a; b < blocks.size(); ++b) {
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> c;
      if (!covariance.GetCovarianceBlockInTangentSpace(blocks[a], blocks[b], c.data())) return Eigen::MatrixXd();
      out.block<3, 3>(slot[a], slot[b]) = c;
      out.block<3, 3>(slot[b], slot[a]) = c.transpose();
    }
  return out;
}

}  // namespace

BundleResult bundleAdjust(const std::vector<BundleKeyframe>& keyframes, const std::vector<BundlePoint>& points,
                          const std::vector<BundleObservation>& observations, const BundleSettings& settings) {
  const int nk = static_cast<int>(keyframes.size()), np = static_cast<int>(points.size());
  for (const BundlePoint& p : points) {
    if (p.host < 0 || p.host >= nk) throw Error("bundle adjustment: a point's host is not one of the key-frames");
    if (!(p.depth_prior > 0) || !std::isfinite(p.depth_prior) || !(p.depth > 0) || !std::isfinite(p.depth))
      throw Error("bundle adjustment: a point's depth or depth prior is not positive");
    if (!(p.sigma_log_depth >= 0) || !std::isfinite(p.sigma_log_depth))
      throw Error("bundle adjustment: a point's depth prior sigma is negative or not finite");
  }
  for (const BundleObservation& o : observations) {
    if (o.point < 0 || o.point >= np || o.keyframe < 0 || o.keyframe >= nk)
      throw Error("bundle adjustment: an observation names a point or key-frame out of range");
    if (points[static_cast<std::size_t>(o.point)].host == o.keyframe)
      throw Error("bundle adjustment: a point is observed by its own host");
  }
  if (!(settings.focal_px > 0 && settings.sigma_px > 0 && settings.huber_px > 0 && settings.sigma_log_depth > 0))
    throw Error("bundle adjustment: focal, sigmas and Huber threshold must be positive");

  BundleResult result;
  std::vector<PoseBlock> poses(static_cast<std::size_t>(nk));
  for (int k = 0; k < nk; ++k) {
    const Eigen::Quaterniond q = keyframes[static_cast<std::size_t>(k)].T_w_c.quaternion();
    poses[static_cast<std::size_t>(k)] = {Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()),
                                          keyframes[static_cast<std::size_t>(k)].T_w_c.translation()};
  }
  std::vector<double> log_depth(static_cast<std::size_t>(np));
  for (int i = 0; i < np; ++i) log_depth[static_cast<std::size_t>(i)] = std::log(points[static_cast<std::size_t>(i)].depth);
  result.inlier.assign(observations.size(), true);

  auto rms = [&]() {
    double sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < observations.size(); ++i) {
      if (!result.inlier[i]) continue;
      const double e = errorPx(poses, log_depth, points, observations[i], settings.focal_px);
      sum += e * e;
      ++n;
    }
    return n ? std::sqrt(sum / n) : 0.0;
  };
  result.initial_rms_px = rms();

  // Two solves: the second without the observations the first left far off (wrong matches, moving things).
  for (int pass = 0; pass < 2; ++pass) {
    ceres::Problem problem;
    std::vector<bool> observed(static_cast<std::size_t>(np), false);
    for (std::size_t i = 0; i < observations.size(); ++i) {
      if (!result.inlier[i]) continue;
      const BundleObservation& o = observations[i];
      const BundlePoint& p = points[static_cast<std::size_t>(o.point)];
      PoseBlock& h = poses[static_cast<std::size_t>(p.host)];
      PoseBlock& c = poses[static_cast<std::size_t>(o.keyframe)];
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 4, 3, 4, 3, 1>(
          new ReprojectionCost(p.xn_host, o.xn, settings.focal_px / settings.sigma_px));
      problem.AddResidualBlock(cost, new ceres::HuberLoss(settings.huber_px / settings.sigma_px), h.q_xyzw.data(),
                               h.t.data(), c.q_xyzw.data(), c.t.data(), &log_depth[static_cast<std::size_t>(o.point)]);
      observed[static_cast<std::size_t>(o.point)] = true;
    }
    int used_points = 0;
    for (int i = 0; i < np; ++i) {
      if (!observed[static_cast<std::size_t>(i)]) continue;
      ++used_points;
      // The prior is robust too: a feature on a depth edge may carry the background's depth.
      const BundlePoint& bp = points[static_cast<std::size_t>(i)];
      const double sigma = bp.sigma_log_depth > 0 ? bp.sigma_log_depth : settings.sigma_log_depth;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DepthPriorCost, 1, 1>(
                                   new DepthPriorCost(std::log(bp.depth_prior), 1.0 / sigma)),
                               new ceres::HuberLoss(2.0), &log_depth[static_cast<std::size_t>(i)]);
    }
    if (used_points == 0) {
      result.message = "no observed points";
      break;
    }
    for (int k = 0; k < nk; ++k) {
      PoseBlock& b = poses[static_cast<std::size_t>(k)];
      if (!problem.HasParameterBlock(b.q_xyzw.data())) continue;
      problem.SetManifold(b.q_xyzw.data(), new ceres::EigenQuaternionManifold);
      if (keyframes[static_cast<std::size_t>(k)].fixed) {
        problem.SetParameterBlockConstant(b.q_xyzw.data());
        problem.SetParameterBlockConstant(b.t.data());
      }
    }
    ceres::Solver::Options options;
    // Few key-frames, many one-parameter points: the Schur complement is a small dense matrix.
    options.linear_solver_type = ceres::DENSE_SCHUR;
    // The second solve starts where the first ended, without its outliers: a few steps finish it.
    options.max_num_iterations = pass == 0 ? settings.max_iterations : std::max(1, settings.max_iterations / 2);
    options.function_tolerance = settings.function_tolerance;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      result.message = summary.message;
      result.usable = false;
      break;
    }
    result.usable = true;
    if (pass == 1 && settings.covariance) result.pose_covariance = poseCovariance(problem, poses, keyframes);
    if (pass == 0)
      for (std::size_t i = 0; i < observations.size(); ++i)
        result.inlier[i] = errorPx(poses, log_depth, points, observations[i], settings.focal_px) <= settings.outlier_px;
  }

  result.T_w_c.reserve(static_cast<std::size_t>(nk));
  for (const PoseBlock& b : poses) result.T_w_c.push_back(toPose(b));
  std::vector<bool> kept(static_cast<std::size_t>(np), false);
  result.inliers = 0;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    if (!result.inlier[i]) continue;
    kept[static_cast<std::size_t>(observations[i].point)] = true;
    ++result.inliers;
  }
  result.depth.resize(static_cast<std::size_t>(np));
  for (int i = 0; i < np; ++i)
    result.depth[static_cast<std::size_t>(i)] = kept[static_cast<std::size_t>(i)] ? std::exp(log_depth[static_cast<std::size_t>(i)]) : 0.0;
  result.final_rms_px = rms();
  // Residual variance weighting: where the reprojections scatter more than sigma_px, the poses are less sure.
  if (result.pose_covariance.size() > 0)
    result.pose_covariance *= std::max(1.0, result.final_rms_px * result.final_rms_px / (settings.sigma_px * settings.sigma_px));
  return result;
}

std::optional<Eigen::Matrix<double, 6, 6>> relativePoseCovariance(const BundleResult& result, int j, int k) {
  const int nk = static_cast<int>(result.T_w_c.size());
  if (j < 0 || k < 0 || j >= nk || k >= nk || j == k || result.pose_covariance.rows() != 6 * nk) return std::nullopt;
  // Numerical Jacobian of the edge residual [t_j_k; rotation] with respect to both poses' tangents (the
  // solver's own quaternion manifold), then J Sigma J^T.
  const ceres::EigenQuaternionManifold manifold;
  auto block = [](const geometry::SE3& T) {
    const Eigen::Quaterniond q = T.quaternion();
    return std::pair<Eigen::Vector4d, Eigen::Vector3d>(Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()), T.translation());
  };
  const auto [qj, tj] = block(result.T_w_c[static_cast<std::size_t>(j)]);
  const auto [qk, tk] = block(result.T_w_c[static_cast<std::size_t>(k)]);
  auto relative = [](const Eigen::Vector4d& qa, const Eigen::Vector3d& ta, const Eigen::Vector4d& qb,
                     const Eigen::Vector3d& tb) {
    const Eigen::Quaterniond a(qa[3], qa[0], qa[1], qa[2]), b(qb[3], qb[0], qb[1], qb[2]);
    return std::pair<Eigen::Quaterniond, Eigen::Vector3d>((a.conjugate() * b).normalized(), a.conjugate() * (tb - ta));
  };
  const auto [q0, t0] = relative(qj, tj, qk, tk);
  auto residual = [&](const Eigen::Vector4d& qa, const Eigen::Vector3d& ta, const Eigen::Vector4d& qb,
                      const Eigen::Vector3d& tb) {
    const auto [q, t] = relative(qa, ta, qb, tb);
    const Eigen::Quaterniond dq = q0.conjugate() * q;
    Eigen::Matrix<double, 6, 1> e;
    e << t - t0, (dq.w() < 0 ? -2.0 : 2.0) * dq.vec();
    return e;
  };
  constexpr double h = 1e-6;
  Eigen::Matrix<double, 6, 12> J;
  for (int d = 0; d < 12; ++d) {
    Eigen::Vector4d qa = qj, qb = qk;
    Eigen::Vector3d ta = tj, tb = tk;
    const int which = d / 6, c = d % 6;
    Eigen::Vector3d delta = Eigen::Vector3d::Zero();
    delta[c % 3] = h;
    if (c < 3) manifold.Plus(which == 0 ? qj.data() : qk.data(), delta.data(), which == 0 ? qa.data() : qb.data());
    else (which == 0 ? ta : tb) += delta;
    J.col(d) = residual(qa, ta, qb, tb) / h;
  }
  Eigen::Matrix<double, 12, 12> S;
  S << result.pose_covariance.block<6, 6>(6 * j, 6 * j), result.pose_covariance.block<6, 6>(6 * j, 6 * k),
      result.pose_covariance.block<6, 6>(6 * k, 6 * j), result.pose_covariance.block<6, 6>(6 * k, 6 * k);
  Eigen::Matrix<double, 6, 6> C = J * S * J.transpose();
  return 0.5 * (C + C.transpose());
}

}  // namespace cnnslam::optimize
