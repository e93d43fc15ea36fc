#include "cnnslam/system/keyframe_graph.h"

#include <Eigen/Cholesky>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "cnnslam/loop/refine_matches.h"
#include "cnnslam/util/error.h"

namespace cnnslam::system {
namespace {
constexpr double kPi = 3.14159265358979323846;
double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Each observation refined to sub-pixel (loop/refine_matches.h) from its host's pixel, per (host, observer)
// pair of images present; returns how many moved.
int refineObservations(const std::vector<const cv::Mat*>& images, const std::vector<optimize::BundlePoint>& points,
                       const std::vector<int>& host_feature,
                       const std::vector<const loop::LoopDetector::Features*>& feats,
                       std::vector<optimize::BundleObservation>& observations,
                       const std::vector<int>& observation_feature,
                       const std::function<Eigen::Vector2d(const cv::Point2f&)>& normalised,
                       const loop::MatchRefinement& settings) {
  std::map<std::pair<int, int>, std::vector<std::size_t>> by_pair;  // (host, observer) -> observations
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const int host = points[static_cast<std::size_t>(observations[i].point)].host;
    if (images[static_cast<std::size_t>(host)] && images[static_cast<std::size_t>(observations[i].keyframe)])
      by_pair[{host, observations[i].keyframe}].push_back(i);
  }
  std::vector<cv::Point2f> from, to;
  int refined = 0;
  for (const auto& [pair, obs] : by_pair) {
    from.clear();
    to.clear();
    for (std::size_t i : obs) {
      const int p = observations[i].point;
      from.push_back(feats[static_cast<std::size_t>(points[static_cast<std::size_t>(p)].host)]
                         ->pixels[static_cast<std::size_t>(host_feature[static_cast<std::size_t>(p)])]);
      to.push_back(feats[static_cast<std::size_t>(observations[i].keyframe)]
                       ->pixels[static_cast<std::size_t>(observation_feature[i])]);
    }
    const std::vector<bool> moved = loop::refineMatches(*images[static_cast<std::size_t>(pair.first)],
                                                        *images[static_cast<std::size_t>(pair.second)], from, to, settings);
    for (std::size_t j = 0; j < obs.size(); ++j) {
      if (!moved[j]) continue;
      observations[obs[j]].xn = normalised(to[j]);
      ++refined;
    }
  }
  return refined;
}
double angleDeg(const geometry::SO3& r) { return r.log().norm() * 180.0 / kPi; }

using Matrix6 = Eigen::Matrix<double, 6, 6>;

// The tracker's information of T_b_a (left twist [rho; phi]) in the coordinates of the edge a -> b, which
// measures T_a_b = T_b_a^-1: exp(d) T_b_a = T_a_b^-1 moves the edge's residual by -blockdiag(R_a_b, I) d.
std::optional<Matrix6> edgeInformation(const Matrix6& tracker_information, const geometry::SO3& R_a_b) {
  if (!tracker_information.allFinite() || tracker_information.isZero(0)) return std::nullopt;
  Matrix6 M = Matrix6::Identity();
  M.topLeftCorner<3, 3>() = R_a_b.matrix();
  Matrix6 I = M * tracker_information * M.transpose();
  I = (0.5 * (I + I.transpose())).eval();  // eval: no aliasing
  if (I.llt().info() != Eigen::Success) return std::nullopt;
  return I;
}

// The robust spread of log depth ratios about their median: 1.4826 MAD, a normal distribution's sigma.
// Reorders `logs`; not empty.
double logSpread(std::vector<float>& logs) {
  auto mid = logs.begin() + static_cast<long>(logs.size() / 2);
  std::nth_element(logs.begin(), mid, logs.end());
  const float median = *mid;
  for (float& x : logs) x = std::abs(x - median);
  std::nth_element(logs.begin(), mid, logs.end());
  return 1.4826 * *mid;
}

// A key-frame's relative depth error, measured where the bundle adjustment triangulated its features: the
// spread (MAD) of log(depth map / bundle) about its median (the bundle's scale is its own); -1 with too few.
double depthError(const std::map<int, std::pair<float, float>>& bundle_depths) {
  std::vector<float> v;
  v.reserve(bundle_depths.size());
  for (const auto& [feature, d] : bundle_depths)
    if (d.first > 0 && d.second > 0) v.push_back(std::log(d.first / d.second));
  if (v.size() < 30) return -1;
  return logSpread(v);
}

// The inverse of a covariance, where it is one.
std::optional<Matrix6> informationOf(const Matrix6& covariance) {
  if (!covariance.allFinite()) return std::nullopt;
  const Eigen::LLT<Matrix6> llt(0.5 * (covariance + covariance.transpose()));
  if (llt.info() != Eigen::Success) return std::nullopt;
  Matrix6 I = llt.solve(Matrix6::Identity());
  I = (0.5 * (I + I.transpose())).eval();  // eval: no aliasing
  if (!I.allFinite() || I.llt().info() != Eigen::Success) return std::nullopt;
  return I;
}
}  // namespace

KeyframeGraph::KeyframeGraph(const camera::PinholeCamera& camera, int pyramid_levels,
                             tracking::TrackerSettings tracker, tracking::SelectionSettings selection,
                             KeyframeGraphSettings settings)
    : camera_(camera),
      levels_(pyramid_levels),
      tracker_([&] {
        tracking::TrackerSettings t = tracker;
        t.min_usable_share = settings.align_min_usable_share;
        t.max_residual_rms = settings.align_max_residual_rms;
        return t;
      }()),
      selection_(selection),
      settings_(settings),
      loops_(settings.loop) {
  // Checked before the worker starts: a bad setting is an error here, not a hang or a crash later.
  if (settings_.queue_capacity < 1) throw Error("key-frame graph: queue_capacity must be at least 1");
  if (settings_.view_candidates < 0) throw Error("key-frame graph: view_candidates must not be negative");
  if (settings_.feature_rotation_neighbours < 0)
    throw Error("key-frame graph: feature_rotation_neighbours must not be negative");
  if (!(settings_.feature_sigma_rotation > 0 && settings_.rotation_edge_sigma_loose > 0))
    throw Error("key-frame graph: feature_sigma_rotation and rotation_edge_sigma_loose must be positive");
  if (!settings_.bundleSigmaFocalValid())
    throw Error("key-frame graph: bundle_sigma_focal_px must be 0 (off) or a focal length of at least 1 px");
  if (levels_ < 1) throw Error("key-frame graph: pyramid_levels must be at least 1");
  worker_.emplace("key-frame graph", settings_.queue_capacity, [this](publish::KeyframeReport& r) { work(r); });
}

KeyframeGraph::~KeyframeGraph() { worker_.reset(); }  // what is queued is still processed

void KeyframeGraph::loadMap(const std::vector<MapKeyframe>& keyframes) {
  // The worker is idle before the first key-frame, and stays so while the nodes go in: only this (the frame)
  // thread queues key-frames.
  worker_->waitIdle();
  for (const MapKeyframe& m : keyframes) {
    auto node = std::make_unique<Node>();
    node->id = m.id;
    node->timestamp_s = m.timestamp_s;
    node->T_w_kf_odometry = m.T_w_kf;
    node->depth_m = m.depth_m;
    node->gray8 = m.gray8;
    try {
      loops_.add(m.id, buildNode(*node, m.depth_var_m2, m.gray8_detail));
    } catch (const Error& e) {
      throw Error("map key-frame " + std::to_string(m.id) + ": " + e.what());
    }
    graph_.addNode(m.id, geometry::Sim3::fromSE3(m.T_w_kf), true);  // the map's frame: held
    segment_[m.id] = keyframes.front().id;                           // one piece
    odometry_poses_.emplace(m.id, m.T_w_kf);
    nodes_[m.id] = std::move(node);
  }
  dropOldPyramids();
}

