#pragma once
// The key-frames' depth maps of a run: each key-frame's final (refined) depth and its uncertainty, kept in
// memory and/or written to DIR as 16-bit PNGs plus a colour PNG, and, where the input has depth ground truth,
// the depth accuracy of the key-frames as the paper's Fig. 3 / Table 1 count it: the network's own depth vs
// the final one, side by side.
#include <filesystem>
#include <map>
#include <set>
#include <utility>
#include <nlohmann/json.hpp>

#include "cnnslam/depth/depth_correction.h"
#include "cnnslam/publish/output_sink.h"

namespace cnnslam::system {

class KeyframeMaps : public publish::OutputSink {
 public:
  // Depth PNGs hold depth x depth_factor (the TUM convention, 5000 per map unit; metres when the map is
  // metric) and the standard deviation x depth_factor.
  // keep_in_memory: keep every key-frame's maps for evaluate() and maps() (else only files are written, so a
  // long live run does not grow). An empty `dir`: no files.
  explicit KeyframeMaps(std::filesystem::path dir, double depth_factor = 5000.0, bool keep_in_memory = true);
  void onKeyframe(const publish::KeyframeReport& report) override;


  // Accuracy of every key-frame's network and final depth against the dataset's depth at the key-frame
  // (`gt_depth_by_frame`: frame index -> depth at the processing camera; key-frames without one are skipped).
  // Map depths are scaled to metres two ways: by `map_to_metric` (the Sim(3) scale of the trajectory fit, 1 for
  // a metric map; honest: one scale for the whole run) and by each key-frame's median ratio to the ground truth
  // (the best case, as for relative networks). Returns an empty object when there is nothing to compare.
  // The pose graph's scale of each key-frame (its depth in world units is scale x its map), for evaluate().
  void setKeyframeScales(std::map<int, double> scales) { keyframe_scales_ = std::move(scales); }
  // Corrections of key-frames' final depth by the pose graph's bundle adjustment (depth/depth_correction.h),
  // each on the refined or the network's depth as it says: applied to the kept maps and written over their
  // depth PNGs (the refined depth before it stays as *_refined.png). Evaluation then counts network, refined
  // and final (corrected) depth.
  void applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections);
  nlohmann::json evaluate(const std::map<int, cv::Mat>& gt_depth_by_frame, double map_to_metric,
                          std::string* table = nullptr) const;

  struct Maps {
    int frame_index = 0;
    cv::Mat network_depth, refined_depth, final_depth;
  };
  // The kept maps by key-frame id (empty unless keep_in_memory).
  const std::map<int, Maps>& maps() const { return maps_; }

 private:
  std::filesystem::path dir_;
  double depth_factor_;
  bool keep_;
  bool warned_clipping_ = false;
  std::map<int, Maps> maps_;
  std::map<int, double> keyframe_scales_;
  std::set<int> written_;  // key-frames whose depth PNG is written
};

}  // namespace cnnslam::system
