#pragma once
// The global model of a run (paper Sec. 3.5): every key-frame's final depth fused into one model
// (map/global_model.h), with semantic labels when a segmentation network is given; written as map.ply and
// map_semantic.ply, and evaluated against the dataset's depth where it has some. A sink: it takes the
// key-frames' final reports, then the pose graph's poses and depth corrections.
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/cnn/segmenter.h"
#include "cnnslam/depth/depth_correction.h"
#include "cnnslam/geometry/sim3.h"
#include "cnnslam/map/global_model.h"
#include "cnnslam/map/model_mesh.h"
#include "cnnslam/publish/output_sink.h"

namespace cnnslam::system {

class ModelBuilder : public publish::OutputSink {
 public:
  // `segmenter` may be null (no semantics); `mesh`: none, no map_mesh.ply. The model's samples are spilled
  // to the temporary folder unless settings.spill_dir says where. Throws cnnslam::Error for bad settings.
  ModelBuilder(camera::PinholeCamera processing_camera, cnn::Segmenter* segmenter,
               map::GlobalModelSettings settings = {}, std::optional<map::MeshSettings> mesh = map::MeshSettings{});
  void onKeyframe(const publish::KeyframeReport& report) override;
  // Re-places key-frames after the pose graph (before write()); unknown ids are ignored.
  void setKeyframePoses(const std::map<int, geometry::Sim3>& S_w_kf);
  // Key-frames' depth corrected after the pose graph's bundle adjustment (before write()): their points
  // re-scaled along their rays to the corrected refined or network depth, as each correction says.
  void applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections);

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
  // id -> (the refined depth the model holds, the network's), for a correction on the network's depth;
  // none without a network.
  std::map<int, std::pair<cv::Mat, cv::Mat>> depths_;
  std::vector<map::ModelPoint> points_;                     // after fuse()
  map::ModelMesh mesh_;                                     // after fuse()
  double segment_ms_ = 0;
};

}  // namespace cnnslam::system
