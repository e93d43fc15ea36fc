#include "cnnslam/system/model_builder.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "cnnslam/map/model_ply.h"
#include "cnnslam/util/error.h"

namespace cnnslam::system {
namespace fs = std::filesystem;

namespace {
// The key-frames' samples go to a file in the temporary folder ($TMPDIR), so that the model does not hold a
// long run's memory; in memory where none can be made there.
map::GlobalModel spilledModel(map::GlobalModelSettings settings) {
  map::GlobalModel{settings};  // bad settings are the user's error, before the spill's fallback
  std::error_code ec;
  if (settings.spill_dir.empty()) settings.spill_dir = fs::temp_directory_path(ec);
  if (!ec) {
    try {
      return map::GlobalModel(settings);
    } catch (const Error& e) {
      spdlog::warn("global model: {}; its samples stay in memory", e.what());
    }
  }
  settings.spill_dir.clear();
  return map::GlobalModel(settings);
}
}  // namespace

ModelBuilder::ModelBuilder(camera::PinholeCamera processing_camera, cnn::Segmenter* segmenter,
                           map::GlobalModelSettings settings, std::optional<map::MeshSettings> mesh,
                           LiveModelSettings live)
    : camera_(std::move(processing_camera)),
      segmenter_(segmenter),
      model_(spilledModel(std::move(settings))),
      mesh_settings_(mesh),
      live_(live) {
  if (live_.enabled && !(live_.max_cpu_share > 0 && live_.max_cpu_share <= 1))
    throw Error("global_model.live_cpu_share must be in (0, 1], is " + std::to_string(live_.max_cpu_share));
}

void ModelBuilder::onFrame(const publish::FrameReport&) { fuseLive(); }

void ModelBuilder::onKeyframePoses(const publish::KeyframePosesReport& r) {
  if (!live_.enabled) return;
  graph_poses_ = r.S_w_kf;
  optimisation_ = r.optimisation;
  live_stale_ = true;
  fuseLive();
}

geometry::Sim3 ModelBuilder::livePose(int id) const {
  if (const auto g = graph_poses_.find(id); g != graph_poses_.end()) return g->second;
  const geometry::SE3& T_w_k = keyframes_.at(id).second;
  // Not in the graph yet: where the odometry has it from its parent, the parent where the graph has it.
  if (const auto p = parents_.find(id); p != parents_.end())
    if (const auto gp = graph_poses_.find(p->second); gp != graph_poses_.end())
      if (const auto kp = keyframes_.find(p->second); kp != keyframes_.end())
        return gp->second * geometry::Sim3::fromSE3(kp->second.second.inverse() * T_w_k);
  return geometry::Sim3::fromSE3(T_w_k);
}

void ModelBuilder::fuseLive() {
  if (!live_.enabled || !live_stale_ || keyframes_.empty()) return;  // (off once the run is over)
  const auto t0 = std::chrono::steady_clock::now();
  if (t0 < next_live_) return;
  // Fused at the latest poses, then put back where the final model starts from (the odometry's poses,
  // exactly as added): the final model does not depend on when the live ones were made.
  for (const auto& [id, kf] : keyframes_) model_.setKeyframePose(id, livePose(id));
  const std::vector<map::ModelPoint> points = model_.fuse();
  for (const auto& [id, kf] : keyframes_) model_.setKeyframePose(id, geometry::Sim3::fromSE3(kf.second));
  auto made = std::make_shared<const publish::ModelReport>(report(points, false));
  const auto t1 = std::chrono::steady_clock::now();
  next_live_ = t1 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        (t1 - t0) * ((1 - live_.max_cpu_share) / live_.max_cpu_share));
  live_stale_ = false;
  std::lock_guard<std::mutex> lock(live_mutex_);
  latest_ = std::move(made);
  ++latest_serial_;
}

bool ModelBuilder::latestLiveModel(long& serial, std::shared_ptr<const publish::ModelReport>& model) const {
  std::lock_guard<std::mutex> lock(live_mutex_);
  if (!latest_ || latest_serial_ == serial) return false;
  serial = latest_serial_;
  model = latest_;
  return true;
}

publish::ModelReport ModelBuilder::report(const std::vector<map::ModelPoint>& points, bool final) const {
  publish::ModelReport r;
  r.final = final;
  r.optimisation = optimisation_;
  for (const auto& [id, kf] : keyframes_) r.keyframe_ids.push_back(id);
  r.positions_w.reserve(points.size());
  r.colours_bgr.reserve(points.size());
  const bool semantic = segmenter_ && model_.numClasses() > 0;
  if (semantic) {
    r.labels.reserve(points.size());
    r.class_names = segmenter_->classNames();
    r.palette_bgr = segmenter_->paletteBgr();
  }
  for (const map::ModelPoint& p : points) {
    r.positions_w.push_back(p.position_w);
    r.colours_bgr.push_back(p.colour_bgr);
    if (semantic) r.labels.push_back(p.label);
  }
  return r;
}

