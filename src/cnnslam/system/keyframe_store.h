#pragma once
// The key-frames of a run, one record each (as stella_vslam's map database): the odometry's reports insert
// them, the pose graph's published optimisations move them, the depth corrections give them their final
// depth; the key-frame maps' files and evaluation, the model's corrections, the saved map, the fallback
// poses without a graph and the Python API read them here instead of keeping copies of their own. What each
// stage works on (the odometry's pyramids and reference points, the graph's features and bundle depths, the
// model's samples) stays with the stage, keyed by the same id. Locked: written on the frame thread, read
// from any.
#include <cstddef>
#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "cnnslam/depth/depth_correction.h"
#include "cnnslam/geometry/se3.h"
#include "cnnslam/geometry/sim3.h"
#include "cnnslam/publish/output_sink.h"

namespace cnnslam::system {

struct StoredKeyframe {
  int id = 0;
  int parent_id = -1;
  publish::ParentLink parent_link = publish::ParentLink::Tracked;
  int frame_index = 0;
  double timestamp_s = 0;
  geometry::SE3 T_w_kf_odometry;  // as the odometry made it
  // After the latest optimisation the graph published (the odometry's pose before one); S_w_kf maps the
  // key-frame's points, in its depth units, into the world.
  geometry::Sim3 S_w_kf;
  int optimisation = 0;  // that optimisation's number (0: none yet)
  bool final = false;    // its final depth was reported (again, if it became the active key-frame again)
  // Processing resolution, the key-frame's depth units, shared with the reports (not copied); kept as
  // KeyframeStoreRetention says. The refined depth of its latest final report; its final depth (the refined
  // one, or a depth correction's, depth_corrected); the network's own (empty without a network).
  cv::Mat refined_depth_m, final_depth_m, network_depth_m;
  bool depth_corrected = false;
  // With KeyframeStoreRetention::images: the variance, the grey image (processing resolution) and the grey
  // detail at the input's resolution (may be empty).
  cv::Mat depth_var_m2, gray8, gray8_detail;
};

struct KeyframeStoreRetention {
  // Every key-frame's depth maps, and their corrected final depth (the evaluation, Python's keyframes()).
  // A network key-frame's refined and network depth are kept either way (the global model's correction on
  // the network's depth needs both), but not a corrected copy. Off, a live run's memory does not grow with
  // its maps beyond that.
  bool depth = true;
  // What a saved map needs (System::recordMap; about 1 MB a key-frame): the refined depth of every
  // key-frame, its variance and its grey images.
  bool images = false;
};

class KeyframeStore : public publish::OutputSink {
 public:
  explicit KeyframeStore(KeyframeStoreRetention retention = {}) : retention_(retention) {}
  // Before the first report.
  void setRetention(KeyframeStoreRetention retention);
  KeyframeStoreRetention retention() const;

  // A key-frame made (inserted) or finished (its depth and images kept).
  void onKeyframe(const publish::KeyframeReport& report) override;
  // The graph's poses after an optimisation (ids the store does not hold, a loaded map's, are ignored).
  void onKeyframePoses(const publish::KeyframePosesReport& report) override;
  // After the pose graph, with KeyframeStoreRetention::depth: each correction on the refined or the
  // network's depth, as it says, becomes the key-frame's final depth (depth_corrected); key-frames without
  // the depth it needs are left as they are. Without it nothing is corrected here (the maps' files are,
  // from themselves).
  void applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections);

  std::optional<StoredKeyframe> find(int id) const;
  // Every key-frame by id (their maps shared, not copied).
  std::vector<StoredKeyframe> all() const;
  std::size_t size() const;

 private:
  mutable std::mutex mutex_;
  KeyframeStoreRetention retention_;
  std::map<int, StoredKeyframe> keyframes_;
};

}  // namespace cnnslam::system
