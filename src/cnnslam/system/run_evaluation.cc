#include "cnnslam/system/run_evaluation.h"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <map>

#include <opencv2/imgproc.hpp>

#include "cnnslam/eval/report.h"
#include "cnnslam/system/keyframe_maps.h"
#include "cnnslam/system/model_builder.h"
#include "cnnslam/util/error.h"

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
  if (out.ate_rmse_m_odometry.contains("sim3")) {
    char line[128];
    std::snprintf(line, sizeof line, "odometry alone (before the pose graph): ATE Sim(3) %.3f m\n",
                  out.ate_rmse_m_odometry["sim3"].get<double>());
    out.printed += line;
  }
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
    if (!ev["global_model"].is_null()) {
      char line[200];
      std::snprintf(line, sizeof line,
                    "global model projected into the key-frames, within 10%% of ground truth: %.1f%% (run scale), "
                    "%.1f%% (per key-frame median scale)\n",
                    100 * ev["global_model"]["within_10_percent_share"].get<double>(),
                    100 * ev["global_model"]["within_10_percent_share_keyframe_median_scale"].get<double>());
      out.printed += line;
    }
  }
  return out;
}

}  // namespace cnnslam::system