loop::LoopDetector::Features KeyframeGraph::buildNode(Node& node, const cv::Mat& depth_var_m2,
                                                      const cv::Mat& gray8_detail) {
  if (node.gray8.cols != camera_.width() || node.gray8.rows != camera_.height() ||
      node.depth_m.size() != node.gray8.size())
    throw Error("its image is " + std::to_string(node.gray8.cols) + "x" + std::to_string(node.gray8.rows) +
                " and its depth " + std::to_string(node.depth_m.cols) + "x" + std::to_string(node.depth_m.rows) +
                "; the processing camera is " + std::to_string(camera_.width()) + "x" +
                std::to_string(camera_.height()));
  node.reference.build(pyramidOf(node), camera_, node.depth_m, depth_var_m2, selection_);
  // Features on the input-resolution image where there is one: at 320x240 the essential matrix's rotation
  // is about 1 degree worse on 7-Scenes (2.5 against 1.5 degrees mean error between successive key-frames).
  const cv::Mat& feature_image = gray8_detail.empty() ? node.gray8 : gray8_detail;
  node.gray8_features = feature_image;
  if (!feature_camera_) feature_camera_ = camera_.scaled(feature_image.cols, feature_image.rows);
  if (feature_image.type() != CV_8UC1 || feature_image.cols != feature_camera_->width() ||
      feature_image.rows != feature_camera_->height())
    throw Error("its feature image is " + std::to_string(feature_image.cols) + "x" +
                std::to_string(feature_image.rows) + " (8-bit grey expected), earlier ones " +
                std::to_string(feature_camera_->width()) + "x" + std::to_string(feature_camera_->height()));
  return loops_.extract(feature_image, node.depth_m, *feature_camera_);
}

void KeyframeGraph::onFrame(const publish::FrameReport& r) {
  FrameRecord f;
  f.timestamp_s = r.timestamp_s;
  f.tracked = r.tracked;
  f.T_w_c_odometry = r.T_w_c;
  const auto it = odometry_poses_.find(r.keyframe_id);
  if (it != odometry_poses_.end()) {
    f.keyframe_id = r.keyframe_id;
    f.T_kf_c = it->second.inverse() * r.T_w_c;
  }
  frames_.push_back(f);
  const auto from = odometry_poses_.find(r.reused_from_keyframe_id);
  if (r.tracked && from != odometry_poses_.end() && it != odometry_poses_.end()) {
    std::lock_guard<std::mutex> lock(mutex_);
    reuse_edges_.push_back({from->first, r.keyframe_id, r.T_from_c * f.T_kf_c.inverse()});
  }
}

int KeyframeGraph::addReuseEdges() {
  std::vector<ReuseEdge> edges, waiting;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    edges.swap(reuse_edges_);
  }
  int added = 0;
  for (const ReuseEdge& e : edges) {
    const auto a = nodes_.find(e.from), b = nodes_.find(e.to);
    if (a == nodes_.end() || b == nodes_.end()) {
      waiting.push_back(e);
      continue;
    }
    // As a tracking edge: the odometry's relative pose, the scale from the depth maps. Removable: a reuse
    // the rest of the graph contradicts is taken out.
    double rho = depthRatio(*a->second, *b->second, e.T_from_to.inverse());
    if (!(rho > 0) || !settings_.optimise_scale) rho = 1.0;
    addEdge(*a->second, *b->second, geometry::Sim3::fromSE3(e.T_from_to, 1.0 / rho),
            settings_.tracking_sigma_translation, settings_.tracking_sigma_rotation, settings_.tracking_sigma_log_scale,
            true);
    ++added;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  reuse_edges_.insert(reuse_edges_.begin(), waiting.begin(), waiting.end());
  stats_.reuse_edges += added;
  return added;
}

void KeyframeGraph::onKeyframe(const publish::KeyframeReport& r) {
  odometry_poses_.emplace(r.id, r.T_w_kf);
  if (!r.final || r.depth_m.empty() || r.image_bgr.empty()) return;
  // Bounded: a worker that falls behind slows the frames down rather than growing without end. Refused once
  // the worker has failed (finish() reports it). The maps are the odometry's copies (or no longer written):
  // shared, not copied again.
  worker_->push(r);
}

void KeyframeGraph::finish() { worker_->flush(); }

void KeyframeGraph::work(publish::KeyframeReport& r) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string failure;
  try {
    process(r);
  } catch (const std::exception& e) {
    failure = e.what();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.work_s += seconds(t0);
  }
  if (!failure.empty()) throw Error("key-frame " + std::to_string(r.id) + ": " + failure);
}

const image::Pyramid& KeyframeGraph::pyramidOf(const Node& node) const {
  if (!node.pyramid) {
    node.pyramid = std::make_unique<image::Pyramid>(camera_.width(), camera_.height(), levels_);
    node.pyramid->build(node.gray8);
  }
  return *node.pyramid;
}

void KeyframeGraph::dropOldPyramids() {
  int kept = 0;
  for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it)
    if (kept < kKeptPyramids) {
      ++kept;
    } else {
      it->second->pyramid.reset();
      it->second->gray8_features.release();
    }
}

std::vector<std::pair<float, float>> KeyframeGraph::depthsSeenIn(const Node& a, const cv::Mat& depth_b,
                                                                 const geometry::SE3& T_b_a) const {
  std::vector<std::pair<float, float>> out;
  if (depth_b.empty() || depth_b.type() != CV_32FC1) return out;
  const tracking::LevelPoints& pts = a.reference.level(0);
  const Eigen::Matrix3f R = T_b_a.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = T_b_a.translation().cast<float>();
  out.reserve(pts.size());
  for (const Eigen::Vector3f& p : pts.p_ref) {
    const Eigen::Vector3f pc = R * p + t;
    if (pc.z() <= 1e-3f) continue;
    const Eigen::Vector2d uv = camera_.project(pc.cast<double>());
    const int x = static_cast<int>(std::lround(uv.x())), y = static_cast<int>(std::lround(uv.y()));
    if (x < 0 || y < 0 || x >= depth_b.cols || y >= depth_b.rows) continue;
    const float z = depth_b.at<float>(y, x);
    if (z > 0 && std::isfinite(z)) out.push_back({z, pc.z()});
  }
  return out;
}

double KeyframeGraph::depthRatio(const Node& a, const Node& b, const geometry::SE3& T_b_a) const {
  std::vector<float> ratios;
  for (const auto& [z_b, z_a] : depthsSeenIn(a, b.depth_m, T_b_a)) ratios.push_back(z_b / z_a);
  if (ratios.size() < 50) return 0.0;
  auto mid = ratios.begin() + static_cast<long>(ratios.size() / 2);
  std::nth_element(ratios.begin(), mid, ratios.end());
  return *mid;
}

double KeyframeGraph::depthDisagreement(const Node& a, const cv::Mat& depth_b, const geometry::SE3& T_b_a) const {
  std::vector<float> logs;
  for (const auto& [z_b, z_a] : depthsSeenIn(a, depth_b, T_b_a)) logs.push_back(std::log(z_b / z_a));
  if (logs.size() < 50) return 0.0;
  return logSpread(logs);
}

