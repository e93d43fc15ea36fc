#include "cnnslam/system/run_evaluation.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <map>

#include <opencv2/imgproc.hpp>

#include "cnnslam/eval/report.h"
#include "cnnslam/eval/surface_metrics.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/map/model_ply.h"
#include "cnnslam/system/keyframe_maps.h"
#include "cnnslam/system/model_builder.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/text.h"

namespace cnnslam::system {

RunEvaluation evaluateRun(const System& system, io::Dataset& dataset) {
  RunEvaluation out;
  const data::Trajectory& trajectory = system.trajectory();
  if (!dataset.hasGroundTruth() || trajectory.size() < 3) return out;
  out.ground_truth = dataset.groundTruth();
  const data::Trajectory& gt = out.ground_truth;
  nlohmann::json& ev = out.eval;
  for (auto alignment : {eval::Alignment::None, eval::Alignment::SE3, eval::Alignment::Sim3}) {
    eval::AteOptions o;
    o.alignment = alignment;
    try {
      out.ate.push_back(eval::computeAte(gt, trajectory, o, "ground truth", "trajectory.txt"));
      ev["ate"][eval::toString(alignment)] = out.ate.back().toJson(false);
      out.ate_rmse_m[eval::toString(alignment)] = out.ate.back().error_m.rmse;
      if (system.hasGraph()) {
        // What the pose graph bought: the odometry alone, measured the same way.
        const eval::AteResult odo =
            eval::computeAte(gt, system.odometryTrajectory(), o, "ground truth", "trajectory_odometry.txt");
        ev["ate_odometry"][eval::toString(alignment)] = odo.toJson(false);
        out.ate_rmse_m_odometry[eval::toString(alignment)] = odo.error_m.rmse;
      }
    } catch (const Error& e) {
      spdlog::warn("ATE ({}): {}", eval::toString(alignment), e.what());
    }
  }
  if (out.ate.empty()) return out;
  out.printed = eval::formatAteTable(out.ate);
  if (out.ate_rmse_m_odometry.contains("sim3"))
    util::appendf(out.printed, "odometry alone (before the pose graph): ATE Sim(3) %.3f m\n",
                  out.ate_rmse_m_odometry["sim3"].get<double>());
  // Key-frame depth accuracy (monocular): a relative map is brought to metres by the trajectory's Sim(3)
  // scale, one number for the whole run.
  if (system.monocular() && dataset.hasDepth()) {
    double map_to_metric = 1.0;
    if (!system.metricMap())
      for (const auto& r : out.ate)
        if (r.alignment == eval::Alignment::Sim3) map_to_metric = r.transform.scale;
    // The dataset's depth at every key-frame, read once for both evaluations.
    std::map<int, cv::Mat> gt_depth;
    for (const int index : system.keyframeFrames()) {
      const data::Frame frame = dataset.frame(static_cast<size_t>(index));
      if (!frame.depth_m.empty()) system.undistorter().apply(frame.depth_m, gt_depth[index], cv::INTER_NEAREST);
    }
    std::string table;
    ev["keyframe_depth"] = system.keyframeMaps().evaluate(gt_depth, map_to_metric, &table);
    out.printed += table;
    ev["global_model"] = system.model().evaluate(gt_depth, map_to_metric);
    if (!ev["global_model"].is_null())
      util::appendf(out.printed,
                    "global model projected into the key-frames, within 10%% of ground truth: %.1f%% (run scale), "
                    "%.1f%% (per key-frame median scale)\n",
                    100 * ev["global_model"]["within_10_percent_share"].get<double>(),
                    100 * ev["global_model"]["within_10_percent_share_keyframe_median_scale"].get<double>());
  }
  return out;
}

namespace {
double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

SurfaceEvaluation evaluateSurface(const SurfaceEvaluationSettings& a) {
  const auto start = std::chrono::steady_clock::now();
  // Inputs first (cheap), so that a missing file is reported before the reference is built.
  const std::vector<map::ModelPoint> model = map::readModelPly(a.model);
  if (model.empty()) throw Error(a.model, "the model has no points");
  const data::Trajectory est = io::readTrajectoryTum(a.trajectory);
  if (est.empty()) throw Error(a.trajectory, "the trajectory has no poses");
  io::DatasetOptions dataset_options;
  dataset_options.camera_yaml = a.calib;
  const std::unique_ptr<io::Dataset> dataset = io::openDataset(a.dataset, dataset_options);
  if (!dataset->hasGroundTruth()) throw Error(std::filesystem::path(a.dataset), "the dataset has no ground-truth poses");
  const data::Trajectory gt = dataset->groundTruth();
  const eval::AteResult ate =
      eval::computeAte(gt, est, {a.alignment, a.max_dt_s}, a.dataset + " (ground truth)", a.trajectory.string());

  std::vector<Eigen::Vector3f> points;
  points.reserve(model.size());
  for (const auto& p : model) points.push_back(p.position_w);
  points = eval::transformPoints(points, ate.transform);
  // Models of other densities compared by the surface they cover, not by how many points each puts there.
  if (a.model_voxel_m > 0) points = eval::voxelDownsample(points, a.model_voxel_m);
  const double read_s = secondsSince(start);

  // The reference over the run's time span only (a run of the first N frames is not incomplete for the rest).
  const auto reference_start = std::chrono::steady_clock::now();
  eval::SurfaceReferenceSettings rs;
  rs.frame_stride = a.stride;
  rs.voxel_m = a.voxel_m;
  rs.max_depth_m = a.max_depth_m;
  rs.from_s = est.front().timestamp_s - a.max_dt_s;
  rs.to_s = est.back().timestamp_s + a.max_dt_s;
  const eval::SurfaceReference reference = eval::buildSurfaceReference(*dataset, rs, a.dataset);
  const double reference_s = secondsSince(reference_start);

  eval::SurfaceMetricsOptions mo;
  mo.search_cap_m = a.cap_m;
  const eval::SurfaceMetrics m =
      eval::compareToSurface(points, reference.points_w, mo, a.model.string(), "reference surface");

  SurfaceEvaluation out;
  std::string& p = out.printed;
  util::appendf(p,
                "model %s: %zu points, into the ground-truth frame by the %s alignment of %s (%zu poses matched): "
                "scale %.4f, ATE rmse %.4f m\n",
                a.model.string().c_str(), points.size(), eval::toString(a.alignment).c_str(),
                a.trajectory.string().c_str(), ate.num_matched, ate.transform.scale, ate.error_m.rmse);
  util::appendf(p, "reference: %zu points (%.0f mm voxels) from the depth of %zu frames (every %d, depth %.1f-%.1f m",
                reference.points_w.size(), 1000 * rs.voxel_m, reference.frames_used, rs.frame_stride, rs.min_depth_m,
                rs.max_depth_m);
  if (reference.frames_without_pose > 0)
    util::appendf(p, "; %zu without a pose left out", reference.frames_without_pose);
  p += ")\n" + eval::formatSurfaceTable(m);
  const double total_s = secondsSince(start);
  util::appendf(p, "time: %.2f s (inputs and alignment %.2f s, reference %.2f s, nearest neighbours %.2f s)\n", total_s,
                read_s, reference_s, m.seconds);

  nlohmann::json alignment_json = ate.transform.toJson();
  alignment_json["alignment"] = eval::toString(a.alignment);
  alignment_json["num_matched"] = ate.num_matched;
  alignment_json["ate_rmse_m"] = ate.error_m.rmse;
  nlohmann::json reference_json = reference.toJson();
  reference_json["seconds"] = reference_s;
  out.json = {{"metric", "surface"},
              {"dataset", a.dataset},
              {"model_file", a.model.string()},
              {"model_voxel_m", a.model_voxel_m},
              {"trajectory", a.trajectory.string()},
              {"alignment", alignment_json},
              {"reference", reference_json},
              {"model", m.toJson()},
              {"seconds", total_s}};
  return out;
}

}  // namespace cnnslam::system
