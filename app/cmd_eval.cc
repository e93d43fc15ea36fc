// `cnnslam eval`: trajectory (ATE, RPE) and depth accuracy against ground truth, with the numbers the field's
// tools give (TUM's evaluate_ate.py / evaluate_rpe.py, evo), a table on stdout and optional JSON / SVG; and a
// run's global model against the surface the dataset's depth images give (`eval surface`).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cnnslam/eval/ate.h"
#include "cnnslam/eval/depth_files.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/eval/plot_svg.h"
#include "cnnslam/eval/report.h"
#include "cnnslam/eval/rpe.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/system/run_evaluation.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "commands.h"

namespace cnnslam::app {
namespace fs = std::filesystem;

namespace {

// Fails before any work is done when an output could not be written at the end.
void checkOutputPath(const std::string& path) {
  if (path.empty()) return;
  const fs::path p(path);
  const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) throw Error(p, "output folder " + parent.string() + " does not exist");
  if (fs::is_directory(p, ec)) throw Error(p, "is a folder, expected a file name");
}

void writeJson(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return;
  util::writeTextAtomic(path, j.dump(2) + "\n");
  std::cout << "wrote " << path << "\n";
}

// ---------------------------------------------------------------------------------------------- ate
struct AteArgs {
  std::string gt, est, align = "all", json, plot;
  double max_dt_s = 0.02;
};

void runAte(const AteArgs& a) {
  checkOutputPath(a.json);
  checkOutputPath(a.plot);
  const data::Trajectory gt = io::readTrajectoryTum(a.gt);
  const data::Trajectory est = io::readTrajectoryTum(a.est);
  std::vector<eval::Alignment> alignments;
  if (a.align == "all")
    alignments = {eval::Alignment::None, eval::Alignment::SE3, eval::Alignment::Sim3};
  else
    alignments = {eval::parseAlignment(a.align)};

  std::vector<eval::AteResult> results;
  for (eval::Alignment al : alignments) results.push_back(eval::computeAte(gt, est, {al, a.max_dt_s}, a.gt, a.est));
  std::cout << eval::formatAteTable(results);

  nlohmann::json j = {{"gt", a.gt}, {"est", a.est}, {"max_dt_s", a.max_dt_s}, {"results", nlohmann::json::object()}};
  for (const auto& r : results) j["results"][eval::toString(r.alignment)] = r.toJson(true);
  writeJson(a.json, j);
  if (!a.plot.empty()) {
    // With all alignments, plot Sim3: a monocular estimate is only defined up to scale.
    const eval::AteResult& shown = results.back();
    char title[160];
    std::snprintf(title, sizeof title, "ATE %s: RMSE %.4f m over %zu poses", eval::toString(shown.alignment).c_str(),
                  shown.error_m.rmse, shown.num_matched);
    eval::writeTrajectoryPlotSvg(a.plot, shown, gt, title);
    std::cout << "wrote " << a.plot << "\n";
  }
}

// ---------------------------------------------------------------------------------------------- rpe
struct RpeArgs {
  std::string gt, est, unit = "frames", form = "paper", json;
  double delta = 1.0, scale = 1.0, max_dt_s = 0.02;
  bool correct_scale = false;
};

void runRpe(const RpeArgs& a) {
  checkOutputPath(a.json);
  const data::Trajectory gt = io::readTrajectoryTum(a.gt);
  const data::Trajectory est = io::readTrajectoryTum(a.est);
  eval::RpeOptions o;
  o.delta = a.delta;
  o.unit = eval::parseDeltaUnit(a.unit);
  o.scale = a.scale;
  o.form = a.form == "tum-script" ? eval::RpeErrorForm::TumScript : eval::RpeErrorForm::Paper;
  if (a.correct_scale) {
    const eval::AteResult sim3 = eval::computeAte(gt, est, {eval::Alignment::Sim3, a.max_dt_s}, a.gt, a.est);
    o.scale = sim3.transform.scale;
  }
  const eval::RpeResult r = eval::computeRpe(gt, est, o, a.gt, a.est);
  std::cout << eval::formatRpeTable(r);
  nlohmann::json j = r.toJson(true);
  j["gt"] = a.gt;
  j["est"] = a.est;
  writeJson(a.json, j);
}

// -------------------------------------------------------------------------------------------- depth
struct DepthArgs {
  std::string gt, est, gt_dir, est_dir, json;
  double gt_scale = 5000.0, est_scale = 5000.0, threshold = 0.10;
  bool median_scale = false, per_frame = false;
};

void runDepth(const DepthArgs& a) {
  checkOutputPath(a.json);
  const bool folders = !a.gt_dir.empty() || !a.est_dir.empty();
  const bool files = !a.gt.empty() || !a.est.empty();
  if (folders == files) throw Error("eval depth: give either --gt and --est, or --gt-dir and --est-dir");
  if (folders && (a.gt_dir.empty() || a.est_dir.empty())) throw Error("eval depth: give both --gt-dir and --est-dir");
  if (files && (a.gt.empty() || a.est.empty())) throw Error("eval depth: give both --gt and --est");
  if (!(a.gt_scale > 0) || !(a.est_scale > 0)) throw Error("eval depth: depth scales must be positive");

  const std::vector<eval::DepthFilePair> pairs =
      folders ? eval::matchDepthFolders(a.gt_dir, a.est_dir) : std::vector<eval::DepthFilePair>{{a.gt, a.est}};
  eval::DepthMetricsOptions o;
  o.relative_threshold = a.threshold;
  o.median_scale = a.median_scale;
  eval::DepthFileEvaluation ev = eval::evaluateDepthFiles(pairs, o, a.gt_scale, a.est_scale);
  for (const std::string& w : ev.warnings) std::cerr << "warning: " << w << "\n";
  const auto& rows = ev.rows;
  const eval::DepthMetricsAccumulator& acc = ev.total;
  if (!folders || a.per_frame) std::cout << eval::formatDepthTable(rows);
  if (folders) {
    const eval::DepthMetrics& t = acc.total();
    std::printf("%zu frames; pixel-weighted: correct %.2f %%, density %.2f %%, abs_rel %.4f, rmse %.4f m\n",
                acc.frames(), 100.0 * t.correctShare(), 100.0 * t.density(), t.absRel(), t.rmseM());
    std::printf("%zu frames; frame mean:     correct %.2f %%, density %.2f %%, abs_rel %.4f, rmse %.4f m\n",
                acc.frames(), 100.0 * acc.meanCorrectShare(), 100.0 * acc.meanDensity(), acc.meanAbsRel(),
                acc.meanRmseM());
    std::fflush(stdout);
  }
  nlohmann::json j = {{"metric", "depth"},      {"relative_threshold", a.threshold}, {"median_scale", a.median_scale},
                      {"gt_scale", a.gt_scale}, {"est_scale", a.est_scale},          {"frames", std::move(ev.frames)},
                      {"summary", acc.toJson()}};
  writeJson(a.json, j);
}

// -------------------------------------------------------------------------------------------- surface
struct SurfaceArgs {
  std::string dataset, run, model, trajectory, calib, align = "sim3", json;
  int stride = 5;
  double voxel_m = 0.02, max_depth_m = 4.0, cap_m = 2.0, max_dt_s = 0.02;
  double model_voxel_m = 0;  // > 0: the model voxel-downsampled (in the ground-truth frame) before comparing
};

void runSurface(const SurfaceArgs& a) {
  checkOutputPath(a.json);
  const fs::path run(a.run);
  std::error_code ec;
  if (!fs::is_directory(run, ec)) throw Error(run, "run folder does not exist");
  system::SurfaceEvaluationSettings s;
  s.dataset = a.dataset;
  if (!a.calib.empty()) s.calib = a.calib;
  s.model = a.model.empty() ? run / "map.ply" : fs::path(a.model);
  s.trajectory = a.trajectory.empty() ? run / "trajectory.txt" : fs::path(a.trajectory);
  s.alignment = eval::parseAlignment(a.align);
  s.stride = a.stride;
  s.voxel_m = a.voxel_m;
  s.max_depth_m = a.max_depth_m;
  s.cap_m = a.cap_m;
  s.max_dt_s = a.max_dt_s;
  s.model_voxel_m = a.model_voxel_m;
  const system::SurfaceEvaluation ev = system::evaluateSurface(s);
  std::printf("%s", ev.printed.c_str());
  std::fflush(stdout);
  writeJson(a.json, ev.json);
}

}  // namespace

