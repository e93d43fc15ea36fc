#pragma once
// cnnslam::System: the whole SLAM system behind one facade, as every front end drives it (the CLI, Python,
// a viewer): constructed from a camera and a SystemConfig, fed one frame at a time with track(), ended with
// finish(). It owns the depth network, the odometry (tracking, key-frames, refinement: paper Sec. 3.1-3.4),
// the key-frame graph (Sec. 3.3's pose graph with loop closure and the bundle adjustment), the key-frame
// depth maps and the global model (Sec. 3.5); what it reports goes through sinks (publish/output_sink.h)
// added before the first frame. Headless: it writes no files unless a key-frame folder is given.
//
//   system::System slam(camera, config);
//   for (frame : frames) slam.track(frame);
//   slam.finish();
//   slam.trajectory();  // every frame, after the pose graph
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/camera/undistorter.h"
#include "cnnslam/data/frame.h"
#include "cnnslam/data/trajectory.h"
#include "cnnslam/geometry/sim3.h"
#include "cnnslam/map/global_model.h"
#include "cnnslam/map/model_mesh.h"
#include "cnnslam/publish/output_sink.h"
#include "cnnslam/publish/recorder.h"
#include "cnnslam/system/cnn_depth_source.h"
#include "cnnslam/system/keyframe_graph.h"
#include "cnnslam/system/keyframe_store.h"
#include "cnnslam/system/model_builder.h"
#include "cnnslam/system/odometry.h"
#include "cnnslam/tracking/keyframe_policy.h"

namespace cnnslam::cnn {
class OnnxDepthPredictor;
class OnnxSegmenter;
class SimulatedDepthNetwork;
}  // namespace cnnslam::cnn
namespace cnnslam::publish {
class AsyncSink;
}

namespace cnnslam::system {

class KeyframeGraph;
class KeyframeMaps;
class ModelBuilder;

struct SystemConfig {
  // Key-frame depth: "cnn" (monocular: the depth network on each key-frame, refined by stereo), "sensor"
  // (RGB-D: the input's depth images), "simulated" (monocular with the simulated network, which degrades
  // the input's exact depth: rendered sequences), or "auto": "cnn" when the network's weights are found,
  // else "sensor" where the input has depth.
  std::string depth_source = "auto";
  // Depth network card for "cnn": PyDNet on a 320x256 input, twice the frame rate of its 640x448 input on
  // 2 cores and as accurate on the robustness table (docs/robustness.md).
  std::string model = "models/pydnet-matterport-320x256.yaml";
  std::string semantic_model;  // segmentation card for semantic label fusion (Sec. 3.5); "" = none
  int network_threads = 2;     // CPU threads of the networks
  // Where the depth network runs: in the background while frames are tracked (the paper's threads), or in
  // the frame loop (`sequential`: identical results run to run, for evaluation and tests).
  bool sequential = false;
  // The monocular key-frame depth (paper Sec. 3.3-3.4); false: the ablation.
  bool refine = true;                   // frame-wise stereo refinement (eq. 10-11)
  bool propagation = true;              // fusion with the previous key-frame's depth (eq. 7-9)
  bool consistency_uncertainty = true;  // eq. 6's uncertainty, else a constant prior
  // The key-frame graph (view-overlap edges; loop closure; the bundle adjustment); off: the odometry alone.
  bool graph = true, loops = true, bundle = true;
  // Geometric edges between key-frames from the sensor's depth (RGB-D mode only; KeyframeGraphSettings).
  // Off: on 7-Scenes they make the RGB-D model much closer to the surface (77% -> 88% of points within
  // 5 cm), but the RGB-D table's trajectories lose a little (docs/global_model.md, "Geometric edges").
  bool geometric_edges = false;
  bool depth_correction = true;  // key-frame depth corrected by the bundle adjustment's points
  // ... where a correction of the refined depth also makes the key-frame agree better with its neighbours'
  // images (KeyframeGraph::correctionAgreesWithImages)
  bool depth_correction_image_check = true;
  int width = 320, height = 240, levels = 4;  // processing resolution and pyramid levels
  tracking::KeyframePolicy keyframes;
  // The stages' own settings, with their defaults (each documented where it is declared). The mode presets
  // come on top: the processing size, key-frame policy, background network and refinement switch above
  // replace odometry's; in the monocular mode with a network the graph's view_candidates is 0 and its
  // feature_rotations is kept, elsewhere feature_rotations is off; with sensor depth the bundle window is 0, and
  // the geometric edges are used only there (geometric_edges).
  OdometrySettings odometry;
  CnnDepthSettings cnn_depth;
  // The simulated network of --depth-source simulated (renders): errors of a real network's size.
  cnn::SimulatedDepthSettings simulated_network = cnn::SimulatedDepthSettings::realistic();
  KeyframeGraphSettings graph_tuning;
  // The global model (its samples' spill folder is chosen by the system) and its mesh (map_mesh.ply).
  map::GlobalModelSettings global_model;
  bool mesh = true;
  map::MeshSettings mesh_settings;
  // The model fused again while the run goes, reported to the sinks (onModel; `cnnslam run --serve` turns
  // it on for the viewer). The final model is reported after buildModel() either way.
  LiveModelSettings live_model;
};

// What the system needs to know of its input beyond the camera.
struct SystemInput {
  bool has_depth = false;  // frames carry depth images (RGB-D datasets, renders): "sensor" / "simulated"
  std::string describe;    // for messages ("" = "the input")
};

// Where the system keeps its key-frame maps: in memory (the key-frame store's: for evaluate(), Python's
// keyframes()) and/or as files in `folder` ("" = none).
struct KeyframeMapOptions {
  std::filesystem::path folder;
  // Kept in memory always, or only where evaluateRun() can use them: a monocular run on an input with depth
  // (a long live run then does not grow).
  enum class Keep { Always, ForEvaluation } keep = Keep::Always;
  double depth_png_factor = 5000.0;
};

class System {
 public:
  // Resolves the depth source, loads the networks (checking their cards) and sets the stages up. Throws
  // cnnslam::Error for a configuration it cannot run (naming the setting or the file).
  System(const camera::PinholeCamera& input_camera, SystemConfig config, SystemInput input = {},
         KeyframeMapOptions maps = {});
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  // Before the first frame: another sink for the reports (called from the frame thread).
  void addSink(publish::OutputSink* sink);
  // Where the first frame is placed in the world (default: the identity).
  void setInitialPose(const geometry::SE3& T_w_c0);
  // Before the first frame: start in a saved map (map_file.h), relocalising in it; the run's poses are then
  // in the map's frame. Throws cnnslam::Error for a map of another version or camera (naming the file).
  void loadMap(const std::filesystem::path& dir);
  // Before the first frame: keep what saveMap() needs of every key-frame (about 1 MB a key-frame).
  void recordMap();
  // After finish(): the run's key-frames as a map (their poses after the pose graph). Throws cnnslam::Error.
  void saveMap(const std::filesystem::path& dir) const;