double KeyframeGraph::alignmentSigma(const Node& ref, const geometry::SE3& T_ref_cur) const {
  if (!settings_.measured_depth_error || !(ref.depth_error > 0)) return 0.0;
  const double baseline = T_ref_cur.translation().norm() / std::max(1e-6, ref.reference.meanDepth());
  // Half a pixel over the focal length: what an alignment resolves however good the depth.
  return std::max(ref.depth_error * baseline, 0.5 / camera_.fx());
}

std::optional<tracking::TrackingResult> KeyframeGraph::trackKeyframe(const Node& ref, const Node& cur,
                                                                     const geometry::SE3& T_cur_ref_init) {
  const tracking::TrackingResult r =
      tracker_.track(ref.reference, pyramidOf(cur), T_cur_ref_init, 0.0f, 0.0f, 0.0f, settings_.align_finest_level);
  if (!r.ok) {
    spdlog::debug("align {} -> {}: {} (usable {:.2f}, rms {:.1f})", ref.id, cur.id, r.failure, r.usable_share,
                  r.residual_rms);
    return std::nullopt;
  }
  return r;
}

std::optional<geometry::Sim3> KeyframeGraph::similarity(const geometry::SE3& T_b_a, double rho_ab,
                                                        double rho_ba) const {
  if (std::abs(std::log(rho_ab) + std::log(rho_ba)) > settings_.max_log_scale_inconsistency) return std::nullopt;
  const double log_rho = 0.5 * (std::log(rho_ab) - std::log(rho_ba));
  // S_a_b maps b's points (b's units) into a: scale them to a's units (1 / rho), then the rigid motion.
  return geometry::Sim3::fromSE3(T_b_a.inverse(), std::exp(-log_rho));
}

std::optional<KeyframeGraph::Measurement> KeyframeGraph::align(const Node& a, const Node& b,
                                                               const geometry::SE3& T_b_a_init) {
  const std::optional<tracking::TrackingResult> forward = trackKeyframe(a, b, T_b_a_init);
  if (!forward) return std::nullopt;
  const geometry::SE3* T_b_a = &forward->T_cur_ref;
  const double rho_ab = depthRatio(a, b, *T_b_a);  // b's units per a's
  if (!(rho_ab > 0)) return std::nullopt;
  // The other way, from the first result; b's depth sets the units of that translation.
  geometry::SE3 T_a_b_init = T_b_a->inverse();
  T_a_b_init.translation() *= rho_ab;
  const std::optional<tracking::TrackingResult> backward = trackKeyframe(b, a, T_a_b_init);
  if (!backward) return std::nullopt;
  const double rho_ba = depthRatio(b, a, backward->T_cur_ref);  // a's units per b's
  if (!(rho_ba > 0)) return std::nullopt;
  // Both directions in a's units: their composition should be the identity.
  geometry::SE3 T_a_b = backward->T_cur_ref;
  T_a_b.translation() /= rho_ab;
  const geometry::SE3 loop = *T_b_a * T_a_b;
  const double depth = std::max(1e-6, a.reference.meanDepth());
  spdlog::debug("align {} <-> {}: reciprocal {:.3f} of depth, {:.2f} deg, log scale {:.3f}; rho {:.3f}", a.id, b.id,
                loop.translation().norm() / depth, angleDeg(loop.so3()), std::log(rho_ab) + std::log(rho_ba), rho_ab);
  if (loop.translation().norm() / depth > settings_.view_max_reciprocal_translation ||
      angleDeg(loop.so3()) > settings_.view_max_reciprocal_rotation_deg)
    return std::nullopt;
  const std::optional<geometry::Sim3> S = similarity(*T_b_a, rho_ab, rho_ba);
  if (!S) return std::nullopt;
  Measurement m{*S, std::nullopt, loop.translation().norm() / depth, loop.so3().log().norm()};
  if (settings_.measured_information) {
    const std::optional<Matrix6> I = edgeInformation(
        tracker_.poseInformation(a.reference, pyramidOf(b), *forward, depthError(a.bundle_depths)), S->so3());
    if (I) {
      // The two directions are two estimates of one pose: their difference d (the backward one perturbs the
      // forward one on the right) measures the error, d d^T / 2, where the model says less.
      Eigen::Matrix<double, 6, 1> d;
      d.head<3>() = S->so3() * loop.translation();
      d.tail<3>() = loop.so3().log();
      m.information = informationOf(I->inverse() + 0.5 * d * d.transpose());
    }
  }
  return m;
}

std::optional<geometry::Sim3> KeyframeGraph::loopMeasurement(const Node& a, const Node& b,
                                                             const geometry::SE3& T_b_a) const {
  // The pose is the appearance match's (rotation from the essential matrix, translation length from a's
  // depth); the two depth maps must then agree on one scale ratio both ways.
  const double rho_ab = depthRatio(a, b, T_b_a);
  if (!(rho_ab > 0)) return std::nullopt;
  geometry::SE3 T_a_b = T_b_a.inverse();
  T_a_b.translation() *= rho_ab;  // in b's units
  const double rho_ba = depthRatio(b, a, T_a_b);
  if (!(rho_ba > 0)) return std::nullopt;
  spdlog::debug("loop {} -> {}: depth ratio {:.3f}, back {:.3f}", a.id, b.id, rho_ab, 1.0 / rho_ba);
  return similarity(T_b_a, rho_ab, rho_ba);
}

std::optional<geometry::SO3> KeyframeGraph::featureRotation(const Node& k, const Node& j,
                                                           const std::optional<loop::FeatureMatches>& matches,
                                                           const geometry::SO3& R_j_k_expected) const {
  if (!settings_.feature_rotations || !matches || matches->pose.inliers < settings_.feature_min_inliers)
    return std::nullopt;
  const geometry::SO3 R_j_k = matches->pose.T_query_candidate.so3().inverse();
  const double deviation = angleDeg(R_j_k.inverse() * R_j_k_expected);
  spdlog::debug("key-frame {}: features give its rotation from {} ({} inliers), {:.2f} deg from the graph's", k.id,
                j.id, matches->pose.inliers, deviation);
  if (deviation > settings_.feature_max_deviation_deg) return std::nullopt;
  return R_j_k;
}

const std::optional<loop::FeatureMatches>& KeyframeGraph::featureMatches(int j,
                                                                        const loop::LoopDetector::Features& features) {
  auto it = matches_.find(j);
  if (it == matches_.end()) it = matches_.emplace(j, loops_.inlierMatches(features, j, *feature_camera_)).first;
  return it->second;
}