publish::ModelReport ModelBuilder::finalReport() const { return report(points_, true); }

void ModelBuilder::onKeyframe(const publish::KeyframeReport& r) {
  if (!r.final || r.depth_m.empty() || r.image_bgr.empty()) return;
  std::vector<cv::Mat> probabilities;
  if (segmenter_) {
    const auto t0 = std::chrono::steady_clock::now();
    try {
      probabilities = segmenter_->segment(r.image_bgr).probabilities;
    } catch (const Error& e) {
      // The key-frame still enters the model, without a vote.
      spdlog::warn("key-frame {}: segmentation failed: {}", r.id, e.what());
    }
    segment_ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  model_.setKeyframe(r.id, r.T_w_kf, r.depth_m, r.depth_var_m2, r.image_bgr, camera_, probabilities);
  keyframes_[r.id] = {r.frame_index, r.T_w_kf};
  parents_[r.id] = r.parent_id;
  live_stale_ = true;
  fuseLive();
}

void ModelBuilder::setKeyframePoses(const std::map<int, geometry::Sim3>& S_w_kf) {
  live_.enabled = false;  // the run is over: keyframes_ now holds the final poses
  for (const auto& [id, S] : S_w_kf) {
    if (!model_.setKeyframePose(id, S)) continue;
    // The evaluation projects world points into the key-frame: its rigid pose (depths in world units).
    keyframes_[id].second = S.toSE3();
  }
}

void ModelBuilder::applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections,
                                         const KeyframeStore& store) {
  for (const auto& [id, chosen] : corrections) {
    const depth::DepthCorrection& c = chosen.correction;
    // (refined, network) for a correction on the network's depth: the refined depth the model's points were
    // made of (the key-frame's latest final report, as the store holds it) and the network's.
    std::pair<cv::Mat, cv::Mat> network_maps;
    const std::pair<cv::Mat, cv::Mat>* maps = nullptr;
    if (chosen.base == depth::CorrectionBase::Network) {
      const std::optional<StoredKeyframe> k = store.find(id);
      if (!k || k->network_depth_m.empty() || k->refined_depth_m.empty() ||
          k->network_depth_m.size() != k->refined_depth_m.size())
        continue;  // not a network key-frame: nothing to correct
      network_maps = {k->refined_depth_m, k->network_depth_m};
      maps = &network_maps;
    }
    model_.scaleKeyframeDepth(id, [&c, maps](float u, float v) {
      float factor = static_cast<float>(std::exp(c.logRatio(u, v)));
      if (maps) {
        // From the refined depth the points were made of to the network's, at the nearest pixel.
        const cv::Mat& d = maps->first;
        const int x = std::clamp(static_cast<int>(u * static_cast<float>(d.cols)), 0, d.cols - 1);
        const int y = std::clamp(static_cast<int>(v * static_cast<float>(d.rows)), 0, d.rows - 1);
        const float refined = d.at<float>(y, x), network = maps->second.at<float>(y, x);
        if (refined > 0 && network > 0 && std::isfinite(network)) factor *= network / refined;
      }
      return factor;
    });
  }
}

nlohmann::json ModelBuilder::fuse() {
  map::ModelStats stats;
  const auto t0 = std::chrono::steady_clock::now();
  points_ = model_.fuse(&stats);
  const auto t1 = std::chrono::steady_clock::now();
  if (mesh_settings_) mesh_ = map::buildMesh(model_, points_, stats.sample_spacing, *mesh_settings_);
  const double fuse_s = std::chrono::duration<double>(t1 - t0).count();
  const double mesh_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  const bool semantic = segmenter_ && model_.numClasses() > 0;
  nlohmann::json fusion = {{"method", model_.settings().fusion},
                           {"seconds", fuse_s},
                           {"ms_per_keyframe", stats.keyframes ? 1e3 * fuse_s / stats.keyframes : 0.0},
                           {"removed_isolated", stats.fusion.removed_isolated}};
  if (model_.settings().fusion == "surfels")
    fusion.update({{"fused_samples", stats.fusion.fused_samples},
                   {"new_surfels", stats.fusion.new_surfels},
                   {"removed_seen_through", stats.fusion.removed_seen_through},
                   {"removed_unobserved", stats.fusion.removed_unobserved},
                   {"empty_keyframes", stats.fusion.empty_keyframes},
                   {"registration_spread", stats.fusion.registration_spread}});
  nlohmann::json j = {{"points", stats.points},
                      {"keyframes", stats.keyframes},
                      {"multi_view_points", stats.multi_view_points},
                      {"element_size", stats.element_size},
                      {"sample_spacing", stats.sample_spacing},
                      {"fusion", fusion}};
  if (mesh_settings_)
    j["mesh"] = {{"vertices", mesh_.vertices.size()},
                 {"triangles", mesh_.triangles.size()},
                 {"voxel_size", mesh_.voxel_size},
                 {"seconds", mesh_s}};
  std::vector<std::string> files = {"map.ply"};
  if (mesh_settings_) files.push_back("map_mesh.ply");
  if (semantic) files.push_back("map_semantic.ply");
  j["files"] = files;
  if (semantic) {
    const double share =
        stats.multi_view_points ? static_cast<double>(stats.consistent_labels) / stats.multi_view_points : 0.0;
    j["semantic"] = {{"classes", segmenter_->classNames()},
                     {"consistent_label_share", share},
                     {"segmentation_ms_total", segment_ms_}};
    std::vector<std::size_t> counts(segmenter_->classNames().size(), 0);
    for (const auto& p : points_)
      if (p.label >= 0 && p.label < static_cast<int>(counts.size())) ++counts[static_cast<std::size_t>(p.label)];
    nlohmann::json per_class;
    for (std::size_t k = 0; k < counts.size(); ++k)
      if (counts[k]) per_class[segmenter_->classNames()[k]] = counts[k];
    j["semantic"]["points_per_class"] = per_class;
  }
  return j;
}

