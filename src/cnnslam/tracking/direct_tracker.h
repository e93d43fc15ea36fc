#pragma once
// Frame-to-key-frame direct photometric tracking (paper Sec. 3.1, after LSD-SLAM): the SE(3) pose of the
// current frame relative to a key-frame minimising eq. (2), r = I_cur(w(p; T)) - (e^a I_ref(p) + b),
// over the key-frame's high-gradient pixels, by weighted Gauss-Newton with Levenberg-Marquardt damping,
// a Huber norm on the variance-normalised residual, and coarse-to-fine over the image pyramid.
// The residual variance is LSD-SLAM's: 2 sigma_I^2 + (dr/drho)^2 var(rho), the key-frame's inverse-depth
// uncertainty propagated through the warp. (a, b) is an affine brightness model (as DSO) with a weak prior.
#include <array>
#include <cmath>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cnnslam/geometry/se3.h"
#include "cnnslam/image/interpolation.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/tracking/reference_frame.h"

namespace cnnslam::tracking {

struct TrackerSettings {
  std::array<int, 6> max_iterations{10, 15, 20, 25, 25, 25};  // per level, finest first
  float huber_k = 1.5f;                   // on the residual divided by its standard deviation
  float image_noise_sigma = 4.0f;         // grey levels; LSD-SLAM's camera pixel noise
  bool estimate_brightness = true;        // affine gain/offset
  double brightness_sigma_a = 0.3;        // prior standard deviation of the log gain
  double brightness_sigma_b = 30.0;       // prior standard deviation of the offset, grey levels
  double convergence_eps = 1e-5;          // stop when the update is this small (rad / relative m)
  double lambda_initial = 0.0;            // LM damping (0 = plain Gauss-Newton until a step fails)
  // Quality thresholds for "lost".
  // Measured: on 7-Scenes (Kinect) correct alignments have usable share 0.56 (10th percentile) and residual rms
  // 12.3 (90th percentile), blurred frames up to 15.7; a converged wrong alignment of rendered views has
  // rms 18-20 (good ones 5) at share ~0.57: hence the relative test below.
  float min_usable_share = 0.4f;          // share of reference points that project inside with weight > 0.5
  float max_residual_rms = 25.0f;         // grey levels, at the finest level: garbage, whatever the sequence
  float max_residual_ratio = 1.8f;        // vs the caller's typical rms of good frames, when it gives one
  double min_hessian_condition = 1e-7;    // min/max eigenvalue ratio of the pose block
  // poseInformation(): a depth network's errors are smooth (a bias over whole regions), not independent per
  // pixel, so they are taken as shared within each cell of a grid this many cells across the image.
  int depth_error_grid = 4;
  // Where the current frame's pyramid carries a depth sensor's image (RGB-D), each point's depth is a second
  // residual, r_z = D_cur(w(p)) - z_cur(p), as in DVO (Kerl et al., IROS 2013), weighted by its variance
  // (the key-frame's inverse-depth variance at both depths: a disparity sensor's noise is about constant in
  // inverse depth), with the same Huber norm. Each residual weighs by what it measures, so no constant sets
  // the balance of the two. The quality figures (usable share, residual rms) stay photometric. Off by
  // default: it needs depth registered to the colour image, which the one real RGB-D sequence here (7-Scenes)
  // does not have (docs/robustness.md, "The sensor's depth as a residual").
  bool depth_residual = false;
  // Points whose residual stays an outlier (an occluder, a moving object) are left out of the alignment, as
  // DVO and DSO leave them out, after this many tracked frames in a row (0: never). The quality figures
  // (usable share, residual rms) still count them: a mask never makes a wrong alignment look good. (The
  // conditioning test is of the estimate, so of the points it used.)
  // An outlier is beyond 3 robust sigmas of the frame's own normalised residuals (1.4826 MAD), so the test
  // follows the sequence's noise and the depth's quality. A masked point is still measured after each frame
  // and comes back as soon as it fits; a level never masks more than half its measured points (past that it
  // is the pose that is in doubt, not the points).
  int occlusion_frames = 0;
};

// Per key-frame: for each pyramid level, per pixel of that level, how many tracked frames in a row the point
// there was an outlier (DirectTracker::updateOcclusion), and whether the level's mask is used.
struct OcclusionMask {
  std::vector<cv::Mat> runs;     // CV_8U, one per level, the level's size; empty until the first update
  std::vector<int> masked;       // points masked per level
  std::vector<bool> active;      // false where masking would drop more than half the level's measured points
  std::vector<float> scratch, sorted;  // normalised residuals (reused, so that updates do not allocate)
  cv::Mat next;                        // the runs being written
  // The level's runs where its mask is used (nullptr: none), and whether a point of them is masked: the
  // alignment looks the level up once and the points in it.
  const cv::Mat* levelRuns(int level) const {
    const size_t l = static_cast<size_t>(level);
    return l < runs.size() && active[l] ? &runs[l] : nullptr;
  }
  static bool masks(const cv::Mat& level_runs, const Eigen::Vector2f& uv, int min_run) {
    return level_runs.at<uchar>(static_cast<int>(uv.y()), static_cast<int>(uv.x())) >= min_run;
  }
  bool masks(int level, const Eigen::Vector2f& uv, int min_run) const {
    const cv::Mat* r = levelRuns(level);
    return r && masks(*r, uv, min_run);
  }
  int maskedPoints() const {
    int n = 0;
    for (size_t l = 0; l < masked.size(); ++l) n += active[l] ? masked[l] : 0;
    return n;
  }
};

// The two residual tests' failures (TrackingResult::failure): an alignment that fails only one of these still
// fits the key-frame geometrically.
inline constexpr const char* kResidualTooLarge = "residual too large";
inline constexpr const char* kResidualMuchLargerThanRecent = "residual much larger than on recent frames";

struct TrackingResult {
  geometry::SE3 T_cur_ref;      // maps key-frame points into the current frame
  float brightness_a = 0.0f;    // I_cur ~= exp(a) I_ref + b
  float brightness_b = 0.0f;
  float usable_share = 0.0f;    // at the finest level: points inside with Huber weight > 0.5, over all points
  float inside_share = 0.0f;    // at the finest level: points that project inside the image (geometric overlap)
  float residual_rms = 0.0f;    // grey levels, finest level, inliers weighted
  double hessian_condition = 0.0;
  std::array<int, 6> iterations{};  // per level
  int points_used = 0;          // finest level
  bool ok = false;
  const char* failure = "";     // why not ok
  bool failedOnResidual() const {
    const std::string_view f(failure);
    return !ok && (f == kResidualTooLarge || f == kResidualMuchLargerThanRecent);
  }
};

// One reference point's photometric residual r = I_cur(w(p)) - (e^a I_ref + b) at pose (R, t), its
// Jacobian J = dr/d[delta(6) (left-multiplied twist [rho; phi]), a, b], and dr/d(inverse depth of p_ref).
// Returns false when the point falls behind the camera or outside the image (with a bilinear margin).
// Shared by the tracker's hot loop (inlined) and the tests that check J against numeric derivatives.
struct WarpResidual {
  float r = 0;
  Eigen::Matrix<float, 8, 1> J;
  float dr_drho = 0;
  Eigen::Vector3f pc;      // the point in the current camera, its inverse depth and pixel (for depthResidualAt)
  float iz = 0, u = 0, v = 0;
};

// A point in the current camera, its inverse depth and pixel; false behind the camera or outside the image
// with a margin for bilinear sampling of the value and its central-difference gradient.
inline bool projectInside(const Eigen::Vector3f& pc, const LevelIntrinsics& K, float& iz, float& u, float& v) {
  if (pc.z() <= 1e-3f) return false;
  iz = 1.0f / pc.z();
  u = K.fx * pc.x() * iz + K.cx;
  v = K.fy * pc.y() * iz + K.cy;
  const float max_x = static_cast<float>(K.width) - 2.001f, max_y = static_cast<float>(K.height) - 2.001f;
  return u >= 1.0f && v >= 1.0f && u <= max_x && v <= max_y;
}

// dr/dp_c brought to the left-multiplied twist [rho; phi]: the translation columns are dr/dp_c, the
// rotation columns dr/dp_c * (-[p_c]x).
inline Eigen::Matrix<float, 6, 1> twistJacobian(float J0, float J1, float J2, const Eigen::Vector3f& pc) {
  Eigen::Matrix<float, 6, 1> J;
  J << J0, J1, J2, -J1 * pc.z() + J2 * pc.y(), J0 * pc.z() - J2 * pc.x(), -J0 * pc.y() + J1 * pc.x();
  return J;
}

inline bool warpResidual(const Eigen::Vector3f& p_ref, float i_ref, const image::PyramidLevel& cur,
                         const LevelIntrinsics& K, const Eigen::Matrix3f& R, const Eigen::Vector3f& t, float gain,
                         float b, WarpResidual& out) {
  const Eigen::Vector3f pc = R * p_ref + t;
  float iz, u, v;
  if (!projectInside(pc, K, iz, u, v)) return false;
  out.pc = pc;
  out.iz = iz;
  out.u = u;
  out.v = v;
  const int stride = static_cast<int>(cur.intensity.step1());
  const float ic = image::bilinearSample(cur.intensity.ptr<float>(), stride, u, v);
  const float gx = image::bilinearSample(cur.grad_x.ptr<float>(), stride, u, v) * K.fx;
  const float gy = image::bilinearSample(cur.grad_y.ptr<float>(), stride, u, v) * K.fy;
  out.r = ic - (gain * i_ref + b);
  // Gradient times the projection Jacobian: dr/dp_c.
  const float J0 = gx * iz;
  const float J1 = gy * iz;
  const float J2 = -(J0 * pc.x() + J1 * pc.y()) * iz;
  out.J << twistJacobian(J0, J1, J2, pc), -gain * i_ref, -1.0f;
  // p_c(rho) = R x / rho + t with x = p_ref * rho, so dp_c/drho = -(p_c - t) / rho = -(p_c - t) * z_ref.
  const Eigen::Vector3f dp = -(pc - t) * p_ref.z();
  out.dr_drho = J0 * dp.x() + J1 * dp.y() + J2 * dp.z();
  return true;
}

// The variance of a point's photometric residual (LSD-SLAM's): image noise on both images plus the reference
// inverse-depth uncertainty through the warp.
inline float residualVariance(const WarpResidual& wr, float inv_depth_var, float sigma_i2) {
  return 2.0f * sigma_i2 + wr.dr_drho * wr.dr_drho * inv_depth_var;
}

// One reference point's depth residual r = D_cur(w(p)) - z_c(p) at pose (R, t) and its Jacobian on the pose
// twist (as WarpResidual's; the brightness entries are 0). Returns false outside the image or where the
// current depth or its gradient is unknown (a depth edge, a hole) at any of the four pixels sampled.
struct DepthResidual {
  float r = 0;
  float z_cur = 0;  // D_cur(w(p)), metres
  Eigen::Matrix<float, 6, 1> J;
};

// From a projection already made (projectInside's pc, iz, u, v; the tracker's photometric residual made it).
inline bool depthResidualAt(const Eigen::Vector3f& pc, float iz, float u, float v, const image::PyramidLevel& cur,
                            const LevelIntrinsics& K, DepthResidual& out) {
  const int stride = static_cast<int>(cur.depth_m.step1());
  // The gradient is NaN wherever a neighbour is unknown or across an edge, so a finite bilinear sample of
  // it means all four pixels are on one known surface.
  const float dgx = image::bilinearSample(cur.depth_gx.ptr<float>(), stride, u, v);
  const float dgy = image::bilinearSample(cur.depth_gy.ptr<float>(), stride, u, v);
  if (!std::isfinite(dgx) || !std::isfinite(dgy)) return false;
  out.z_cur = image::bilinearSample(cur.depth_m.ptr<float>(), stride, u, v);
  out.r = out.z_cur - pc.z();
  // dr/dp_c: the depth image's slope through the projection, minus dz_c/dp_c = (0, 0, 1).
  const float J0 = dgx * K.fx * iz;
  const float J1 = dgy * K.fy * iz;
  const float J2 = -(J0 * pc.x() + J1 * pc.y()) * iz - 1.0f;
  out.J = twistJacobian(J0, J1, J2, pc);
  return true;
}

inline bool depthResidual(const Eigen::Vector3f& p_ref, const image::PyramidLevel& cur, const LevelIntrinsics& K,
                          const Eigen::Matrix3f& R, const Eigen::Vector3f& t, DepthResidual& out) {
  const Eigen::Vector3f pc = R * p_ref + t;
  float iz, u, v;
  return projectInside(pc, K, iz, u, v) && depthResidualAt(pc, iz, u, v, cur, K, out);
}

class DirectTracker {
 public:
  explicit DirectTracker(TrackerSettings settings = {}) : settings_(settings) {}
  const TrackerSettings& settings() const { return settings_; }