int KeyframeGraph::bundleEdges(const Node& k, const loop::LoopDetector::Features& features,
                              const std::map<int, geometry::Sim3>& loop_poses) {
  if (settings_.bundle_window < 2) return 0;
  // The window: the newest key-frames, k last.
  std::vector<int> recent;
  for (auto it = nodes_.rbegin(); it != nodes_.rend() && static_cast<int>(recent.size()) < settings_.bundle_window; ++it)
    recent.insert(recent.begin(), it->first);
  if (recent.size() < 2 || recent.back() != k.id) return 0;
  // Pairs that left the window are not needed again.
  pair_inliers_.erase(pair_inliers_.begin(), pair_inliers_.lower_bound({recent.front(), -1}));
  // Loop key-frames before the recent ones, all in id order (points are hosted by the oldest that sees them).
  std::vector<int> ids;
  for (const auto& [id, S] : loop_poses)
    if (id < recent.front() && loops_.features(id)) ids.push_back(id);
  const int n_loop = static_cast<int>(ids.size());
  ids.insert(ids.end(), recent.begin(), recent.end());
  const int nk = static_cast<int>(ids.size());
  for (int a = 0; a + 1 < nk; ++a) {
    const auto& m = featureMatches(ids[static_cast<std::size_t>(a)], features);
    if (m) pair_inliers_[{ids[static_cast<std::size_t>(a)], k.id}] = m->inliers;
  }
  std::vector<const loop::LoopDetector::Features*> feats(static_cast<std::size_t>(nk));
  std::vector<geometry::Sim3> S_w(static_cast<std::size_t>(nk));
  for (int a = 0; a < nk; ++a) {
    const int id = ids[static_cast<std::size_t>(a)];
    feats[static_cast<std::size_t>(a)] = id == k.id ? &features : loops_.features(id);
    if (!feats[static_cast<std::size_t>(a)]) return 0;
    // A loop key-frame where its loop puts it relative to k: the graph has it where the drift left it.
    S_w[static_cast<std::size_t>(a)] = a < n_loop ? loop_poses.at(id) : graph_.pose(id);
  }
  const camera::PinholeCamera& cam = *feature_camera_;
  auto normalised = [&](const cv::Point2f& px) {
    return Eigen::Vector2d((px.x - cam.cx()) / cam.fx(), (px.y - cam.cy()) / cam.fy());
  };

  // Tracks from the pairwise matches: a point is hosted by the oldest key-frame that sees it with a depth.
  std::vector<optimize::BundlePoint> points;
  std::vector<std::vector<int>> seen_by;  // per point: the key-frames that host or observe it
  std::vector<optimize::BundleObservation> observations;
  std::vector<int> observation_feature;   // per observation: the observing key-frame's feature
  std::vector<int> host_feature;          // per point
  std::map<std::pair<int, int>, int> point_of;  // (window index, feature) -> point
  for (int a = 0; a < nk; ++a)
    for (int b = a + 1; b < nk; ++b) {
      const auto it = pair_inliers_.find({ids[static_cast<std::size_t>(a)], ids[static_cast<std::size_t>(b)]});
      if (it == pair_inliers_.end()) continue;
      for (const auto& [fb, fa] : it->second) {
        const auto pa = point_of.find({a, fa}), pb = point_of.find({b, fb});
        int p = -1;
        if (pa != point_of.end() && pb != point_of.end()) continue;  // both placed already (maybe apart)
        if (pa != point_of.end()) p = pa->second;
        else if (pb != point_of.end()) p = pb->second;
        else {
          const float z = feats[static_cast<std::size_t>(a)]->points[static_cast<std::size_t>(fa)].z();
          if (!(z > 0)) continue;
          optimize::BundlePoint bp;
          bp.host = a;
          bp.xn_host = normalised(feats[static_cast<std::size_t>(a)]->pixels[static_cast<std::size_t>(fa)]);
          bp.depth_prior = bp.depth = S_w[static_cast<std::size_t>(a)].scale() * z;
          if (settings_.measured_depth_error) {
            const int id = ids[static_cast<std::size_t>(a)];
            const auto host = nodes_.find(id);
            const double delta = id == k.id ? k.depth_error : host != nodes_.end() ? host->second->depth_error : 0.0;
            if (delta > 0) bp.sigma_log_depth = delta;
          }
          p = static_cast<int>(points.size());
          points.push_back(bp);
          seen_by.push_back({a});
          host_feature.push_back(fa);
          point_of[{a, fa}] = p;
        }
        for (const auto& [w, f] : {std::pair<int, int>{a, fa}, std::pair<int, int>{b, fb}}) {
          auto& seen = seen_by[static_cast<std::size_t>(p)];
          if (std::find(seen.begin(), seen.end(), w) != seen.end()) continue;
          seen.push_back(w);
          point_of[{w, f}] = p;
          observations.push_back({p, w, normalised(feats[static_cast<std::size_t>(w)]->pixels[static_cast<std::size_t>(f)])});
          observation_feature.push_back(f);
        }
      }
    }
  if (static_cast<int>(observations.size()) < settings_.bundle_min_inliers) return 0;
  if (settings_.bundle_refine_matches) {
    std::vector<const cv::Mat*> images(static_cast<std::size_t>(nk), nullptr);
    for (int a = 0; a < nk; ++a) {
      const int id = ids[static_cast<std::size_t>(a)];
      const auto it = nodes_.find(id);
      const cv::Mat* im = id == k.id ? &k.gray8_features : it != nodes_.end() ? &it->second->gray8_features : nullptr;
      if (im && im->cols == cam.width() && im->rows == cam.height()) images[static_cast<std::size_t>(a)] = im;
    }
    const int refined = refineObservations(images, points, host_feature, feats, observations, observation_feature,
                                           normalised, settings_.bundle_refinement);
    spdlog::debug("key-frame {}: {} of {} bundle observations refined to sub-pixel", k.id, refined, observations.size());
  }

  std::vector<optimize::BundleKeyframe> keyframes(static_cast<std::size_t>(nk));
  for (int a = 0; a < nk; ++a) {
    keyframes[static_cast<std::size_t>(a)].T_w_c = S_w[static_cast<std::size_t>(a)].toSE3();
    // The oldest recent ones anchor the window; loop key-frames are free (their place is what is measured).
    keyframes[static_cast<std::size_t>(a)].fixed = a >= n_loop && a - n_loop < settings_.bundle_fixed && a < nk - 1;
  }
  optimize::BundleSettings bs = settings_.bundle;
  bs.covariance = settings_.measured_information;  // only the measured weights use it
  bs.focal_px = cam.fx();
  const optimize::BundleResult r = optimize::bundleAdjust(keyframes, points, observations, bs);
  spdlog::debug("key-frame {}: bundle over {} key-frames, {} points, {} of {} observations kept, rms {:.2f} -> {:.2f} px",
                k.id, nk, points.size(), r.inliers, observations.size(), r.initial_rms_px, r.final_rms_px);
  if (!r.usable || r.inliers < settings_.bundle_min_inliers) return 0;

  // Each key-frame's scale (world units per its depth units): the median of the points' depths in it over
  // its depth map's there. Per key-frame: (feature, its depth map's depth, the bundle's in world units).
  struct Seen {
    int feature;
    float map_depth, world_depth;
  };
  std::vector<std::vector<Seen>> seen(static_cast<std::size_t>(nk));
  for (std::size_t p = 0; p < points.size(); ++p) {
    if (!(r.depth[p] > 0)) continue;
    const int h = points[p].host;
    const int f = host_feature[p];
    seen[static_cast<std::size_t>(h)].push_back(
        {f, feats[static_cast<std::size_t>(h)]->points[static_cast<std::size_t>(f)].z(), static_cast<float>(r.depth[p])});
  }
  for (std::size_t i = 0; i < observations.size(); ++i) {
    if (!r.inlier[i]) continue;
    const optimize::BundleObservation& o = observations[i];
    const int f = observation_feature[i];
    const float z = feats[static_cast<std::size_t>(o.keyframe)]->points[static_cast<std::size_t>(f)].z();
    if (!(z > 0)) continue;
    const optimize::BundlePoint& bp = points[static_cast<std::size_t>(o.point)];
    const Eigen::Vector3d X_w = r.T_w_c[static_cast<std::size_t>(bp.host)] *
                                (Eigen::Vector3d(bp.xn_host.x(), bp.xn_host.y(), 1.0) * r.depth[static_cast<std::size_t>(o.point)]);
    const double depth = (r.T_w_c[static_cast<std::size_t>(o.keyframe)].inverse() * X_w).z();
    if (depth > 0) seen[static_cast<std::size_t>(o.keyframe)].push_back({f, z, static_cast<float>(depth)});
  }
  std::vector<double> scale(static_cast<std::size_t>(nk), 0.0);
  for (int a = 0; a < nk; ++a) {
    const auto& v = seen[static_cast<std::size_t>(a)];
    if (static_cast<int>(v.size()) < settings_.bundle_min_scale_samples) continue;
    std::vector<double> ratios;
    ratios.reserve(v.size());
    for (const Seen& s : v) ratios.push_back(s.world_depth / s.map_depth);
    std::nth_element(ratios.begin(), ratios.begin() + static_cast<long>(ratios.size() / 2), ratios.end());
    scale[static_cast<std::size_t>(a)] = ratios[ratios.size() / 2];
    // The key-frame's depths from this window, over those of earlier windows (each window has its pairs;
    // a point seen again is as this window has it). Not a loop key-frame's: one pair's points, where its own
    // windows had several (7-Scenes final key-frame depth within 10%: 44.6% with them, 44.9% without).
    if (a < n_loop) continue;
    Node& n = *nodes_.at(ids[static_cast<std::size_t>(a)]);
    for (const Seen& s : v)
      n.bundle_depths[s.feature] = {s.map_depth, static_cast<float>(s.world_depth / scale[static_cast<std::size_t>(a)])};
  }
  const int last = nk - 1;
  if (!(scale[static_cast<std::size_t>(last)] > 0)) return 0;
  const geometry::Sim3 S_w_k = geometry::Sim3::fromSE3(r.T_w_c[static_cast<std::size_t>(last)], scale[static_cast<std::size_t>(last)]);
  int edges = 0, rejected = 0, loop_edges = 0;
  struct PendingEdge {
    int a;
    geometry::Sim3 S_j_k;
    bool loop;
    std::optional<Matrix6> information;
  };
  std::vector<PendingEdge> pending;
  for (int a = 0; a < last; ++a) {
    if (!(scale[static_cast<std::size_t>(a)] > 0)) continue;
    const geometry::Sim3 S_w_j = geometry::Sim3::fromSE3(r.T_w_c[static_cast<std::size_t>(a)], scale[static_cast<std::size_t>(a)]);
    geometry::Sim3 S_j_k = S_w_j.inverse() * S_w_k;
    // The two key-frames' own essential matrix must agree on the rotation: a window that went wrong (few
    // or wrong matches after a tracking failure) would otherwise turn the graph (10 degrees on 7-Scenes).
    const auto& m = featureMatches(ids[static_cast<std::size_t>(a)], features);
    if (!m) continue;  // no matches with k: the window's other pairs placed it
    if (angleDeg(m->pose.T_query_candidate.so3() * S_j_k.so3()) > settings_.bundle_max_rotation_from_pair_deg) {
      ++rejected;
      continue;
    }
    if (!settings_.optimise_scale) S_j_k = geometry::Sim3::fromSE3(S_j_k.toSE3());
    // A loop key-frame's edge is weighted as its loop's: it rests on one pair's points, which the window's
    // other key-frames do not check (with the window's tight sigmas they pulled 7-Scenes off: ATE 0.089 m
    // instead of 0.076 m at the default spacing).
    const bool loop = a < n_loop;
    // The window's covariance of the pair, its translation brought to j's units (as S_j_k's).
    std::optional<Matrix6> information;
    if (settings_.measured_information && !loop)
      if (const auto C = optimize::relativePoseCovariance(r, a, last)) {
        Matrix6 D = Matrix6::Identity();
        D.topLeftCorner<3, 3>() /= scale[static_cast<std::size_t>(a)];
        information = informationOf(D * *C * D);
      }
    pending.push_back({a, S_j_k, loop, information});
  }
  // One window's solution gives all its edges to k (bundle_share_information); a loop key-frame's edge rests
  // on its own pair's points and is weighted as its loop's.
  int window_edges = 0;
  for (const auto& e : pending)
    if (!e.loop) ++window_edges;
  const double share =
      settings_.bundle_share_information && window_edges > 1 ? std::sqrt(static_cast<double>(window_edges)) : 1.0;
  // Looser for coarser features, never tighter than set (see bundle_sigma_focal_px).
  const double resolution =
      settings_.bundle_sigma_focal_px > 0 ? std::max(1.0, settings_.bundle_sigma_focal_px / cam.fx()) : 1.0;
  for (const auto& e : pending) {
    addEdge(*nodes_.at(ids[static_cast<std::size_t>(e.a)]), k, e.S_j_k,
            e.loop ? settings_.loop_sigma_translation : share * resolution * settings_.bundle_sigma_translation,
            e.loop ? settings_.loop_sigma_rotation : share * resolution * settings_.bundle_sigma_rotation,
            settings_.bundle_sigma_log_scale, true, e.information);
    ++edges;
    if (e.loop) ++loop_edges;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.bundle_edges_rejected += rejected;
    stats_.bundle_loop_edges += loop_edges;
  }
  return edges;
}

