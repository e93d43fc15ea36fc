#pragma once
// A small bundle adjustment over a window of key-frames (ORB-SLAM's local mapping, kept small; the paper has
// none): key-frame poses and the depths of feature points seen by two or more of them, by reprojection error
// (Huber), each point's depth also held to a prior (the network's, in the window's units) so that the window
// keeps a scale of its own. Direct tracking against CNN depth bends the relative poses of the key-frames (the
// depth is 20-30% off at most pixels); points triangulated by several views are not bent that way.
// Points are parametrised by the log of their depth along the host key-frame's ray, so they stay in front.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cnnslam/geometry/se3.h"

namespace cnnslam::optimize {

struct BundleKeyframe {
  geometry::SE3 T_w_c;  // camera to world (the window's units)
  bool fixed = false;   // at least one should be: it anchors position and orientation
};

struct BundlePoint {
  int host = 0;                 // index of the key-frame whose ray it lies on
  Eigen::Vector2d xn_host;      // normalised image coordinates in the host ((u - cx) / fx, (v - cy) / fy)
  double depth_prior = 0;       // > 0: its depth along the host's z axis, as the network has it (window units)
  double depth = 0;             // the estimate (start: the prior)
  double sigma_log_depth = 0;   // > 0: the prior's own sigma in log depth (else BundleSettings::sigma_log_depth)
};

struct BundleObservation {
  int point = 0, keyframe = 0;  // indices into the point and key-frame lists; never the point's host
  Eigen::Vector2d xn;           // normalised image coordinates
};

struct BundleSettings {
  double focal_px = 500;        // of the images the observations come from (pixel errors are in these)
  double sigma_px = 1.0;
  double huber_px = 2.0;
  double sigma_log_depth = 0.3; // the network's depth: 20-30% off at most pixels
  double outlier_px = 4.0;      // observations further off than this after a first solve are dropped
  int max_iterations = 8;       // the first solve's (the second's half); 7-Scenes gains nothing from 15
  double function_tolerance = 1e-4;  // relative cost change that ends a solve (Ceres' default 1e-6)
  bool covariance = true;       // the key-frame poses' covariance (BundleResult::pose_covariance)
};

struct BundleResult {
  bool usable = false;
  std::vector<geometry::SE3> T_w_c;  // per key-frame
  std::vector<double> depth;         // per point (0 where it lost all its observations)
  std::vector<bool> inlier;          // per observation, after the second solve
  int inliers = 0;
  double initial_rms_px = 0, final_rms_px = 0;  // over the inlier observations
  // The key-frame poses' joint covariance (6 rows a key-frame: Ceres' quaternion tangent, then the
  // translation; zero for fixed ones), scaled by the measured reprojection variance where it exceeds
  // sigma_px^2; empty when it could not be computed (see relativePoseCovariance()).
  Eigen::MatrixXd pose_covariance;
  std::string message;
};

// Throws cnnslam::Error for indices out of range, a point observed by its host, or a non-positive prior.
BundleResult bundleAdjust(const std::vector<BundleKeyframe>& keyframes, const std::vector<BundlePoint>& points,
                          const std::vector<BundleObservation>& observations, const BundleSettings& settings = {});

// The covariance of key-frame k's pose relative to j's, T_j_k = T_w_j^-1 T_w_k, in a pose graph edge's
// residual coordinates (optimize/pose_graph.h): [translation in j's frame (window units); rotation perturbing
// R_j_k on the right (rad)]. Empty when the result has no covariance.
std::optional<Eigen::Matrix<double, 6, 6>> relativePoseCovariance(const BundleResult& result, int j, int k);

}  // namespace cnnslam::optimize