void registerEval(CLI::App& root) {
  CLI::App* eval = root.add_subcommand("eval", "Evaluate trajectories (ATE, RPE) and depth maps against ground truth");
  eval->require_subcommand(1);

  auto ate_args = std::make_shared<AteArgs>();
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
  ate->add_option("--json", ate_args->json, "write the results (with per-pose errors) as JSON");
  ate->add_option("--plot", ate_args->plot,
                  "write a top-view SVG of ground truth and the aligned estimate (sim3 with --align all)");
  ate->callback([ate_args] { runAte(*ate_args); });

  auto rpe_args = std::make_shared<RpeArgs>();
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
  rpe->add_option("--json", rpe_args->json, "write the results (with per-pair errors) as JSON");
  rpe->callback([rpe_args] { runRpe(*rpe_args); });

  auto depth_args = std::make_shared<DepthArgs>();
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
  depth->add_option("--json", depth_args->json, "write per-frame and summary results as JSON");
  depth->callback([depth_args] { runDepth(*depth_args); });

  auto surface_args = std::make_shared<SurfaceArgs>();
  CLI::App* surface = eval->add_subcommand(
      "surface", "A run's global model against the surface of the dataset's depth images and ground-truth poses");
  surface->add_option("--dataset", surface_args->dataset, "dataset folder (with depth and ground truth)")->required();
  surface->add_option("--run", surface_args->run, "run folder (what `cnnslam run --out` wrote)")->required();
  surface->add_option("--model", surface_args->model, "model PLY to evaluate (default: RUN/map.ply)");
  surface->add_option("--trajectory", surface_args->trajectory,
                      "the run's trajectory, TUM format, for the alignment (default: RUN/trajectory.txt)");
  surface->add_option("--calib", surface_args->calib, "camera YAML (overrides the dataset's, as for `run`)");
  surface->add_option("--align", surface_args->align, "the trajectory's alignment to the ground truth: none, se3, sim3")
      ->check(CLI::IsMember({"none", "se3", "sim3"}))
      ->capture_default_str();
  surface->add_option("--stride", surface_args->stride, "reference from every stride-th frame's depth")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  surface->add_option("--voxel", surface_args->voxel_m, "reference voxel size, metres")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  surface->add_option("--model-voxel", surface_args->model_voxel_m,
                      "compare the model voxel-downsampled to this size (metres, in the ground-truth frame; 0: every "
                      "point), so that models of other densities compare by the surface they cover")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  surface->add_option("--max-depth", surface_args->max_depth_m, "largest dataset depth taken, metres")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  surface->add_option("--cap", surface_args->cap_m,
                      "nearest-reference distances searched up to this (metres, >= 1); further counts as '>= cap'")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  surface->add_option("--max-dt", surface_args->max_dt_s, "association window of the alignment, seconds")
      ->capture_default_str();
  surface->add_option("--json", surface_args->json, "write the results as JSON");
  surface->callback([surface_args] { runSurface(*surface_args); });
}

}  // namespace cnnslam::app
