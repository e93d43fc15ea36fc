#pragma once
// A finished run against its dataset's ground truth (paper Sec. 4): ATE of the trajectory (and of the
// odometry alone, before the pose graph) with no, SE(3) and Sim(3) alignment by the TUM benchmark's method;
// where the dataset has depth, the key-frames' depth within 10% of it (network, refined, final) and the global
// model's points projected into the key-frames. The same numbers for every front end.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cnnslam/eval/ate.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/system/system.h"

namespace cnnslam::system {

struct RunEvaluation {
  nlohmann::json eval;         // eval.json: "ate", "ate_odometry", "keyframe_depth", "global_model"
  nlohmann::json ate_rmse_m, ate_rmse_m_odometry;  // for run.json: alignment -> RMSE
  std::vector<eval::AteResult> ate;  // none, SE(3), Sim(3): those that could be computed
  std::string printed;         // the tables, for a terminal
  data::Trajectory ground_truth;  // the dataset's, as read for the ATE (for plots)
  bool has_ate() const { return !ate.empty(); }
};

// After system.finish(). Empty when the dataset has no ground truth or the trajectory has fewer than three
// poses. Throws cnnslam::Error when the ground truth cannot be read.
RunEvaluation evaluateRun(const System& system, io::Dataset& dataset);

// A run's global model against the surface its dataset's depth images give (`cnnslam eval surface`): the model
// brought into the ground truth's frame by the run's trajectory alignment, compared with the reference built
// from every `stride`-th frame's depth at its ground-truth pose (over the trajectory's time span only).
struct SurfaceEvaluationSettings {
  std::string dataset;                 // a folder with depth and ground truth
  std::optional<std::string> calib;    // camera YAML overriding the dataset's
  std::filesystem::path model, trajectory;
  eval::Alignment alignment = eval::Alignment::Sim3;
  int stride = 5;
  double voxel_m = 0.02, max_depth_m = 4.0, cap_m = 2.0, max_dt_s = 0.02;
  double model_voxel_m = 0;  // > 0: the model voxel-downsampled (in the ground-truth frame) before comparing
};
struct SurfaceEvaluation {
  nlohmann::json json;  // what `eval surface --json` writes
  std::string printed;  // the table, for a terminal
};
// Throws cnnslam::Error naming the file for a model or trajectory that is missing, empty or unreadable, and for
// a dataset without ground truth.
SurfaceEvaluation evaluateSurface(const SurfaceEvaluationSettings& settings);

}  // namespace cnnslam::system
