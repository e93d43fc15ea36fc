#include "cnnslam/system/run_files.h"

#include <spdlog/spdlog.h>

#include <functional>

#include "cnnslam/eval/plot_svg.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/system/model_builder.h"
#include "cnnslam/system/system_config.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/process_memory.h"
#include "cnnslam/util/text.h"

namespace cnnslam::system {
namespace fs = std::filesystem;

const std::vector<std::string>& runOutputNames() {
  static const std::vector<std::string> names = {
      "trajectory.txt", "trajectory_odometry.txt", "keyframes.txt", "keyframes", "map.ply", "map_mesh.ply",
      "map_semantic.ply", "run.json", "eval.json", "trajectory.svg"};
  return names;
}

void prepareRunFolder(const fs::path& out, bool overwrite) {
  std::error_code ec;
  const fs::path parent = fs::absolute(out).parent_path();
  if (!fs::is_directory(parent, ec)) throw Error(out, "parent folder " + parent.string() + " does not exist");
  if (fs::exists(out, ec) && !fs::is_directory(out, ec)) throw Error(out, "is a file, not an output folder");
  // A second run into the same folder would mix its files with the first's (a map_semantic.ply of an
  // earlier run surviving): refused unless asked for, and then the earlier run's outputs go first.
  if (!fs::is_directory(out, ec) || fs::is_empty(out, ec)) return;
  if (!overwrite)
    throw Error(out, "output folder is not empty (an earlier run?); pass --overwrite (Python: overwrite=True) to "
                     "replace its outputs, or choose another folder");
  if (const int n = util::removeTempFiles(out))
    spdlog::info("{}: removed {} temporary file(s) an earlier run left (killed, or a full disk)", out.string(), n);
  int cleared = 0;
  for (const std::string& name : runOutputNames()) {
    std::error_code rm;
    cleared += fs::remove_all(out / name, rm) > 0;
  }
  if (cleared) spdlog::info("{}: --overwrite: removed {} output(s) of an earlier run", out.string(), cleared);
}

RunFiles writeRunFiles(System& slam, const fs::path& out, io::Dataset* dataset) {
  RunFiles files;
  const auto output = [&](const std::string& name, const std::function<void()>& write) {
    try {
      write();
      files.written.push_back(name);
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      files.errors.push_back(e.what());
    }
  };
  // The trajectories first: they are what a model that fails to build must not take with it.
  output("trajectory.txt", [&] {
    io::writeTrajectoryTum(out / "trajectory.txt", slam.trajectory(),
                           slam.graphUsed() ? "cnnslam trajectory, every frame, after the pose graph"
                                            : "cnnslam trajectory, every frame (the odometry's)");
  });
  if (slam.hasGraph())
    output("trajectory_odometry.txt", [&] {
      io::writeTrajectoryTum(out / "trajectory_odometry.txt", slam.odometryTrajectory(),
                             "cnnslam odometry trajectory, every frame, before the pose graph");
    });
  output("keyframes.txt",
         [&] { io::writeTrajectoryTum(out / "keyframes.txt", slam.keyframeTrajectory(), "cnnslam key-frame poses"); });

  files.model_error = slam.buildModel();
  if (files.model_error.empty()) {
    try {
      for (const std::string& file : slam.model().write(out)) files.written.push_back(file);
    } catch (const std::exception& e) {
      spdlog::error("global model: {}", e.what());
      files.errors.push_back(e.what());
    }
  }

  bool plotted_against_gt = false;
  try {
    if (dataset) {
      RunEvaluation ev = evaluateRun(slam, *dataset);
      if (ev.has_ate()) {
        output("eval.json", [&] { util::writeTextAtomic(out / "eval.json", ev.eval.dump(2) + "\n"); });
        // Sim(3) where the map has no metric scale, else SE(3).
        const eval::Alignment shown = slam.metricMap() ? eval::Alignment::SE3 : eval::Alignment::Sim3;
        const eval::AteResult* plotted = &ev.ate.front();
        for (const auto& r : ev.ate)
          if (r.alignment == shown) plotted = &r;
        output("trajectory.svg", [&] {
          eval::writeTrajectoryPlotSvg(out / "trajectory.svg", *plotted, ev.ground_truth,
                                       "cnnslam " + slam.mode() + " vs ground truth (" + eval::toString(shown) + ")");
        });
        plotted_against_gt = true;
        files.evaluation = std::move(ev);
      }
    }
  } catch (const std::exception& e) {
    // The run's own outputs stand; the caller says what could not be evaluated.
    spdlog::error("evaluation: {}", e.what());
    files.evaluation_error = e.what();
  }
  if (!plotted_against_gt && !slam.trajectory().empty())
    output("trajectory.svg", [&] {
      util::writeTextAtomic(out / "trajectory.svg",
                            eval::trajectoryPlotSvg(slam.trajectory(), "cnnslam " + slam.mode() + " (no ground truth)"));
    });
  return files;
}

bool endedFine(const std::string& ended) { return ended == "completed" || ended.rfind("interrupted", 0) == 0; }

std::string judgeEnding(const std::string& ended, const OdometryStats& st) {
  if (!endedFine(ended)) return ended;
  if (st.frames == 0) return ended == "completed" ? "failed: the input gave no frames" : ended;
  if (2 * st.lost_frames > st.frames)
    return "failed: " + std::to_string(st.lost_frames) + " of " + std::to_string(st.frames) +
           " frames lost (the log says why for each)";
  return ended;
}

std::string endingAfterFiles(const std::string& ended, const RunFiles& files) {
  if (!endedFine(ended)) return ended;
  if (!files.errors.empty()) return "error: " + files.errors.front();
  if (!files.model_error.empty()) return "error: " + files.model_error;
  return ended;
}

nlohmann::json runJson(const System& slam, const RunFiles& files, const std::string& input, const std::string& ended) {
  nlohmann::json run = slam.report();
  run["input"] = input;
  run["ended"] = ended;
  run["config"] = configToJson(slam.config());
  if (files.evaluation) {
    run["ate_rmse_m"] = files.evaluation->ate_rmse_m;
    if (!files.evaluation->ate_rmse_m_odometry.is_null()) run["ate_rmse_m_odometry"] = files.evaluation->ate_rmse_m_odometry;
  }
  // The run's own outputs stand; run.json says what could not be evaluated.
  if (!files.evaluation_error.empty()) run["evaluation_error"] = files.evaluation_error;
  return run;
}

std::string runSummary(const System& system, const RunFiles& files, const nlohmann::json& run, double wall_s) {
  std::string p;
  if (run.contains("global_model") && files.model_error.empty()) {
    const nlohmann::json& m = run.at("global_model");
    util::appendf(p, "  global model: %zu points from %d key-frames (%zu seen by several)",
                  m.at("points").get<size_t>(), m.at("keyframes").get<int>(), m.at("multi_view_points").get<size_t>());
    if (m.contains("mesh")) util::appendf(p, "; mesh: %zu triangles", m.at("mesh").at("triangles").get<size_t>());
    if (m.contains("semantic"))
      util::appendf(p, "; %.1f%% of multi-view points keep one label across key-frames",
                    100 * m.at("semantic").at("consistent_label_share").get<double>());
    p += "\n";
  }
  const OdometryStats& stats = system.stats();
  const nlohmann::json& timing = run.at("timing");
  const nlohmann::json& stages = timing.at("stages");
  util::appendf(p, "  key-frame depth: %s\n", system.depthDescription().c_str());
  util::appendf(p, "  frames %d, key-frames %d, lost %d, recoveries %d, relocalisations %d, re-initialisations %d\n",
                stats.frames, stats.keyframes, stats.lost_frames, stats.recoveries, stats.relocalisations,
                stats.reinitialisations);
  util::appendf(p, "  %.1f fps overall (%.2f s); tracking median %.2f ms/frame; peak memory %.0f MiB\n",
                wall_s > 0 ? stats.frames / wall_s : 0.0, wall_s, timing.at("tracking_ms_median").get<double>(),
                util::peakMemoryMib());
  util::appendf(p, "  time per stage (s): align %.2f, refine %.2f, key-frames %.2f, pyramid %.2f, preprocess %.2f\n",
                stages.at("align").at("total_s").get<double>(), stages.at("refine").at("total_s").get<double>(),
                stages.at("keyframe").at("total_s").get<double>(), stages.at("pyramid").at("total_s").get<double>(),
                stages.at("preprocess").at("total_s").get<double>());
  if (files.evaluation) p += files.evaluation->printed;
  return p;
}

}  // namespace cnnslam::system