void KeyframeGraph::addEdge(const Node& from, const Node& to, const geometry::Sim3& S_from_to, double sigma_t,
                            double sigma_r, double sigma_s, bool removable,
                            const std::optional<Eigen::Matrix<double, 6, 6>>& information, bool measured) {
  if (measured) joinSegments(from.id, to.id);
  optimize::PoseGraphEdge e;
  e.from = from.id;
  e.to = to.id;
  e.S_from_to = S_from_to;
  e.sigma_translation = sigma_t * std::max(1e-3, from.reference.meanDepth());
  e.sigma_rotation = sigma_r;
  e.sigma_log_scale = sigma_s;
  e.removable = removable;
  e.information = information;
  graph_.addEdge(e);
}

void KeyframeGraph::joinSegments(int a, int b) {
  const auto ia = segment_.find(a), ib = segment_.find(b);
  if (ia == segment_.end() || ib == segment_.end() || ia->second == ib->second) return;
  const int from = ib->second, to = ia->second;
  for (auto& [id, segment] : segment_)
    if (segment == from) segment = to;
}

void KeyframeGraph::process(const publish::KeyframeReport& r) {
  dropOldPyramids();
  auto node = std::make_unique<Node>();
  node->id = r.id;
  node->parent_id = r.parent_id;
  node->timestamp_s = r.timestamp_s;
  node->T_w_kf_odometry = r.T_w_kf;
  node->depth_m = r.depth_m;
  node->network_depth_m = r.network_depth_m;
  cv::cvtColor(r.image_bgr, node->gray8, cv::COLOR_BGR2GRAY);
  loop::LoopDetector::Features features = buildNode(*node, r.depth_var_m2, r.gray8_detail);
  matches_.clear();

  const auto existing = nodes_.find(r.id);
  if (existing != nodes_.end()) {
    // Reported again (it was active once more after a recovery): newer depth, same place in the graph.
    existing->second = std::move(node);
    loops_.add(r.id, std::move(features));
    // New features, new indices: its matches with others no longer apply.
    for (auto it = pair_inliers_.begin(); it != pair_inliers_.end();)
      it = it->first.first == r.id || it->first.second == r.id ? pair_inliers_.erase(it) : std::next(it);
    return;
  }
  Node& k = *node;
  // The parent is the key-frame this one was tracked from; a key-frame made after a failed one may name one
  // the graph never got: then the newest node.
  const Node* parent = nullptr;
  if (nodes_.count(k.parent_id)) parent = nodes_.at(k.parent_id).get();
  else if (!nodes_.empty()) parent = nodes_.rbegin()->second.get();
  nodes_[k.id] = std::move(node);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.keyframes;
  }
  if (!parent) {
    graph_.addNode(k.id, geometry::Sim3::fromSE3(k.T_w_kf_odometry), true);  // anchors the gauge
    segment_[k.id] = k.id;
    loops_.add(k.id, std::move(features));
    return;
  }
  // Tracking edge: the odometry's relative pose, the scale from the depth maps (kept at 1 if they do not overlap).
  const geometry::SE3 T_p_k = parent->T_w_kf_odometry.inverse() * k.T_w_kf_odometry;
  // After a re-initialisation the relative pose is the odometry's guess of where the camera was when it was
  // lost: a loose edge, which a later loop, relocalisation or the bundle's features measure.
  const bool guessed = r.parent_link == publish::ParentLink::Reinitialised;
  double rho = guessed ? 1.0 : depthRatio(*parent, k, T_p_k.inverse());
  if (!(rho > 0) || !settings_.optimise_scale) rho = 1.0;
  geometry::Sim3 S_p_k = geometry::Sim3::fromSE3(T_p_k, 1.0 / rho);
  // Its rotation from the two key-frames' features where they give one near the odometry's; the
  // translation stays the odometry's (the essential matrix's direction is noisier on 7-Scenes: 18 degrees
  // median error between successive key-frames, the odometry's 14).
  double tracking_sigma_rotation = settings_.tracking_sigma_rotation;
  const std::optional<geometry::SO3> R_p_k =
      settings_.feature_rotations ? featureRotation(k, *parent, featureMatches(parent->id, features), T_p_k.so3())
                                  : std::nullopt;
  // The tracker's information of the pose, where the key-frame was tracked from its parent.
  std::optional<Matrix6> tracking_information;
  if (settings_.measured_information && !guessed) {
    tracking::TrackingResult tracked;
    tracked.T_cur_ref = T_p_k.inverse();
    tracking_information = edgeInformation(
        tracker_.poseInformation(parent->reference, pyramidOf(k), tracked, depthError(parent->bundle_depths)), T_p_k.so3());
  }
  if (R_p_k) {
    S_p_k = geometry::Sim3(*R_p_k, T_p_k.translation(), 1.0 / rho);
    tracking_sigma_rotation = settings_.feature_sigma_rotation;
    // The rotation is the features' now: the tracker's translation (its marginal) beside their rotation.
    if (tracking_information) {
      Matrix6 C = Matrix6::Zero();
      C.topLeftCorner<3, 3>() = tracking_information->inverse().topLeftCorner<3, 3>();
      C.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * tracking_sigma_rotation * tracking_sigma_rotation;
      tracking_information = informationOf(C);
    }
  }
  spdlog::debug("key-frame {}: parent {}, depth ratio {:.3f}", k.id, parent->id, rho);
  double tracking_sigma_translation = settings_.tracking_sigma_translation;
  if (settings_.measured_depth_error && !guessed) {
    // The disagreement of the parent's depth and k's network depth bounds both their errors: k's own
    // (its depth starts from its network's) and, where not measured yet, its parent's.
    const double delta = depthDisagreement(*parent, k.network_depth_m, T_p_k.inverse());
    if (delta > 0) {
      k.depth_error = delta;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.depth_errors.push_back(delta);
      }
      Node& p = *nodes_.at(parent->id);
      if (!(p.depth_error > 0)) p.depth_error = delta;
      const double sigma = alignmentSigma(p, T_p_k);
      tracking_sigma_translation = sigma;
      if (!R_p_k) tracking_sigma_rotation = sigma;
      spdlog::debug("key-frame {}: depth disagreement with its parent {:.3f}, tracking edge sigma {:.4f}", k.id,
                    delta, sigma);
    }
  }
  // Placed where the graph has its parent, so earlier corrections carry over to it.
  graph_.addNode(k.id, graph_.pose(parent->id) * S_p_k);
  // A guessed pose starts a piece of its own, unless the features measured its rotation (what the loops'
  // rotation check below compares with).
  segment_[k.id] = guessed && !R_p_k ? k.id : segment_.at(parent->id);
  if (guessed)
    addEdge(*parent, k, S_p_k, settings_.reinit_sigma, R_p_k ? tracking_sigma_rotation : settings_.reinit_sigma,
            settings_.reinit_sigma, false, std::nullopt, false);
  else
    addEdge(*parent, k, S_p_k, tracking_sigma_translation, tracking_sigma_rotation,
            settings_.tracking_sigma_log_scale, false, tracking_information);
  // Before any other edge of this key-frame joins pieces of the map: the graph's poses are not optimised
  // until the end, so a piece joined here would still be where its guess left it.
  const int geometric_edges = guessed ? 0 : geometricEdges(*nodes_.at(k.id));
  int view_edges = 0, loop_edges = 0, attempts = 0, rejected = 0, candidates = 0, rotation_edges = 0;
  std::vector<int> linked{parent->id};

  // Rotation edges to the key-frames just before the parent, from their features: the rotation measured,
  // translation and scale left to the other edges (the graph's current values, with loose sigmas).
  {
    auto it = nodes_.find(k.id);
    for (int n = 0; n <= settings_.feature_rotation_neighbours && it != nodes_.begin(); ++n) {
      const Node& j = *(--it)->second;
      if (j.id == parent->id) continue;
      const geometry::Sim3 S_j_k = graph_.pose(j.id).inverse() * graph_.pose(k.id);
      if (!settings_.feature_rotations) break;
      const std::optional<geometry::SO3> R_j_k = featureRotation(k, j, featureMatches(j.id, features), S_j_k.so3());
      if (!R_j_k) continue;
      addEdge(j, k, geometry::Sim3(*R_j_k, S_j_k.translation(), S_j_k.scale()), settings_.rotation_edge_sigma_loose,
              settings_.feature_sigma_rotation, settings_.rotation_edge_sigma_loose, true);
      ++rotation_edges;
    }
  }

  // Older key-frames with a similar view, by the graph's current poses.
  const geometry::Sim3 S_w_k = graph_.pose(k.id);
  std::vector<std::pair<double, int>> near;
  for (const auto& [id, n] : nodes_) {
    if (id == k.id || id == parent->id) continue;
    const geometry::Sim3 S_j_k = graph_.pose(id).inverse() * S_w_k;
    const double distance = S_j_k.translation().norm() / std::max(1e-6, n->reference.meanDepth());
    const double angle = angleDeg(S_j_k.so3());
    if (distance > settings_.view_max_distance || angle > settings_.view_max_angle_deg) continue;
    near.push_back({distance / settings_.view_max_distance + angle / settings_.view_max_angle_deg, id});
  }
  std::sort(near.begin(), near.end());
  if (static_cast<int>(near.size()) > settings_.view_candidates) near.resize(static_cast<std::size_t>(settings_.view_candidates));
  for (const auto& [score, id] : near) {
    const Node& j = *nodes_.at(id);
    const geometry::Sim3 S_j_k = graph_.pose(id).inverse() * S_w_k;
    ++attempts;
    const auto S = align(j, k, S_j_k.toSE3().inverse());
    if (!S) {
      ++rejected;
      continue;
    }
    double view_sigma_translation = settings_.view_sigma_translation, view_sigma_rotation = settings_.view_sigma_rotation;
    if (const double sigma = alignmentSigma(j, S->S.toSE3()); sigma > 0) {
      // Two estimates of one pose whose difference is d: each is about |d| / sqrt(2) off.
      view_sigma_translation = std::max(sigma, S->reciprocal_translation / std::sqrt(2.0));
      view_sigma_rotation = std::max(sigma, S->reciprocal_rotation / std::sqrt(2.0));
    }
    addEdge(j, k, settings_.optimise_scale ? S->S : geometry::Sim3::fromSE3(S->S.toSE3()), view_sigma_translation,
            view_sigma_rotation, settings_.view_sigma_log_scale, true, S->information);
    linked.push_back(id);
    ++view_edges;
  }

  // Loops: older key-frames that look the same, whatever the graph thinks of where they are.
  std::vector<std::pair<int, int>> new_loops;
  std::map<int, geometry::Sim3> loop_poses;  // loop key-frames for the bundle, where their loops place them
  // Where the loops are checked against: the graph's pose of k, or after a loop that joined k's piece of the
  // map to another, where that loop puts it (the graph is optimised only after all of them).
  geometry::Sim3 S_w_k_loops = S_w_k;
  if (settings_.loop_closure && k.id - settings_.loop_min_separation >= 0) {
    for (loop::FeatureMatches& m : loops_.query(features, *feature_camera_, k.id - settings_.loop_min_separation)) {
      const loop::LoopCandidate c = m.pose;
      if (std::find(linked.begin(), linked.end(), c.id) != linked.end() || !nodes_.count(c.id)) continue;
      ++candidates;
      const Node& j = *nodes_.at(c.id);
      // S_j_k as the graph has it now, against the match's rotation.
      const double from_graph =
          angleDeg((graph_.pose(c.id).inverse() * S_w_k_loops).so3() * c.T_query_candidate.so3());
      // Not between two pieces of the map that nothing measured the rotation between (after a
      // re-initialisation): there the graph's rotation is a guess, and the check would refuse every loop that
      // could correct it.
      const bool one_piece = segment_.at(c.id) == segment_.at(k.id);
      const auto S = !one_piece || from_graph <= settings_.loop_max_rotation_from_graph_deg
                         ? loopMeasurement(j, k, c.T_query_candidate)
                         : std::nullopt;
      spdlog::debug("loop candidate {} for {}: {} matches, {} inliers, {:.1f} deg from the graph{}: {}", c.id, k.id,
                    c.matches, c.inliers, from_graph, one_piece ? "" : " (another piece of the map)",
                    S ? "edge" : "rejected");
      if (!S) {
        ++rejected;
        continue;
      }
      const geometry::Sim3 S_j_k = settings_.optimise_scale ? *S : geometry::Sim3::fromSE3(S->toSE3());
      if (!one_piece) S_w_k_loops = graph_.pose(c.id) * S_j_k;
      addEdge(j, k, S_j_k, settings_.loop_sigma_translation, settings_.loop_sigma_rotation,
              settings_.loop_sigma_log_scale, true);
      if (settings_.bundle_loops) {
        loop_poses[c.id] = S_w_k * S_j_k.inverse();
        matches_.emplace(c.id, std::move(m));  // the bundle's pair: the query matched and checked it already
      }
      linked.push_back(c.id);
      new_loops.push_back({c.id, k.id});
      ++loop_edges;
    }
  }

  int bundle_edges = 0;
  {
    const auto t0 = std::chrono::steady_clock::now();
    bundle_edges = bundleEdges(k, features, loop_poses);
    const double bundle_s = seconds(t0);
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.bundle_s += bundle_s;
    if (bundle_edges > 0) ++stats_.bundle_adjustments;
    stats_.bundle_edges += bundle_edges;
  }

  loops_.add(k.id, std::move(features));
  const int reuse_edges = addReuseEdges();

  optimize::PoseGraphResult result;
  double optimise_s = 0;
  if (view_edges + loop_edges + rotation_edges + bundle_edges + reuse_edges + geometric_edges > 0) {
    optimize::PoseGraphSettings gs = settings_.graph;
    gs.optimise_scale = settings_.optimise_scale;
    const auto t0 = std::chrono::steady_clock::now();
    result = graph_.optimise(gs);
    optimise_s = seconds(t0);
    if (!result.usable) spdlog::warn("key-frame graph: the optimisation failed ({})", result.message);
  }
  // Published for the live consumers (a viewer): the poses as they stand after this key-frame.
  std::map<int, geometry::Sim3> poses = keyframePoses();
  std::lock_guard<std::mutex> lock(mutex_);
  ++latest_poses_.optimisation;
  latest_poses_.S_w_kf = std::move(poses);
  ++stats_.tracking_edges;
  if (R_p_k) ++stats_.feature_rotations;
  stats_.rotation_edges += rotation_edges;
  stats_.view_edges += view_edges;
  stats_.loop_edges += loop_edges;
  stats_.view_attempts += attempts;
  stats_.loop_candidates += candidates;
  stats_.rejected_alignments += rejected;
  stats_.rejected_edges += result.rejected_edges;
  if (view_edges + loop_edges + rotation_edges + bundle_edges + reuse_edges + geometric_edges > 0) ++stats_.optimisations;
  stats_.optimise_s += optimise_s;
  for (const auto& l : new_loops) stats_.loops.push_back(l);
}

