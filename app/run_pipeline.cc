// The pipeline on one input, for `cnnslam run` and `cnnslam demo` (see run_pipeline.h): the input, the
// frame loop, and the files; the system itself is cnnslam::System.
#include "run_pipeline.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cnnslam/eval/plot_svg.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/io/video_source.h"
#include "cnnslam/system/model_builder.h"
#include "cnnslam/system/run_evaluation.h"
#include "cnnslam/system/system_config.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/process_memory.h"
#include "cnnslam/viewer/viewer_state.h"
#include "cnnslam/viewer/web_server.h"
#include "progress.h"

namespace cnnslam::app {
namespace fs = std::filesystem;

namespace {
std::atomic<bool> g_interrupted{false};
void onSigint(int) { g_interrupted = true; }
}  // namespace

RunOutcome runPipeline(const RunArgs& args) {
  const fs::path out(args.out);
  {
    // Check the output folder's parent first, create the folder only once the input has opened.
    std::error_code ec;
    const fs::path parent = fs::absolute(out).parent_path();
    if (!fs::is_directory(parent, ec)) throw Error(out, "parent folder " + parent.string() + " does not exist");
    if (fs::exists(out, ec) && !fs::is_directory(out, ec)) throw Error(out, "is a file, not an output folder");
  }
  std::unique_ptr<io::FrameSource> source;
  io::Dataset* dataset = nullptr;
  std::optional<std::string> calib;
  if (!args.calib.empty()) calib = args.calib;
  if (!args.dataset.empty()) {
    io::DatasetOptions options;
    options.camera_yaml = calib;
    options.max_frames = args.max_frames;
    auto ds = io::openDataset(args.dataset, options);
    dataset = ds.get();
    source = std::move(ds);
  } else if (!args.video.empty()) {
    source = io::VideoSource::openFile(args.video, calib);
  } else {
    source = io::VideoSource::openCamera(args.camera, calib);
  }
  system::SystemInput input;
  input.has_depth = dataset && dataset->hasDepth();
  input.describe = dataset ? args.dataset : source->describe();
  // The key-frames' maps are kept in memory only where there is something to evaluate them against.
  system::KeyframeMapOptions maps;
  maps.folder = out / "keyframes";
  maps.keep = system::KeyframeMapOptions::Keep::ForEvaluation;
  // Creating the system loads the networks (and checks their cards) before anything is written.
  system::System slam(source->camera(), args.config, input, maps);
  if (!args.load_map.empty()) slam.loadMap(args.load_map);
  if (!args.save_map.empty()) slam.recordMap();
  // With a network, the dataset's depth is read only for the evaluation, at the key-frames, after the run.
  if (dataset) dataset->setStreamDepth(slam.mode() != "cnn");
  {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (!fs::is_directory(out, ec)) throw Error(out, "cannot create the output folder");
  }
  spdlog::info("input: {}", source->describe());
  // The browser viewer: a sink of the system's, served from a thread of its own while the run goes.
  std::unique_ptr<viewer::ViewerState> view;
  std::unique_ptr<viewer::WebServer> server;
  if (args.serve_port >= 0) {
    view = std::make_unique<viewer::ViewerState>(slam.processingCamera());
    slam.addSink(view.get());
    server = std::make_unique<viewer::WebServer>(*view, args.serve_address, args.serve_port);
    std::printf("cnnslam run: the viewer is at %s\n", server->url().c_str());
    std::fflush(stdout);
  }
  if (args.anchor_to_gt) {
    if (!dataset || !dataset->hasGroundTruth())
      throw Error(source->describe() + ": --anchor-to-gt needs a dataset with ground truth");
    const data::Frame first = dataset->frame(0);
    if (!first.T_w_c_gt) throw Error(first.image_path + ": --anchor-to-gt: the first frame has no ground-truth pose");
    slam.setInitialPose(*first.T_w_c_gt);
  }

  g_interrupted = false;
  auto previous = std::signal(SIGINT, onSigint);
  const size_t total = dataset ? dataset->size() : 0;
  Progress progress(total, !args.no_progress && ::isatty(STDERR_FILENO));
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start_s = util::processCpuSeconds();
  std::string ended = "completed";
  bool failed = false;
  try {
    while (!g_interrupted) {
      if (args.max_frames >= 0 && slam.stats().frames >= args.max_frames) break;
      std::optional<data::Frame> frame = source->next();
      if (!frame) break;
      if (view) view->setCurrentImage(frame->image_bgr);
      slam.track(*frame);
      progress.update(static_cast<size_t>(slam.stats().frames), slam.stats().keyframes, slam.stats().lost_frames);
    }
    if (g_interrupted) ended = "interrupted";
  } catch (const std::exception& e) {
    // Keep what was gathered: the files below are still written, and run.json says how the run ended.
    ended = std::string("error: ") + e.what();
    spdlog::error("{}", e.what());
    failed = true;
  }
  std::signal(SIGINT, previous);
  const std::string finish_error = slam.finish(failed);
  if (!finish_error.empty() && !failed) ended = "error: " + finish_error;
  progress.finish();
  if (view) view->setStatus(ended);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu_s = util::processCpuSeconds() - cpu_start_s;

  io::writeTrajectoryTum(out / "trajectory.txt", slam.trajectory(),
                         slam.graphUsed() ? "cnnslam trajectory, every frame, after the pose graph"
                                          : "cnnslam trajectory, every frame (the odometry's)");
  if (slam.hasGraph())
    io::writeTrajectoryTum(out / "trajectory_odometry.txt", slam.odometryTrajectory(),
                           "cnnslam odometry trajectory, every frame, before the pose graph");
  io::writeTrajectoryTum(out / "keyframes.txt", slam.keyframeTrajectory(), "cnnslam key-frame poses");
  if (!args.save_map.empty()) {
    try {
      slam.saveMap(args.save_map);
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      if (ended == "completed" || ended == "interrupted") ended = std::string("error: ") + e.what();
    }
  }

  const std::string model_error = slam.buildModel();
  if (!model_error.empty() && (ended == "completed" || ended == "interrupted")) ended = "error: " + model_error;
  nlohmann::json run = slam.report();
  try {
    if (run.contains("global_model")) {
      slam.model().write(out);
      const nlohmann::json& m = run["global_model"];
      std::printf("  global model: %zu points from %d key-frames (%zu seen by several)", m["points"].get<size_t>(),
                  m["keyframes"].get<int>(), m["multi_view_points"].get<size_t>());
      if (m.contains("semantic"))
        std::printf("; %.1f%% of multi-view points keep one label across key-frames",
                    100 * m["semantic"]["consistent_label_share"].get<double>());
      std::printf("\n");
    }
  } catch (const std::exception& e) {
    spdlog::error("global model: {}", e.what());
    if (ended == "completed" || ended == "interrupted") ended = std::string("error: ") + e.what();
  }
  const auto& stats = slam.stats();
  run["input"] = source->describe();
  run["ended"] = ended;
  run["requested_depth_source"] = args.config.depth_source;
  // The whole configuration, so that the run can be repeated from this file (cnnslam run --config).
  run["config"] = system::configToJson(args.config);
  run["keyframe_maps"] = {{"folder", "keyframes"},
                          {"depth_png_factor", maps.depth_png_factor},
                          {"files", "kf_NNNNNN_{depth,sigma,network}.png: 16-bit, value / 5000 = depth (or its "
                                    "standard deviation) in map units, metres when metric; _depth_color.png"}};
  run["anchored_to_ground_truth"] = args.anchor_to_gt;
  run["timing"]["wall_s"] = wall_s;
  run["timing"]["cpu_s"] = cpu_s;  // all threads, the run itself (the evaluation after it not counted)
  run["timing"]["fps"] = wall_s > 0 ? stats.frames / wall_s : 0.0;

  RunOutcome outcome;
  outcome.frames = stats.frames;
  outcome.keyframes = stats.keyframes;
  outcome.lost_frames = stats.lost_frames;
  outcome.fps = wall_s > 0 ? stats.frames / wall_s : 0.0;
  outcome.ended = ended;
  const nlohmann::json& stages = run["timing"]["stages"];
  std::printf("cnnslam run: %s\n", ended.c_str());
  std::printf("  key-frame depth: %s\n", slam.depthDescription().c_str());
  std::printf("  frames %d, key-frames %d, lost %d, recoveries %d, relocalisations %d, re-initialisations %d\n",
              stats.frames, stats.keyframes, stats.lost_frames, stats.recoveries, stats.relocalisations,
              stats.reinitialisations);
  std::printf("  %.1f fps overall (%.2f s); tracking median %.2f ms/frame; peak memory %.0f MiB\n", outcome.fps,
              wall_s, run["timing"]["tracking_ms_median"].get<double>(), util::peakMemoryMib());
  std::printf("  time per stage (s): align %.2f, refine %.2f, key-frames %.2f, pyramid %.2f, preprocess %.2f\n",
              stages["align"]["total_s"].get<double>(), stages["refine"]["total_s"].get<double>(),
              stages["keyframe"]["total_s"].get<double>(), stages["pyramid"]["total_s"].get<double>(),
              stages["preprocess"]["total_s"].get<double>());

  bool wrote_eval = false;
  try {
    if (dataset) {
      const system::RunEvaluation ev = system::evaluateRun(slam, *dataset);
      if (ev.has_ate()) {
        std::printf("%s", ev.printed.c_str());
        util::writeTextAtomic(out / "eval.json", ev.eval.dump(2) + "\n");
        wrote_eval = true;
        run["ate_rmse_m"] = ev.ate_rmse_m;
        if (!ev.ate_rmse_m_odometry.is_null()) run["ate_rmse_m_odometry"] = ev.ate_rmse_m_odometry;
        for (const auto& r : ev.ate) {
          if (r.alignment == eval::Alignment::SE3) outcome.ate_se3_rmse_m = r.error_m.rmse;
          if (r.alignment == eval::Alignment::Sim3) outcome.ate_sim3_rmse_m = r.error_m.rmse;
        }
        outcome.has_ate = true;
        eval::writeTrajectoryPlotSvg(out / "trajectory.svg", ev.ate.size() > 1 ? ev.ate[1] : ev.ate[0],
                                     ev.ground_truth, "cnnslam " + slam.mode() + " vs ground truth");
      }
    }
  } catch (const std::exception& e) {
    // The run's own outputs stand; run.json says what could not be evaluated.
    spdlog::error("evaluation: {}", e.what());
    run["evaluation_error"] = e.what();
  }
  util::writeTextAtomic(out / "run.json", run.dump(2) + "\n");
  std::printf("  wrote %s/{trajectory.txt%s, keyframes.txt, keyframes/, map.ply%s, run.json%s}\n", out.string().c_str(),
              slam.hasGraph() ? ", trajectory_odometry.txt" : "",
              run.contains("global_model") && run["global_model"].contains("semantic") ? ", map_semantic.ply" : "",
              wrote_eval ? ", eval.json, trajectory.svg" : "");
  if (ended != "completed" && ended != "interrupted") throw Error("run ended early: " + ended.substr(7));
  return outcome;
}

}  // namespace cnnslam::app
