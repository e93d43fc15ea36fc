#pragma once
// The whole run of the pipeline on one input, shared by `cnnslam run` and `cnnslam demo`: reads frames,
// tracks them, and writes trajectory.txt (every frame, TUM), keyframes.txt, run.json and, where the input
// has ground truth, eval.json and trajectory.svg into the output folder.
#include <string>

#include "cnnslam/tracking/keyframe_policy.h"

namespace cnnslam::app {

struct RunArgs {
  // Key-frame depth: "cnn" (monocular: the depth network on each key-frame, refined by stereo), "sensor"
  // (RGB-D: the dataset's depth images), "simulated" (monocular with the simulated network, which degrades
  // the dataset's exact depth: rendered sequences), or "auto": "cnn" when the network's weights are found,
  // else "sensor" where the dataset has depth.
  std::string dataset, video, calib, out, depth_source = "auto";
  // Depth network card for "cnn": PyDNet on a 320x256 input, twice the frame rate of its 640x448 input on
  // 2 cores and as accurate on the robustness table (docs/robustness.md).
  std::string model = "models/pydnet-matterport-320x256.yaml";
  int threads = 2;                                       // CPU threads of the network
  // Ablations of the monocular key-frame depth (paper Sec. 3.3-3.4).
  bool no_refine = false;       // no frame-wise stereo refinement (eq. 10-11)
  bool no_propagation = false;  // no fusion with the previous key-frame's depth (eq. 7-9)
  bool no_uncertainty = false;  // a constant prior instead of eq. 6's consistency uncertainty
  // Pose graph over the key-frames (view-overlap edges; loop closure unless no_loops); off: the odometry alone.
  bool no_graph = false, no_loops = false;
  bool no_bundle = false;  // the pose graph without the key-frame bundle adjustment (its edges and depths)
  bool no_depth_correction = false;  // key-frame depth as refined, not corrected by the bundle's points
  // Semantic label fusion (paper Sec. 3.5): a segmentation network on each key-frame; "" = none.
  std::string semantic_model;
  int camera = -1, max_frames = -1, width = 320, height = 240, levels = 4;
  bool no_progress = false;
  // Where the depth network runs: in the background while frames are tracked (the paper's threads, the
  // default; results may depend on timing, though a dataset read faster than real time waits for each
  // key-frame's depth after a few frames, which makes them repeat in practice) or in the frame loop
  // (`sequential`: identical results run to run, for evaluation and tests). `async` is the default, kept
  // for scripts that name it.
  bool sequential = false, async = false;
  bool anchor_to_gt = false;  // place the first frame at its ground-truth pose (evaluation convenience)
  tracking::KeyframePolicy keyframes;
};

struct RunOutcome {
  int frames = 0, keyframes = 0, lost_frames = 0;
  double fps = 0;
  bool has_ate = false;
  double ate_se3_rmse_m = 0, ate_sim3_rmse_m = 0;
  std::string ended;  // "completed", "interrupted" or "error: ..."
};

// Throws cnnslam::Error on bad input before the run starts; an error during the run is reported in
// run.json and rethrown after the files are written.
RunOutcome runPipeline(const RunArgs& args);

}  // namespace cnnslam::app