int KeyframeGraph::geometricEdges(Node& k) {
  if (!settings_.geometric_edges) return 0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto cloudOf = [&](Node& n) -> const optimize::DepthCloud& {
    // A key-frame without a mean depth (no reference points) has no scale to size its cloud by: none.
    if (n.cloud.empty() && n.reference.meanDepth() > 0)
      n.cloud = optimize::DepthCloud::fromDepth(n.depth_m, camera_, settings_.geometric_voxel * n.reference.meanDepth());
    return n.cloud;
  };
  // The window: the key-frames just before k, newest first.
  std::vector<Node*> window;
  for (auto it = nodes_.find(k.id); it != nodes_.begin() && static_cast<int>(window.size()) < settings_.geometric_window;)
    window.push_back((--it)->second.get());
  // Clouds of key-frames that left the window are not needed again (memory stays bounded by the window).
  const int oldest = window.empty() ? k.id : window.back()->id;
  for (auto& [id, n] : nodes_)
    if (id < oldest) n->cloud = {};
  int edges = 0, attempts = 0;
  if (!cloudOf(k).empty()) {
    for (Node* j : window) {
      if (segment_.at(j->id) != segment_.at(k.id)) continue;
      const optimize::DepthCloud& cloud_j = cloudOf(*j);
      if (cloud_j.empty()) continue;
      optimize::DepthAlignmentSettings as;
      as.max_distance = settings_.geometric_max_distance * j->reference.meanDepth();  // > 0: it has a cloud
      as.min_fitness = settings_.geometric_min_fitness;
      const geometry::SE3 T_j_k = (graph_.pose(j->id).inverse() * graph_.pose(k.id)).toSE3();
      ++attempts;
      const std::optional<optimize::DepthAlignment> a = optimize::alignDepthClouds(cloud_j, k.cloud, T_j_k, as);
      if (!a) continue;
      // The graph's pose against the alignment's, in the edge's coordinates.
      Eigen::Matrix<double, 6, 1> d;
      d.head<3>() = T_j_k.translation() - a->T_a_b.translation();
      d.tail<3>() = (a->T_a_b.so3().inverse() * T_j_k.so3()).log();
      spdlog::debug("geometric {} -> {}: fitness {:.2f}, rmse {:.4f}, {} points, {:.2f} deg and {:.4f} from the graph",
                    j->id, k.id, a->fitness, a->rmse, a->correspondences, d.tail<3>().norm() * 180.0 / kPi,
                    d.head<3>().norm());
      // The depth's residuals are not independent from point to point, so J^T J / variance is too sure. Its
      // shape is kept (what the depth sees and what it does not), and its size is set by the graph's own
      // (image) estimate of the same pose: two estimates whose difference is d are each about d d^T / 2
      // off, so where d is further than that under the information, the information is scaled down to it.
      Matrix6 information = a->information;
      const double m = d.dot(information * d);
      if (m > 12.0) information *= 12.0 / m;
      if (information.llt().info() != Eigen::Success) continue;  // the graph needs it positive definite
      addEdge(*j, k, geometry::Sim3::fromSE3(a->T_a_b), settings_.view_sigma_translation, settings_.view_sigma_rotation,
              settings_.view_sigma_log_scale, true, information);
      ++edges;
    }
  }
  const double s = seconds(t0);
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.geometric_edges += edges;
  stats_.geometric_attempts += attempts;
  stats_.geometric_s += s;
  return edges;
}

