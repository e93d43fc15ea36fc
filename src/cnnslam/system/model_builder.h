#pragma once
// The global model of a run (paper Sec. 3.5): every key-frame's final depth fused into one model
// (map/global_model.h), with semantic labels when a segmentation network is given; written as map.ply and
// map_semantic.ply, and evaluated against the dataset's depth where it has some. A sink: it takes the
// key-frames' final reports, then the pose graph's poses and depth corrections. Live (LiveModelSettings), it
// also fuses the key-frames so far at their latest poses while the run goes, for the sinks to show.
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <nlohmann/json.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/cnn/segmenter.h"
#include "cnnslam/depth/depth_correction.h"
#include "cnnslam/geometry/sim3.h"
#include "cnnslam/map/global_model.h"
#include "cnnslam/map/model_mesh.h"
#include "cnnslam/publish/output_sink.h"
#include "cnnslam/system/keyframe_store.h"

namespace cnnslam::system {

// The model fused again while the run goes (publish::ModelReport), for a viewer: after each optimisation of
// the key-frame graph and each new key-frame, at most as often as max_cpu_share allows.
struct LiveModelSettings {
  bool enabled = false;
  // Share of one core the live fusions may take: after one that took t seconds the next waits
  // t (1 - share) / share (a whole model's fusion costs about 10 ms a key-frame).
  double max_cpu_share = 0.2;
};

class ModelBuilder : public publish::OutputSink {
 public:
  // `segmenter` may be null (no semantics); `mesh`: none, no map_mesh.ply. The model's samples are spilled
  // to the temporary folder unless settings.spill_dir says where. Throws cnnslam::Error for bad settings.
  ModelBuilder(camera::PinholeCamera processing_camera, cnn::Segmenter* segmenter,
               map::GlobalModelSettings settings = {}, std::optional<map::MeshSettings> mesh = map::MeshSettings{},
               LiveModelSettings live = {});
  // Reports come from one thread (the model's worker); the live fusions run there too.
  void onFrame(const publish::FrameReport& report) override;
  void onKeyframe(const publish::KeyframeReport& report) override;
  // The graph's latest poses: where the live model places the key-frames (the final ones come by
  // setKeyframePoses()).
  void onKeyframePoses(const publish::KeyframePosesReport& report) override;
  // Any thread: the latest live model, when there is one newer than `serial` (then both are replaced and true
  // returned).
  bool latestLiveModel(long& serial, std::shared_ptr<const publish::ModelReport>& model) const;
  // After fuse(): the final model as a report (final = true).
  publish::ModelReport finalReport() const;
  // Re-places key-frames after the pose graph (before write()); unknown ids are ignored.
  void setKeyframePoses(const std::map<int, geometry::Sim3>& S_w_kf);
  // Key-frames' depth corrected after the pose graph's bundle adjustment (before write()): their points
  // re-scaled along their rays to the corrected refined or network depth, as each correction says (the
  // network's and the refined depth from `store`).
  void applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections, const KeyframeStore& store);

  // Fuses the model (after the poses and corrections) and meshes it. Returns its summary for run.json.
  nlohmann::json fuse();
  const std::vector<map::ModelPoint>& points() const { return points_; }
  const map::ModelMesh& mesh() const { return mesh_; }
  // Writes DIR/map.ply, DIR/map_mesh.ply (and DIR/map_semantic.ply with semantics), after fuse(); returns
  // the files' names.
  std::vector<std::string> write(const std::filesystem::path& dir) const;
  // Share of model points within 10% of the dataset's depth when projected into each key-frame (nearest
  // point per pixel; `gt_depth_by_frame`: frame index -> depth at the processing camera), the map brought to
  // metres by `map_to_metric` and by each key-frame's median ratio. Empty when there is nothing to compare.
  nlohmann::json evaluate(const std::map<int, cv::Mat>& gt_depth_by_frame, double map_to_metric) const;

 private:
  camera::PinholeCamera camera_;
  cnn::Segmenter* segmenter_;
  map::GlobalModel model_;
  std::optional<map::MeshSettings> mesh_settings_;
  std::map<int, std::pair<int, geometry::SE3>> keyframes_;  // id -> (frame index, pose)
  std::vector<map::ModelPoint> points_;                     // after fuse()
  map::ModelMesh mesh_;                                     // after fuse()
  double segment_ms_ = 0;

  // The live model (worker thread, except latest_ under live_mutex_).
  publish::ModelReport report(const std::vector<map::ModelPoint>& points, bool final) const;
  void fuseLive();
  geometry::Sim3 livePose(int id) const;
  LiveModelSettings live_;
  std::map<int, int> parents_;                   // key-frame id -> the key-frame it was tracked from
  std::map<int, geometry::Sim3> graph_poses_;    // the graph's latest
  int optimisation_ = 0;
  bool live_stale_ = false;                      // key-frames or poses changed since the last live fusion
  std::chrono::steady_clock::time_point next_live_{};
  mutable std::mutex live_mutex_;
  std::shared_ptr<const publish::ModelReport> latest_;
  long latest_serial_ = 0;
};

}  // namespace cnnslam::system
