#ifndef SPDLOG_ACTIVE_LEVEL
#define SPDLOG_ACTIVE_LEVEL SPDLOG_LEVEL_TRACE
#endif
#include "cnnslam/tracking/direct_tracker.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>
#include <spdlog/spdlog.h>

namespace cnnslam::tracking {


void DirectTracker::evaluate(const LevelPoints& pts, const image::PyramidLevel& cur, const LevelIntrinsics& K,
                             const Eigen::Matrix3f& R, const Eigen::Vector3f& t, float a, float b,
                             Normal& out, const OcclusionMask* occlusion, int level) const {
  out.H.setZero();
  out.g.setZero();
  out.cost = out.sq_res = out.weight_sum = 0;
  out.inside = out.good = out.depth_used = out.masked = 0;
  const float gain = std::exp(a);
  const float sigma_i2 = settings_.image_noise_sigma * settings_.image_noise_sigma;
  const float k = settings_.huber_k;
  const bool with_depth = settings_.depth_residual && !cur.depth_m.empty();
  const int min_run = settings_.occlusion_frames;
  // The level's runs where its mask is used and masks a point, looked up once for the whole loop.
  const cv::Mat* runs = occlusion && min_run > 0 ? occlusion->levelRuns(level) : nullptr;
  if (runs && occlusion->masked[static_cast<size_t>(level)] == 0) runs = nullptr;
  // Accumulate in float blocks of points, then into double, for speed without losing precision.
  Eigen::Matrix<float, 8, 8> Hf = Eigen::Matrix<float, 8, 8>::Zero();
  Eigen::Matrix<float, 8, 1> gf = Eigen::Matrix<float, 8, 1>::Zero();
  int in_block = 0;
  const size_t n = pts.size();
  for (size_t i = 0; i < n; ++i) {
    WarpResidual wr;
    if (!warpResidual(pts.p_ref[i], pts.intensity[i], cur, K, R, t, gain, b, wr)) continue;
    ++out.inside;
    const float r = wr.r;
    const float var = residualVariance(wr, pts.inv_depth_var[i], sigma_i2);
    const float inv_sigma = 1.0f / std::sqrt(var);
    const float rn = std::abs(r) * inv_sigma;
    const float huber_w = rn <= k ? 1.0f : k / rn;
    const float w = huber_w / var;
    out.sq_res += huber_w * r * r;
    out.weight_sum += huber_w;
    if (huber_w > 0.5f) ++out.good;
    // A masked point is left out of the estimate only: the quality figures above still see it, so that
    // masking can never make a wrong alignment look good.
    if (runs && OcclusionMask::masks(*runs, pts.uv[i], min_run)) {
      ++out.masked;
      continue;
    }
    out.cost += rn <= k ? 0.5 * rn * rn : k * (rn - 0.5 * k);
    const Eigen::Matrix<float, 8, 1>& J = wr.J;
    Hf.noalias() += (w * J) * J.transpose();
    gf.noalias() += (w * r) * J;
    DepthResidual dr;
    if (with_depth && depthResidualAt(wr.pc, wr.iz, wr.u, wr.v, cur, K, dr)) {
      const float z_ref = pts.p_ref[i].z();
      const float var_z = pts.inv_depth_var[i] * (dr.z_cur * dr.z_cur * dr.z_cur * dr.z_cur + z_ref * z_ref * z_ref * z_ref);
      const float rz = std::abs(dr.r) / std::sqrt(var_z);
      const float wz = (rz <= k ? 1.0f : k / rz) / var_z;
      out.cost += rz <= k ? 0.5 * rz * rz : k * (rz - 0.5 * k);
      ++out.depth_used;
      Hf.topLeftCorner<6, 6>().noalias() += (wz * dr.J) * dr.J.transpose();
      gf.head<6>().noalias() += (wz * dr.r) * dr.J;
    }
    if (++in_block == 256) {
      out.H += Hf.cast<double>();
      out.g += gf.cast<double>();
      Hf.setZero();
      gf.setZero();
      in_block = 0;
    }
  }
  out.H += Hf.cast<double>();
  out.g += gf.cast<double>();
}

TrackingResult DirectTracker::track(const ReferenceFrame& reference, const image::Pyramid& current,
                                    const geometry::SE3& T_cur_ref_init, float a_init, float b_init,
                                    float typical_rms, int finest_level, bool rotation_only,
                                    const OcclusionMask* occlusion) {
  TrackingResult result;
  result.T_cur_ref = T_cur_ref_init;
  result.brightness_a = a_init;
  result.brightness_b = b_init;
  if (reference.numLevels() == 0 || reference.camera().width() != current.width() ||
      reference.camera().height() != current.height()) {
    result.failure = "frame size differs from the key-frame";
    return result;
  }
  const int levels = std::min(reference.numLevels(), current.numLevels());
  geometry::SE3 T = T_cur_ref_init;
  double a = settings_.estimate_brightness ? a_init : 0.0, b = settings_.estimate_brightness ? b_init : 0.0;
  Normal normal, trial;
  for (int lvl = levels - 1; lvl >= finest_level; --lvl) {
    const LevelPoints& pts = reference.level(lvl);
    if (pts.size() < 10) continue;
    const image::PyramidLevel& cur = current.level(lvl);
    const LevelIntrinsics K = levelIntrinsics(reference.camera(), lvl);
    auto eval = [&](const geometry::SE3& pose, double aa, double bb, Normal& out) {
      evaluate(pts, cur, K, pose.rotationMatrix().cast<float>(), pose.translation().cast<float>(),
               static_cast<float>(aa), static_cast<float>(bb), out, occlusion, lvl);
      // A weak Gaussian prior keeps (a, b) near 0 where the data cannot tell them from the pose.
      if (settings_.estimate_brightness) {
        const double wa = 1.0 / (settings_.brightness_sigma_a * settings_.brightness_sigma_a);
        const double wb = 1.0 / (settings_.brightness_sigma_b * settings_.brightness_sigma_b);
        out.H(6, 6) += wa;
        out.H(7, 7) += wb;
        out.g(6) += wa * aa;
        out.g(7) += wb * bb;
        out.cost += 0.5 * (wa * aa * aa + wb * bb * bb);
      }
    };
    eval(T, a, b, normal);
    double lambda = settings_.lambda_initial;
    int it = 0;
    const int max_it = settings_.max_iterations[static_cast<size_t>(std::min(lvl, 5))];
    for (; it < max_it; ++it) {
      if (normal.good < 6) break;
      Eigen::Matrix<double, 8, 8> A = normal.H;
      for (int d = 0; d < 8; ++d) A(d, d) *= 1.0 + lambda;
      Eigen::Matrix<double, 8, 1> g = normal.g;
      if (rotation_only) {
        // Hold translation and brightness: their rows and columns become the identity, their gradient zero,
        // so their step is zero and the rest is the rotation's own solve.
        for (const int d : {0, 1, 2, 6, 7}) {
          A.row(d).setZero();
          A.col(d).setZero();
          A(d, d) = 1;
          g(d) = 0;
        }
      }
      Eigen::Matrix<double, 8, 1> delta = Eigen::Matrix<double, 8, 1>::Zero();
      if (settings_.estimate_brightness)
        delta = -A.ldlt().solve(g);
      else
        delta.head<6>() = -A.topLeftCorner<6, 6>().ldlt().solve(g.head<6>());
      if (!delta.allFinite()) break;
      const geometry::SE3 T_new = geometry::SE3::exp(delta.head<6>()) * T;
      const double a_new = settings_.estimate_brightness ? a + delta(6) : 0.0;
      const double b_new = settings_.estimate_brightness ? b + delta(7) : 0.0;
      eval(T_new, a_new, b_new, trial);
      // Compare mean costs so a step that pushes points out of view (or off the known depth) is not rewarded.
      const double old_mean = normal.cost / std::max(1, normal.inside - normal.masked + normal.depth_used);
      const double new_mean = trial.cost / std::max(1, trial.inside - trial.masked + trial.depth_used);
      if (new_mean <= old_mean && trial.inside >= normal.inside / 2) {
        T = T_new;
        a = a_new;
        b = b_new;
        std::swap(normal, trial);
        lambda = lambda <= 0.0 ? 0.0 : lambda * 0.5;
        if (delta.head<6>().norm() < settings_.convergence_eps) {
          ++it;
          break;
        }
      } else {
        lambda = lambda <= 0.0 ? 1e-4 : lambda * 10.0;
        if (lambda > 1e4) {
          ++it;
          break;
        }
      }
    }
    result.iterations[static_cast<size_t>(lvl)] = it;
    SPDLOG_TRACE("track level {}: {} points, {} it, inside {}, good {}, mean cost {:.3f}, t [{:.4f} {:.4f} {:.4f}] "
                 "rot {:.3f} deg, a {:.4f} b {:.3f}", lvl, pts.size(), it, normal.inside, normal.good,
                 normal.cost / std::max(1, normal.inside), T.translation().x(), T.translation().y(),
                 T.translation().z(), T.so3().log().norm() * 57.2958, a, b);
    if (lvl == finest_level) {
      result.points_used = normal.inside;
      result.usable_share = pts.size() ? static_cast<float>(normal.good) / static_cast<float>(pts.size()) : 0.0f;
      result.inside_share = pts.size() ? static_cast<float>(normal.inside) / static_cast<float>(pts.size()) : 0.0f;
      result.residual_rms =
          normal.weight_sum > 0 ? static_cast<float>(std::sqrt(normal.sq_res / normal.weight_sum)) : 1e9f;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(normal.H.topLeftCorner<6, 6>());
      const auto ev = es.eigenvalues();
      result.hessian_condition = ev(5) > 0 ? std::max(0.0, ev(0)) / ev(5) : 0.0;
    }
  }
  result.T_cur_ref = T;
  result.brightness_a = static_cast<float>(a);
  result.brightness_b = static_cast<float>(b);
  if (!T.translation().allFinite() || !T.quaternion().coeffs().allFinite()) {
    result.T_cur_ref = T_cur_ref_init;
    result.failure = "diverged";
  } else if (result.usable_share < settings_.min_usable_share) {
    result.failure = "too few usable pixels";
  } else if (result.residual_rms > settings_.max_residual_rms) {
    result.failure = kResidualTooLarge;
  } else if (typical_rms > 0 &&
             result.residual_rms > settings_.max_residual_ratio *
                                       std::max(typical_rms, 2.0f * settings_.image_noise_sigma)) {
    // The floor: right after a key-frame residuals are tiny whatever the depth quality, and a good
    // alignment of two noisy images has rms of about sqrt(2) sigma_I anyway.
    result.failure = kResidualMuchLargerThanRecent;
  } else if (result.hessian_condition < settings_.min_hessian_condition) {
    result.failure = "motion not observable (ill-conditioned)";
  } else {
    result.ok = true;
  }
  return result;
}

void DirectTracker::updateOcclusion(const ReferenceFrame& reference, const image::Pyramid& current,
                                    const TrackingResult& r, OcclusionMask& occlusion) const {
  if (settings_.occlusion_frames <= 0 || reference.numLevels() == 0 ||
      reference.camera().width() != current.width() || reference.camera().height() != current.height())
    return;
  const int levels = std::min(reference.numLevels(), current.numLevels());
  const size_t n_levels = static_cast<size_t>(levels);
  if (occlusion.runs.size() != n_levels) {
    occlusion.runs.assign(n_levels, cv::Mat());
    occlusion.masked.assign(n_levels, 0);
    occlusion.active.assign(n_levels, false);
  }
  const Eigen::Matrix3f R = r.T_cur_ref.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = r.T_cur_ref.translation().cast<float>();
  const float gain = std::exp(r.brightness_a);
  const float sigma_i2 = settings_.image_noise_sigma * settings_.image_noise_sigma;
  const int min_run = settings_.occlusion_frames;
  for (int lvl = 0; lvl < levels; ++lvl) {
    const size_t l = static_cast<size_t>(lvl);
    const LevelPoints& pts = reference.level(lvl);
    const image::PyramidLevel& cur = current.level(lvl);
    const LevelIntrinsics K = levelIntrinsics(reference.camera(), lvl);
    // Runs are carried to a cleared image for the current points only: a pixel that lost its point when the
    // key-frame's points were selected again (after its depth was refined) keeps no run for a later one.
    const cv::Mat& runs = occlusion.runs[l];
    if (runs.rows != K.height || runs.cols != K.width) occlusion.runs[l] = cv::Mat::zeros(K.height, K.width, CV_8U);
    cv::Mat& next = occlusion.next;
    next.create(K.height, K.width, CV_8U);
    next.setTo(0);
    // Two passes: the frame's normalised residuals give its robust scale, then each point is judged by it.
    std::vector<float>& rn = occlusion.scratch;
    rn.assign(pts.size(), -1.0f);
    for (size_t i = 0; i < pts.size(); ++i) {
      WarpResidual wr;
      if (!warpResidual(pts.p_ref[i], pts.intensity[i], cur, K, R, t, gain, r.brightness_b, wr)) continue;
      const float var = residualVariance(wr, pts.inv_depth_var[i], sigma_i2);
      rn[i] = std::abs(wr.r) / std::sqrt(var);
    }
    std::vector<float>& inside = occlusion.sorted;
    inside.clear();
    for (float v : rn)
      if (v >= 0) inside.push_back(v);
    int masked = 0;
    if (inside.size() >= 10) {
      auto mid = inside.begin() + static_cast<std::ptrdiff_t>(inside.size() / 2);
      std::nth_element(inside.begin(), mid, inside.end());
      // The normalised residuals' own scale, at least the model's: 3 of it is an outlier.
      const float threshold = 3.0f * std::max(1.0f, 1.4826f * *mid);
      for (size_t i = 0; i < pts.size(); ++i) {
        const int y = static_cast<int>(pts.uv[i].y()), x = static_cast<int>(pts.uv[i].x());
        // Out of view: nothing measured, nothing kept (it is judged again when it is back in view).
        if (!(rn[i] > threshold)) continue;
        const uchar run = static_cast<uchar>(std::min(255, runs.at<uchar>(y, x) + 1));
        next.at<uchar>(y, x) = run;
        masked += run >= min_run;
      }
    }
    std::swap(occlusion.runs[l], next);
    occlusion.masked[l] = masked;
    // A backstop: with more than half the measured points beyond 3 robust sigmas the scale itself is theirs.
    occlusion.active[l] = 2 * masked <= static_cast<int>(inside.size());
  }
}

Eigen::Matrix<double, 6, 6> DirectTracker::poseInformation(const ReferenceFrame& reference,
                                                           const image::Pyramid& current,
                                                           const TrackingResult& r,
                                                           double relative_depth_sigma) const {
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  if (reference.numLevels() == 0 || current.numLevels() == 0 || reference.camera().width() != current.width() ||
      reference.camera().height() != current.height())
    return information;
  const LevelPoints& pts = reference.level(0);
  const image::PyramidLevel& cur = current.level(0);
  const LevelIntrinsics K = levelIntrinsics(reference.camera(), 0);
  const Eigen::Matrix3f R = r.T_cur_ref.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = r.T_cur_ref.translation().cast<float>();
  const float gain = std::exp(r.brightness_a);
  const float sigma_i2 = settings_.image_noise_sigma * settings_.image_noise_sigma;
  const int grid = std::max(1, settings_.depth_error_grid);
  // H: the estimate's normal matrix; noise: the image-noise part of the score's covariance; per cell, the
  // score's response to a depth error shared by the cell's points (one standard deviation).
  Eigen::Matrix<double, 8, 8> H = Eigen::Matrix<double, 8, 8>::Zero(), noise = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> g = Eigen::Matrix<double, 8, 1>::Zero();
  std::vector<Eigen::Matrix<double, 8, 1>> cell(static_cast<std::size_t>(grid * grid), Eigen::Matrix<double, 8, 1>::Zero());
  int used = 0;
  double chi2 = 0;  // the Huber-weighted squared residuals over their modelled variance
  for (std::size_t i = 0; i < pts.size(); ++i) {
    WarpResidual wr;
    if (!warpResidual(pts.p_ref[i], pts.intensity[i], cur, K, R, t, gain, r.brightness_b, wr)) continue;
    const double inv_depth_var = relative_depth_sigma >= 0
                                     ? relative_depth_sigma * relative_depth_sigma / (pts.p_ref[i].z() * pts.p_ref[i].z())
                                     : pts.inv_depth_var[i];
    const double var_depth = static_cast<double>(wr.dr_drho) * wr.dr_drho * inv_depth_var;
    const double var = 2.0 * sigma_i2 + var_depth;
    const double rn = std::abs(wr.r) / std::sqrt(var);
    const double w = (rn <= settings_.huber_k ? 1.0 : settings_.huber_k / rn) / var;
    const Eigen::Matrix<double, 8, 1> J = wr.J.cast<double>();
    H.noalias() += w * J * J.transpose();
    g.noalias() += (w * wr.r) * J;
    noise.noalias() += (w * w * 2.0 * sigma_i2) * J * J.transpose();
    // The point's cell, by where it lies in the key-frame's image.
    const Eigen::Vector3f& p = pts.p_ref[i];
    const double u = K.fx * p.x() / p.z() + K.cx, v = K.fy * p.y() / p.z() + K.cy;
    const int cx = std::clamp(static_cast<int>(u * grid / K.width), 0, grid - 1);
    const int cy = std::clamp(static_cast<int>(v * grid / K.height), 0, grid - 1);
    cell[static_cast<std::size_t>(cy * grid + cx)] += (w * std::sqrt(var_depth)) * J;
    chi2 += (rn <= settings_.huber_k ? 1.0 : settings_.huber_k / rn) * rn * rn;
    ++used;
  }
  if (used < 6) return information;
  if (settings_.estimate_brightness) {
    const double wa = 1.0 / (settings_.brightness_sigma_a * settings_.brightness_sigma_a);
    const double wb = 1.0 / (settings_.brightness_sigma_b * settings_.brightness_sigma_b);
    H(6, 6) += wa;
    H(7, 7) += wb;
    g(6) += wa * r.brightness_a;
    g(7) += wb * r.brightness_b;
  } else {
    for (int d = 6; d < 8; ++d) {  // held: decoupled unit rows
      H(d, d) = noise(d, d) = 1.0;
      g(d) = 0;
    }
  }
  Eigen::Matrix<double, 8, 8> M = noise;
  for (const auto& g : cell) M.noalias() += g * g.transpose();
  const Eigen::LDLT<Eigen::Matrix<double, 8, 8>> ldlt(H);
  if (ldlt.info() != Eigen::Success) return information;
  const Eigen::Matrix<double, 8, 8> H_inv = ldlt.solve(Eigen::Matrix<double, 8, 8>::Identity());
  // Residual variance weighting: residuals larger than modelled (blur, occlusion, a poor fit) say the pose
  // is less sure than the model alone.
  const double variance_factor = std::max(1.0, chi2 / used);
  Eigen::Matrix<double, 6, 6> C = variance_factor * (H_inv * M * H_inv).topLeftCorner<6, 6>();
  // A pose that is not the images' optimum (given, not tracked; or stopped early) is off by at least the
  // Gauss-Newton step that remains.
  const Eigen::Matrix<double, 6, 1> step = -(H_inv * g).head<6>();
  C.noalias() += step * step.transpose();
  C = (0.5 * (C + C.transpose())).eval();
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(C);
  if (!C.allFinite() || llt.info() != Eigen::Success) return information;
  information = llt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  return (0.5 * (information + information.transpose())).eval();
}

}  // namespace cnnslam::tracking