std::map<int, geometry::Sim3> KeyframeGraph::keyframePoses() const {
  std::map<int, geometry::Sim3> out;
  for (const auto& [id, n] : nodes_) out[id] = graph_.pose(id);
  return out;
}

data::Trajectory KeyframeGraph::trajectory() const {
  const std::map<int, geometry::Sim3> poses = keyframePoses();
  data::Trajectory out;
  out.reserve(frames_.size());
  for (const FrameRecord& f : frames_) {
    const auto it = poses.find(f.keyframe_id);
    if (it == poses.end()) {
      out.push_back({f.timestamp_s, f.T_w_c_odometry});  // before the first key-frame: nothing to re-place with
      continue;
    }
    const geometry::Sim3& S = it->second;
    // S_w_kf * T_kf_c, the frame's offset in the key-frame's units.
    const geometry::SE3 T_w_c(S.so3() * f.T_kf_c.so3(), S.scale() * (S.so3() * f.T_kf_c.translation()) + S.translation());
    out.push_back({f.timestamp_s, T_w_c});
  }
  // A frame that was not tracked holds the odometry's prediction from the last tracked pose; where the camera
  // was found again, the poses on both sides of the gap are known, and the best guess between them is the
  // interpolation (in time: rotation by slerp, position linear). After the last tracked frame it stays.
  std::size_t before = frames_.size();  // the last tracked frame so far
  for (std::size_t i = 0; i < frames_.size(); ++i) {
    if (!frames_[i].tracked) continue;
    if (before < frames_.size() && i > before + 1) {
      const data::StampedPose a = out[before], b = out[i];
      const Eigen::Quaterniond qa = a.T_w_c.quaternion(), qb = b.T_w_c.quaternion();
      const double dt = b.timestamp_s - a.timestamp_s;
      for (std::size_t k = before + 1; k < i; ++k) {
        // By time where it advances, else by frame count.
        double s = dt != 0 ? (out[k].timestamp_s - a.timestamp_s) / dt
                           : static_cast<double>(k - before) / static_cast<double>(i - before);
        s = std::clamp(s, 0.0, 1.0);
        out[k].T_w_c = geometry::SE3(qa.slerp(s, qb), (1 - s) * a.T_w_c.translation() + s * b.T_w_c.translation());
      }
    }
    before = i;
  }
  return out;
}

