#pragma once
// What `cnnslam eval ate | rpe | depth` computes from files, for any front end: the tables for a terminal and
// the JSON the field's tools give (TUM's evaluate_ate.py / evaluate_rpe.py, evo).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace cnnslam::eval {

struct FileReport {
  std::string printed;                // the table(s), for a terminal
  nlohmann::json json;                // what --json writes
  std::vector<std::string> warnings;  // e.g. ground-truth depth images without valid depth
  std::string plot_svg;               // ATE with a plot asked for: the picture
};

// TUM-format trajectories. `align`: none, se3, sim3 or all. With `plot`, plot_svg is a top view of the ground
// truth and the aligned estimate (with all alignments, Sim(3): monocular estimates have no scale).
struct AteFileSettings {
  std::string gt, est, align = "all";
  double max_dt_s = 0.02;
  bool plot = false;
};
FileReport evaluateAteFiles(const AteFileSettings& settings);

// `unit`: frames or seconds; `form`: paper (as evo) or tum-script (evaluate_rpe.py's conjugate);
// `correct_scale`: the scale of the ATE's Sim(3) alignment.
struct RpeFileSettings {
  std::string gt, est, unit = "frames", form = "paper";
  double delta = 1.0, scale = 1.0, max_dt_s = 0.02;
  bool correct_scale = false;
};
FileReport evaluateRpeFiles(const RpeFileSettings& settings);

// Either one pair of files (gt, est) or two folders paired by name (gt_dir, est_dir); scales in 16-bit PNG
// units per metre. Throws cnnslam::Error for settings that name neither or both.
struct DepthFileSettings {
  std::string gt, est, gt_dir, est_dir;
  double gt_scale = 5000.0, est_scale = 5000.0, threshold = 0.10;
  bool median_scale = false;
  bool per_frame = false;  // folders: a table row per pair too
};
FileReport evaluateDepthFileSet(const DepthFileSettings& settings);

}  // namespace cnnslam::eval
