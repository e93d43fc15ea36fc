#pragma once
// Synthetic trajectories for the evaluation tests.
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "cnnslam/data/trajectory.h"

namespace cnnslam::eval::testing {

// A camera on a wobbly loop (metres), turning as it goes, sampled at `rate_hz` from t0_s.
inline data::Trajectory makeLoop(int n, double rate_hz = 30.0, double t0_s = 100.0) {
  data::Trajectory traj;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / n * 2.0 * M_PI;
    const Eigen::Vector3d t(1.5 * std::cos(s) + 0.2, 0.3 * std::sin(3 * s) - 0.1, 1.0 * std::sin(s) + 0.5);
    const Eigen::Quaterniond q = Eigen::AngleAxisd(s, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(0.2 * std::sin(2 * s), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(0.1 * std::cos(5 * s), Eigen::Vector3d::UnitZ());
    traj.push_back({t0_s + i / rate_hz, geometry::SE3(q, t)});
  }
  return traj;
}

// Every pose mapped by a fixed world change: T_w'_c = S * T_w_c (positions scaled by `scale` too).
inline data::Trajectory transformed(const data::Trajectory& in, const Eigen::Quaterniond& q, const Eigen::Vector3d& t,
                                    double scale = 1.0) {
  data::Trajectory out = in;
  for (auto& p : out) p.T_w_c = geometry::SE3(q * p.T_w_c.quaternion(), scale * (q * p.T_w_c.translation()) + t);
  return out;
}

}  // namespace cnnslam::eval::testing