data::Trajectory KeyframeGraph::keyframeTrajectory() const {
  data::Trajectory out;
  for (const auto& [id, n] : nodes_) out.push_back({n->timestamp_s, graph_.pose(id).toSE3()});
  return out;
}

std::map<int, KeyframeGraph::DepthSamples> KeyframeGraph::bundleDepthSamples() const {
  std::map<int, DepthSamples> out;
  if (!feature_camera_) return out;
  const float w = static_cast<float>(feature_camera_->width()), h = static_cast<float>(feature_camera_->height());
  for (const auto& [id, n] : nodes_) {
    const loop::LoopDetector::Features* f = loops_.features(id);
    if (!f || n->bundle_depths.empty()) continue;
    DepthSamples& v = out[id];
    const cv::Mat& net = n->network_depth_m;
    for (const auto& [feature, depths] : n->bundle_depths) {
      if (feature < 0 || feature >= static_cast<int>(f->pixels.size())) continue;
      const cv::Point2f& px = f->pixels[static_cast<std::size_t>(feature)];
      const Eigen::Vector2f uv((px.x + 0.5f) / w, (px.y + 0.5f) / h);
      v.on_refined.push_back({uv, depths.first, depths.second});
      if (net.empty()) continue;
      // The network's depth at the feature, as the depth map's was taken (nearest pixel centre).
      const int x = static_cast<int>(std::lround(uv.x() * static_cast<float>(net.cols) - 0.5f));
      const int y = static_cast<int>(std::lround(uv.y() * static_cast<float>(net.rows) - 0.5f));
      if (x >= 0 && y >= 0 && x < net.cols && y < net.rows) v.on_network.push_back({uv, net.at<float>(y, x), depths.second});
    }
  }
  return out;
}

bool KeyframeGraph::correctionAgreesWithImages(int id, const depth::ChosenCorrection& c) {
  const auto it = nodes_.find(id);
  if (it == nodes_.end()) return false;
  const Node& k = *it->second;
  // Only a correction of the refined depth is judged so: the refined depth is the frame-wise stereo's fit
  // to these very images, which favour it over any depth that is not (judging the network's corrections
  // too refused 12 of 34 on 7-Scenes, and the final key-frame depth went from 39.8% within 10% to 34.5%). A
  // smooth field on the refined depth keeps the stereo's detail: the images compare like with like.
  if (c.base != depth::CorrectionBase::Refined) return true;
  if (k.depth_m.empty()) return false;
  const cv::Mat corrected = c.correction.apply(k.depth_m);
  // The neighbours in the order the key-frames came.
  std::vector<const Node*> neighbours;
  if (it != nodes_.begin()) neighbours.push_back(std::prev(it)->second.get());
  if (std::next(it) != nodes_.end()) neighbours.push_back(std::next(it)->second.get());
  // The mean residual of k's image with `depth` aligned into its neighbours; infinity where none aligns.
  const auto residual = [&](const cv::Mat& depth) {
    tracking::ReferenceFrame ref;
    ref.build(pyramidOf(k), camera_, depth, cv::Mat(), selection_);
    double sum = 0;
    int n = 0;
    for (const Node* j : neighbours) {
      const geometry::Sim3 S_j_k = graph_.pose(j->id).inverse() * graph_.pose(k.id);
      // Projection ignores the scale: k's points in k's units, the translation brought to them.
      const geometry::SE3 T_j_k(S_j_k.so3(), S_j_k.translation() / S_j_k.scale());
      const tracking::TrackingResult r =
          tracker_.track(ref, pyramidOf(*j), T_j_k, 0.0f, 0.0f, 0.0f, settings_.align_finest_level);
      if (!r.ok) continue;
      sum += r.residual_rms;
      ++n;
    }
    return n > 0 && n == static_cast<int>(neighbours.size()) ? sum / n : std::numeric_limits<double>::infinity();
  };
  const double as_is = residual(k.depth_m), with = residual(corrected);
  spdlog::debug("key-frame {}: depth correction of the refined depth: photometric residual {:.3f} as it is, {:.3f} "
                "corrected", id, as_is, with);
  return with <= as_is;
}

bool KeyframeGraph::latestPoses(publish::KeyframePosesReport& report) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (latest_poses_.optimisation == report.optimisation) return false;
  report = latest_poses_;
  return true;
}

KeyframeGraphStats KeyframeGraph::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace cnnslam::system
