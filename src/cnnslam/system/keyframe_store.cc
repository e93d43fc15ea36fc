#include "cnnslam/system/keyframe_store.h"

#include <opencv2/imgproc.hpp>

namespace cnnslam::system {

void KeyframeStore::setRetention(KeyframeStoreRetention retention) {
  std::lock_guard<std::mutex> lock(mutex_);
  retention_ = retention;
}

KeyframeStoreRetention KeyframeStore::retention() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return retention_;
}

void KeyframeStore::onKeyframe(const publish::KeyframeReport& r) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto [it, inserted] = keyframes_.try_emplace(r.id);
  StoredKeyframe& k = it->second;
  if (inserted) {
    // The pose it was made at; a later report of the same key-frame (its final depth) does not move it.
    k.id = r.id;
    k.parent_id = r.parent_id;
    k.parent_link = r.parent_link;
    k.frame_index = r.frame_index;
    k.timestamp_s = r.timestamp_s;
    k.T_w_kf_odometry = r.T_w_kf;
    k.S_w_kf = geometry::Sim3::fromSE3(r.T_w_kf);
  }
  if (!r.final || r.depth_m.empty()) return;
  k.final = true;
  k.depth_corrected = false;
  const bool network = !r.network_depth_m.empty() && r.network_depth_m.size() == r.depth_m.size();
  if (retention_.depth || retention_.images || network) {
    k.refined_depth_m = k.final_depth_m = r.depth_m;
    k.network_depth_m = r.network_depth_m;
  }
  if (retention_.images) {
    k.depth_var_m2 = r.depth_var_m2;
    // Grey, as the map stores it: a third of the colour image's bytes. A new buffer, never the old one
    // written over: a reader may hold it (all() shares the maps).
    cv::Mat gray;
    if (!r.image_bgr.empty()) cv::cvtColor(r.image_bgr, gray, cv::COLOR_BGR2GRAY);
    k.gray8 = gray;
    k.gray8_detail = r.gray8_detail;
  }
}

void KeyframeStore::onKeyframePoses(const publish::KeyframePosesReport& report) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, S] : report.S_w_kf) {
    const auto it = keyframes_.find(id);
    if (it == keyframes_.end()) continue;
    it->second.S_w_kf = S;
    it->second.optimisation = report.optimisation;
  }
}

void KeyframeStore::applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!retention_.depth) return;  // a corrected copy of every map is what a long live run should not keep
  for (const auto& [id, chosen] : corrections) {
    const auto it = keyframes_.find(id);
    if (it == keyframes_.end()) continue;
    StoredKeyframe& k = it->second;
    const cv::Mat& dense = chosen.base == depth::CorrectionBase::Network ? k.network_depth_m : k.refined_depth_m;
    if (dense.empty()) continue;  // not kept, or a correction on the network's depth without one
    k.final_depth_m = chosen.correction.apply(dense);
    k.depth_corrected = true;
  }
}

std::optional<StoredKeyframe> KeyframeStore::find(int id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = keyframes_.find(id);
  if (it == keyframes_.end()) return std::nullopt;
  return it->second;
}

std::vector<StoredKeyframe> KeyframeStore::all() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<StoredKeyframe> out;
  out.reserve(keyframes_.size());
  for (const auto& [id, k] : keyframes_) out.push_back(k);
  return out;
}

std::size_t KeyframeStore::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return keyframes_.size();
}

}  // namespace cnnslam::system
