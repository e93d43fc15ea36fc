#pragma once
// The files a finished run leaves in its folder, the same for every front end (`cnnslam run --out`, Python's
// System.save): trajectory.txt (every frame, TUM; after the pose graph where there was one),
// trajectory_odometry.txt (before it), keyframes.txt, the global model (map.ply, map_mesh.ply,
// map_semantic.ply), and trajectory.svg: against the ground truth, with eval.json, where a dataset has one.
// Every file is written atomically (a temporary name, then renamed), each on its own: one that cannot be
// written is reported and the others are still tried.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cnnslam/io/frame_source.h"
#include "cnnslam/system/run_evaluation.h"
#include "cnnslam/system/system.h"

namespace cnnslam::system {

// Every name a run writes into its folder (what an overwrite removes, and nothing else).
const std::vector<std::string>& runOutputNames();

// Before a run: `out`'s parent must be a folder and `out` not a file. A folder holding files is refused
// unless `overwrite`; then an earlier run's outputs (runOutputNames()) and temporary files are removed.
// Throws cnnslam::Error naming the folder. Creates nothing.
void prepareRunFolder(const std::filesystem::path& out, bool overwrite);

struct RunFiles {
  std::vector<std::string> written;  // in the order written
  std::vector<std::string> errors;   // one line per output that could not be written
  std::string model_error;           // buildModel()'s, when the model could not be made
  std::optional<RunEvaluation> evaluation;  // where the dataset has ground truth
  std::string evaluation_error;             // when it has but the evaluation failed
};

// After system.finish(): writes the trajectories, builds the global model (System::buildModel) and writes it,
// and evaluates against `dataset` where it has ground truth (nullptr: none). `out` must exist.
RunFiles writeRunFiles(System& system, const std::filesystem::path& out, io::Dataset* dataset);

// How a run ended, as run.json's "ended" says it: "completed", "interrupted (SIGINT)" (or another signal),
// "failed: ..." or "error: ...". Fine: the run did what it could with its input (completed or interrupted).
bool endedFine(const std::string& ended);
// Honest endings: a run that tracked no frame, or lost more than half of them, did not work ("failed: ...",
// unless it ended in an error already).
std::string judgeEnding(const std::string& ended, const OdometryStats& stats);
// A fine ending becomes the first output's error where one could not be written (or the model not made).
std::string endingAfterFiles(const std::string& ended, const RunFiles& files);

// run.json, the same for every front end: the system's report (System::report()) with the input, how the run
// ended, the whole configuration (so that the run can be repeated from this file: cnnslam run --config), and
// the evaluation's ATE or why there is none.
nlohmann::json runJson(const System& system, const RunFiles& files, const std::string& input, const std::string& ended);

// What a front end prints at the end of a run, after its ending: the global model (from runJson()'s `run`), the
// key-frame depth, the counts, the speed over `wall_s` seconds and the time per stage, then the evaluation's tables.
std::string runSummary(const System& system, const RunFiles& files, const nlohmann::json& run, double wall_s);

}  // namespace cnnslam::system