std::vector<std::string> ModelBuilder::write(const fs::path& dir) const {
  map::writeModelPly(dir / "map.ply", points_, map::PlyColour::Image);
  std::vector<std::string> files = {"map.ply"};
  if (mesh_settings_) {
    map::writeMeshPly(dir / "map_mesh.ply", mesh_, map::PlyColour::Image);
    files.push_back("map_mesh.ply");
  }
  if (segmenter_ && model_.numClasses() > 0) {
    map::writeModelPly(dir / "map_semantic.ply", points_, map::PlyColour::Class, segmenter_->paletteBgr());
    files.push_back("map_semantic.ply");
  }
  return files;
}

nlohmann::json ModelBuilder::evaluate(const std::map<int, cv::Mat>& gt_depth_by_frame, double map_to_metric) const {
  if (gt_depth_by_frame.empty() || points_.empty()) return {};
  std::size_t compared = 0, correct = 0, correct_median = 0;
  std::vector<float> z_est, z_gt;
  cv::Mat zbuf(camera_.height(), camera_.width(), CV_32F);
  for (const auto& [id, kf] : keyframes_) {
    const auto found = gt_depth_by_frame.find(kf.first);
    if (found == gt_depth_by_frame.end()) continue;
    const cv::Mat& gt = found->second;
    zbuf.setTo(0.0f);
    const geometry::SE3 T_c_w = kf.second.inverse();
    for (const auto& m : points_) {
      const Eigen::Vector3d p = T_c_w * m.position_w.cast<double>();
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = camera_.project(p);
      const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
      if (u < 0 || v < 0 || u >= zbuf.cols || v >= zbuf.rows) continue;
      float& z = zbuf.at<float>(v, u);
      if (z == 0 || p.z() < z) z = static_cast<float>(p.z());
    }
    z_est.clear();
    z_gt.clear();
    for (int y = 0; y < zbuf.rows; ++y)
      for (int x = 0; x < zbuf.cols; ++x) {
        const float z = zbuf.at<float>(y, x), g = gt.at<float>(y, x);
        if (!(z > 0) || !(g > 0)) continue;
        ++compared;
        if (std::abs(z * map_to_metric - g) <= 0.1 * g) ++correct;
        z_est.push_back(z);
        z_gt.push_back(g);
      }
    // The best scale for this key-frame's view (median ratio), as for relative networks' depth maps.
    if (z_est.empty()) continue;
    std::vector<float> ratios(z_est.size());
    for (std::size_t i = 0; i < z_est.size(); ++i) ratios[i] = z_gt[i] / z_est[i];
    std::nth_element(ratios.begin(), ratios.begin() + static_cast<long>(ratios.size() / 2), ratios.end());
    const float s_kf = ratios[ratios.size() / 2];
    for (std::size_t i = 0; i < z_est.size(); ++i)
      if (std::abs(z_est[i] * s_kf - z_gt[i]) <= 0.1f * z_gt[i]) ++correct_median;
  }
  return {{"compared_pixels", compared},
          {"within_10_percent_share", compared ? static_cast<double>(correct) / compared : 0.0},
          {"within_10_percent_share_keyframe_median_scale",
           compared ? static_cast<double>(correct_median) / compared : 0.0},
          {"map_to_metric_scale", map_to_metric}};
}

}  // namespace cnnslam::system