  // Tracks `current` (same size and level count as the key-frame's pyramid) against `reference`,
  // starting from T_cur_ref_init (a constant-velocity prediction, say). Never throws on bad image content:
  // an all-black frame, a frame with no overlap or no valid reference depth gives ok = false.
  // `typical_rms` (> 0) is the residual rms of recent good frames: a result much worse than that is a
  // converged wrong alignment, since the absolute level depends on the camera's noise and blur.
  // `finest_level` > 0 stops coarser (the quality figures are then that level's); `rotation_only` keeps the
  // translation of T_cur_ref_init and the brightness (a_init, b_init) and estimates the rotation alone: a
  // pre-alignment for fast turns, where a full step from a wrong start trades rotation for translation (and
  // a free brightness model absorbs what the wrong rotation leaves).
  // `occlusion` (with settings().occlusion_frames > 0): the key-frame's points to leave out.
  TrackingResult track(const ReferenceFrame& reference, const image::Pyramid& current,
                       const geometry::SE3& T_cur_ref_init, float a_init = 0.0f, float b_init = 0.0f,
                       float typical_rms = 0.0f, int finest_level = 0, bool rotation_only = false,
                       const OcclusionMask* occlusion = nullptr);

  // After a frame was tracked (r.ok): each point's outlier run at the pose found, at every level.
  void updateOcclusion(const ReferenceFrame& reference, const image::Pyramid& current, const TrackingResult& r,
                       OcclusionMask& occlusion) const;

