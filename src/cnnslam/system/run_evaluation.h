#pragma once
// A finished run against its dataset's ground truth (paper Sec. 4): ATE of the trajectory (and of the
// odometry alone, before the pose graph) with no, SE(3) and Sim(3) alignment by the TUM benchmark's method;
// where the dataset has depth, the key-frames' depth within 10% of it (network, refined, final) and the global
// model's points projected into the key-frames. The same numbers for every front end.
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

}  // namespace cnnslam::system
