#pragma once
// The key-frames' depth maps of a run: each key-frame's final (refined) depth and its uncertainty written to
// DIR as 16-bit PNGs plus a colour PNG, and, where the input has depth ground truth, the depth accuracy of the
// key-frames (their maps as the key-frame store keeps them) as the paper's Fig. 3 / Table 1 count it: the
// network's own depth vs the final one, side by side.
#include <filesystem>
#include <map>
#include <set>
#include <utility>
#include <nlohmann/json.hpp>

#include "cnnslam/depth/depth_correction.h"
#include "cnnslam/publish/output_sink.h"
#include "cnnslam/system/keyframe_store.h"

namespace cnnslam::system {

class KeyframeMaps : public publish::OutputSink {
 public:
  // Depth PNGs hold depth x depth_factor (the TUM convention, 5000 per map unit; metres when the map is
  // metric) and the standard deviation x depth_factor.
  // An empty `dir`: no files. `store` (which outlives this) holds the maps evaluate() compares and the
  // corrected depth applyDepthCorrections() writes.
  KeyframeMaps(std::filesystem::path dir, double depth_factor, const KeyframeStore& store);
  void onKeyframe(const publish::KeyframeReport& report) override;


  // Accuracy of every key-frame's network and final depth against the dataset's depth at the key-frame
  // (`gt_depth_by_frame`: frame index -> depth at the processing camera; key-frames without one are skipped).
  // Map depths are scaled to metres two ways: by `map_to_metric` (the Sim(3) scale of the trajectory fit, 1 for
  // a metric map; honest: one scale for the whole run) and by each key-frame's median ratio to the ground truth
  // (the best case, as for relative networks). Returns an empty object when there is nothing to compare.
  // The pose graph's scale of each key-frame (its depth in world units is scale x its map), for evaluate().
  void setKeyframeScales(std::map<int, double> scales) { keyframe_scales_ = std::move(scales); }
  // Corrections of key-frames' final depth by the pose graph's bundle adjustment (depth/depth_correction.h),
  // each on the refined or the network's depth as it says, written over their depth PNGs (the refined depth
  // before it stays as *_refined.png): the store's corrected depth (KeyframeStore::applyDepthCorrections
  // first), else the correction applied to the written file. Evaluation then counts network, refined and
  // final (corrected) depth.
  void applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections);
  nlohmann::json evaluate(const std::map<int, cv::Mat>& gt_depth_by_frame, double map_to_metric,
                          std::string* table = nullptr) const;

 private:
  std::filesystem::path dir_;
  double depth_factor_;
  const KeyframeStore& store_;
  bool warned_clipping_ = false;
  std::map<int, double> keyframe_scales_;
  std::set<int> written_;  // key-frames whose depth PNG is written
};

}  // namespace cnnslam::system
