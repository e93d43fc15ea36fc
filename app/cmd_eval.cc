// `cnnslam eval`: trajectory (ATE, RPE) and depth accuracy against ground truth, with the numbers the field's
// tools give (TUM's evaluate_ate.py / evaluate_rpe.py, evo), a table on stdout and optional JSON / SVG; and a
// run's global model against the surface the dataset's depth images give (`eval surface`).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <memory>
#include <string>

#include "cnnslam/eval/file_reports.h"
#include "cnnslam/system/run_evaluation.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "commands.h"

namespace cnnslam::app {
namespace fs = std::filesystem;

namespace {

// Fails before any work is done when an output could not be written at the end.
void checkOutputPath(const std::string& path) {
  if (!path.empty()) util::requireOutputFile(path);
}

void writeJson(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return;
  util::writeTextAtomic(path, j.dump(2) + "\n");
  std::cout << "wrote " << path << "\n";
}

void report(const eval::FileReport& r, const std::string& json_path) {
  for (const std::string& w : r.warnings) std::cerr << "warning: " << w << "\n";
  std::cout << r.printed << std::flush;
  writeJson(json_path, r.json);
}

// The run folder's files unless named; the rest binds to the settings.
struct SurfaceArgs {
  system::SurfaceEvaluationSettings settings;
  std::string run, model, trajectory, calib, align = "sim3";
};

void runSurface(SurfaceArgs a, const std::string& json_path) {
  checkOutputPath(json_path);
  const fs::path run(a.run);
  std::error_code ec;
  if (!fs::is_directory(run, ec)) throw Error(run, "run folder does not exist");
  system::SurfaceEvaluationSettings& s = a.settings;
  if (!a.calib.empty()) s.calib = a.calib;
  s.model = a.model.empty() ? run / "map.ply" : fs::path(a.model);
  s.trajectory = a.trajectory.empty() ? run / "trajectory.txt" : fs::path(a.trajectory);
  s.alignment = eval::parseAlignment(a.align);
  const system::SurfaceEvaluation ev = system::evaluateSurface(s);
  report({ev.printed, ev.json, {}}, json_path);
}

}  // namespace

void registerEval(CLI::App& root) {
  CLI::App* eval = root.add_subcommand("eval", "Evaluate trajectories (ATE, RPE) and depth maps against ground truth");
  eval->require_subcommand(1);
  // One subcommand runs (require_subcommand(1)), and an option writes its variable only when given: the
  // subcommands' --json can share one string (none of them may capture a default into it).
  auto json_path = std::make_shared<std::string>();
  auto plot_path = std::make_shared<std::string>();

  auto ate_args = std::make_shared<eval::AteFileSettings>();
  CLI::App* ate = eval->add_subcommand(
      "ate", "Absolute trajectory error (TUM evaluate_ate.py / evo_ape) of TUM-format trajectories");
  ate->add_option("--gt", ate_args->gt, "ground-truth trajectory (TUM format)")->required();
  ate->add_option("--est", ate_args->est, "estimated trajectory (TUM format)")->required();
  ate->add_option("--align", ate_args->align,
                  "none (raw metric positions), se3 (rigid, as evaluate_ate.py), sim3 (with scale, as "
                  "evo_ape --align --correct_scale) or all")
      ->check(CLI::IsMember({"none", "se3", "sim3", "all"}))
      ->capture_default_str();
  ate->add_option("--max-dt", ate_args->max_dt_s, "largest timestamp difference of associated poses, seconds")
      ->capture_default_str();
  ate->add_option("--json", *json_path, "write the results (with per-pose errors) as JSON");
  ate->add_option("--plot", *plot_path,
                  "write a top-view SVG of ground truth and the aligned estimate (sim3 with --align all)");
  ate->callback([ate_args, json_path, plot_path] {
    checkOutputPath(*json_path);
    checkOutputPath(*plot_path);
    ate_args->plot = !plot_path->empty();
    const eval::FileReport r = eval::evaluateAteFiles(*ate_args);
    report(r, *json_path);
    if (ate_args->plot) {
      util::writeTextAtomic(*plot_path, r.plot_svg);
      std::cout << "wrote " << *plot_path << "\n";
    }
  });

  auto rpe_args = std::make_shared<eval::RpeFileSettings>();
  CLI::App* rpe =
      eval->add_subcommand("rpe", "Relative pose error (TUM evaluate_rpe.py --fixed_delta) of TUM-format trajectories");
  rpe->add_option("--gt", rpe_args->gt, "ground-truth trajectory (TUM format)")->required();
  rpe->add_option("--est", rpe_args->est, "estimated trajectory (TUM format)")->required();
  rpe->add_option("--delta", rpe_args->delta, "distance of the pose pairs")->capture_default_str();
  rpe->add_option("--delta-unit", rpe_args->unit, "frames or seconds")
      ->check(CLI::IsMember({"frames", "seconds"}))
      ->capture_default_str();
  rpe->add_option("--scale", rpe_args->scale, "multiply the estimate's relative translations by this")
      ->capture_default_str();
  rpe->add_flag("--correct-scale", rpe_args->correct_scale,
                "use the scale of the ATE Sim3 alignment (for monocular estimates of arbitrary scale)");
  rpe->add_option("--max-dt", rpe_args->max_dt_s, "association window for --correct-scale, seconds")
      ->capture_default_str();
  rpe->add_option("--error-form", rpe_args->form,
                  "paper: E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) as evo; tum-script: the conjugate evaluate_rpe.py uses")
      ->check(CLI::IsMember({"paper", "tum-script"}))
      ->capture_default_str();
  rpe->add_option("--json", *json_path, "write the results (with per-pair errors) as JSON");
  rpe->callback([rpe_args, json_path] {
    checkOutputPath(*json_path);
    report(eval::evaluateRpeFiles(*rpe_args), *json_path);
  });

  auto depth_args = std::make_shared<eval::DepthFileSettings>();
  CLI::App* depth = eval->add_subcommand(
      "depth", "Percentage of correct depth (within 10% of ground truth), density, abs-rel and RMSE");
  depth->add_option("--gt", depth_args->gt, "ground-truth depth (16-bit PNG, or float TIFF/EXR in metres)");
  depth->add_option("--est", depth_args->est, "estimated depth (16-bit PNG, or float TIFF/EXR in metres)");
  depth->add_option("--gt-dir", depth_args->gt_dir, "folder of ground-truth depth images");
  depth->add_option("--est-dir", depth_args->est_dir, "folder of estimated depth images, matched to --gt-dir by name");
  depth
      ->add_option("--gt-scale", depth_args->gt_scale,
                   "16-bit PNG units per metre (5000 TUM / ICL-NUIM, 1000 7-Scenes)")
      ->capture_default_str();
  depth->add_option("--est-scale", depth_args->est_scale, "16-bit PNG units per metre of the estimate")
      ->capture_default_str();
  depth->add_option("--threshold", depth_args->threshold, "relative error counted as correct")->capture_default_str();
  depth->add_flag("--median-scale", depth_args->median_scale,
                  "scale each estimate by median(gt) / median(est) first (relative-depth networks)");
  depth->add_flag("--per-frame", depth_args->per_frame, "in folder mode, print a row per frame too");
  depth->add_option("--json", *json_path, "write per-frame and summary results as JSON");
  depth->callback([depth_args, json_path] {
    checkOutputPath(*json_path);
    report(eval::evaluateDepthFileSet(*depth_args), *json_path);
  });

  auto surface_args = std::make_shared<SurfaceArgs>();
  CLI::App* surface = eval->add_subcommand(
      "surface", "A run's global model against the surface of the dataset's depth images and ground-truth poses");
  surface->add_option("--dataset", surface_args->settings.dataset, "dataset folder (with depth and ground truth)")
      ->required();
  surface->add_option("--run", surface_args->run, "run folder (what `cnnslam run --out` wrote)")->required();
  surface->add_option("--model", surface_args->model, "model PLY to evaluate (default: RUN/map.ply)");
  surface->add_option("--trajectory", surface_args->trajectory,
                      "the run's trajectory, TUM format, for the alignment (default: RUN/trajectory.txt)");
  surface->add_option("--calib", surface_args->calib, "camera YAML (overrides the dataset's, as for `run`)");
  surface->add_option("--align", surface_args->align, "the trajectory's alignment to the ground truth: none, se3, sim3")
      ->check(CLI::IsMember({"none", "se3", "sim3"}))
      ->capture_default_str();
  surface->add_option("--stride", surface_args->settings.stride, "reference from every stride-th frame's depth")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  surface->add_option("--voxel", surface_args->settings.voxel_m, "reference voxel size, metres")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  surface->add_option("--model-voxel", surface_args->settings.model_voxel_m,
                      "compare the model voxel-downsampled to this size (metres, in the ground-truth frame; 0: every "
                      "point), so that models of other densities compare by the surface they cover")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  surface->add_option("--max-depth", surface_args->settings.max_depth_m, "largest dataset depth taken, metres")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  surface->add_option("--cap", surface_args->settings.cap_m,
                      "nearest-reference distances searched up to this (metres, >= 1); further counts as '>= cap'")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  surface->add_option("--max-dt", surface_args->settings.max_dt_s, "association window of the alignment, seconds")
      ->capture_default_str();
  surface->add_option("--json", *json_path, "write the results as JSON");
  surface->callback([surface_args, json_path] { runSurface(*surface_args, *json_path); });
}

}  // namespace cnnslam::app