  // The information (inverse covariance) of a tracked pose `r.T_cur_ref`, of the left twist [rho; phi] on
  // it, at the finest level, for a pose graph to weight it by. The Gauss-Newton estimate's sandwich
  // covariance H^-1 M H^-1 with brightness marginalised: image noise independent per pixel, the key-frame's
  // inverse-depth errors (its variance map) shared within the cells of a depth_error_grid grid. The plain
  // H^-1 takes depth errors as independent and is 5-50 times too sure (7-Scenes, renders). Zero when the
  // pose is not determined (too few points).
  // `relative_depth_sigma` >= 0 replaces the key-frame's variance map by one relative depth error for every
  // point (one measured for the key-frame's depth as a whole).
  Eigen::Matrix<double, 6, 6> poseInformation(const ReferenceFrame& reference, const image::Pyramid& current,
                                              const TrackingResult& r, double relative_depth_sigma = -1) const;

 private:
  struct Normal {
    Eigen::Matrix<double, 8, 8> H;
    Eigen::Matrix<double, 8, 1> g;
    double cost = 0;        // sum of robust weighted squared residuals
    double sq_res = 0;      // sum of weight * r^2 (for rms)
    double weight_sum = 0;
    int inside = 0, good = 0;
    int masked = 0;         // inside, but left out of the estimate (OcclusionMask)
    int depth_used = 0;     // depth residuals taken (RGB-D)
  };
  void evaluate(const LevelPoints& pts, const image::PyramidLevel& cur, const LevelIntrinsics& K,
                const Eigen::Matrix3f& R, const Eigen::Vector3f& t, float a, float b, Normal& out,
                const OcclusionMask* occlusion = nullptr, int level = 0) const;

  TrackerSettings settings_;
};

}  // namespace cnnslam::tracking
