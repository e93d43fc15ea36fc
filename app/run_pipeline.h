#pragma once
// The whole run on one input, shared by `cnnslam run` and `cnnslam demo`: reads frames, feeds them to
// cnnslam::System, and writes trajectory.txt (every frame, TUM), keyframes.txt, keyframes/, map.ply, run.json
// and, where the input has ground truth, eval.json and trajectory.svg into the output folder.
#include <string>

#include "cnnslam/io/open_input.h"
#include "cnnslam/system/system.h"

namespace cnnslam::app {

struct RunArgs {
  io::InputSpec input;
  std::string out;
  bool no_progress = false;
  bool overwrite = false;     // an --out holding files: cleared of an earlier run's outputs (else refused)
  bool anchor_to_gt = false;  // place the first frame at its ground-truth pose (evaluation convenience)
  std::string save_map, load_map;  // map folders (map_file.h): written after the run / started from
  int serve_port = -1;        // >= 0: the browser viewer on this port while the run goes (0: any free port)
  std::string serve_address = "127.0.0.1";
  system::SystemConfig config;
};

struct RunOutcome {
  int frames = 0, keyframes = 0, lost_frames = 0;
  double fps = 0;
  bool has_ate = false;
  double ate_se3_rmse_m = 0, ate_sim3_rmse_m = 0;
  std::string ended;  // "completed", "interrupted (SIGINT)" (or SIGTERM, SIGHUP), "failed: ..." or "error: ..."
};

// Throws cnnslam::Error on bad input before the run starts; an error during the run is reported in
// run.json and rethrown after the files are written.
RunOutcome runPipeline(const RunArgs& args);

}  // namespace cnnslam::app