  // Tracks one frame; its report (pose, tracked or not, why). Throws cnnslam::Error for a background stage
  // that failed (the run should then finish()).
  publish::FrameReport track(const data::Frame& frame);
  // Ends the run: the last key-frame's final depth, the background stages, the pose graph's poses and the
  // depth corrections applied to the maps and the model. After an error in track(), pass
  // after_error (the last key-frame is then finished if it can be). Returns the first error of a stage
  // ("" when none); what the stages made still stands. Idempotent.
  std::string finish(bool after_error = false);
  // After finish(): fuses the global model (model(), report()'s "global_model"); returns its error ("" when
  // none). Apart from finish() because it is not part of the run's time.
  std::string buildModel();

  // The resolved depth source ("cnn", "sensor", "simulated"), whether the map is metric, and one line on
  // where key-frame depth comes from.
  const std::string& mode() const { return mode_; }
  bool monocular() const { return mode_ != "sensor"; }
  bool metricMap() const { return metric_map_; }
  std::string depthDescription() const;
  const SystemConfig& config() const { return config_; }
  const camera::PinholeCamera& processingCamera() const;
  const camera::Undistorter& undistorter() const;
  const OdometryStats& stats() const;
  bool hasGraph() const { return graph_ != nullptr; }

  // After finish(): every frame (after the pose graph when it was used), the odometry's own, the key-frames'.
  const data::Trajectory& trajectory() const { return trajectory_; }
  const data::Trajectory& odometryTrajectory() const { return recorder_.trajectory; }
  const data::Trajectory& keyframeTrajectory() const { return keyframe_trajectory_; }
  bool graphUsed() const { return graph_used_; }
  // Every frame's report and the frame index of every key-frame, as the run went.
  const std::vector<publish::FrameReport>& frameReports() const { return recorder_.frames; }
  const std::vector<int>& keyframeFrames() const { return recorder_.keyframe_frames; }
  // The key-frames' poses after the pose graph (the odometry's without one), by id.
  std::map<int, geometry::Sim3> keyframePoses() const;
  const KeyframeMaps& keyframeMaps() const { return *keyframe_maps_; }
  // Every key-frame of the run: its poses (the odometry's, the latest optimised), its maps as
  // KeyframeMapOptions keeps them (a network key-frame's refined and network depth always), its final depth
  // after the corrections where they are kept (after finish()).
  const KeyframeStore& keyframes() const { return *store_; }
  const ModelBuilder& model() const { return *model_; }

  // For run.json: the stages' counts and settings (pose graph, depth network, counts, timing per stage,
  // tracking quality, the global model's summary).
  nlohmann::json report() const;

 private:
  SystemConfig config_;
  SystemInput input_;
  std::string mode_reason_;  // why "auto" resolved as it did (run.json)
  std::string mode_;
  bool metric_map_ = false;
  std::unique_ptr<cnn::OnnxDepthPredictor> network_;
  std::unique_ptr<cnn::SimulatedDepthNetwork> simulated_;
  std::unique_ptr<cnn::OnnxSegmenter> segmenter_;
  std::unique_ptr<KeyframeDepthSource> depth_source_;
  class RunLog;
  // Every key-frame of the run, one record each (the first sink).
  std::unique_ptr<KeyframeStore> store_;  // with images retained once recordMap() is called
  publish::Recorder recorder_;
  std::unique_ptr<RunLog> run_log_;
  publish::SinkList sinks_;
  std::unique_ptr<KeyframeMaps> keyframe_maps_;
  std::unique_ptr<publish::AsyncSink> keyframe_writer_;
  std::unique_ptr<Odometry> odometry_;
  std::unique_ptr<ModelBuilder> model_;
  std::unique_ptr<publish::AsyncSink> model_worker_;
  long live_model_serial_ = 0;
  std::unique_ptr<KeyframeGraph> graph_;
  bool started_ = false, finished_ = false, graph_used_ = false;
  std::string finish_error_;
  publish::KeyframePosesReport published_poses_;
  data::Trajectory trajectory_, keyframe_trajectory_;
  nlohmann::json graph_json_, model_json_;
};

}  // namespace cnnslam::system
