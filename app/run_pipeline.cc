// The pipeline on one input, for `cnnslam run` and `cnnslam demo` (see run_pipeline.h): the input, the
// frame loop, and the files; the system itself is cnnslam::System.
#include "run_pipeline.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cnnslam/io/live_trajectory.h"
#include "cnnslam/system/run_evaluation.h"
#include "cnnslam/system/run_files.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/process_memory.h"
#include "cnnslam/util/status_line.h"
#include "cnnslam/util/stop_signals.h"
#include "cnnslam/viewer/viewer_state.h"
#include "cnnslam/viewer/web_server.h"

namespace cnnslam::app {
namespace fs = std::filesystem;

RunOutcome runPipeline(const RunArgs& args) {
  // From here to the last file: a signal stops the run the same way whatever it is doing.
  util::StopSignals stop_signals;
  stop_signals.keepUntilExit();  // the program ends with the run: a late signal must not kill it either
  spdlog::debug("run: SIGINT, SIGTERM and SIGHUP stop the run from here on, writing its outputs");
  const fs::path out(args.out);
  // The output folder's parent checked first; the folder is created only once the input has opened.
  system::prepareRunFolder(out, args.overwrite);
  io::OpenedInput opened = io::openInput(args.input);
  io::FrameSource* source = opened.source.get();
  io::Dataset* dataset = opened.dataset;
  system::SystemInput input;
  input.has_depth = dataset && dataset->hasDepth();
  input.describe = opened.describe;
  // The key-frames' maps are kept in memory only where there is something to evaluate them against.
  system::KeyframeMapOptions maps;
  maps.folder = out / "keyframes";
  maps.keep = system::KeyframeMapOptions::Keep::ForEvaluation;
  // The viewer shows the model as it is fused while the run goes.
  system::SystemConfig config = args.config;
  if (args.serve_port >= 0) config.live_model.enabled = true;
  // Creating the system loads the networks (and checks their cards) before anything is written.
  system::System slam(source->camera(), config, input, maps);
  if (!args.load_map.empty()) slam.loadMap(args.load_map);
  if (!args.save_map.empty()) slam.recordMap();
  // With a network, the dataset's depth is read only for the evaluation, at the key-frames, after the run.
  if (dataset) dataset->setStreamDepth(slam.mode() != "cnn");
  {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (!fs::is_directory(out, ec)) throw Error(out, "cannot create the output folder");
  }
  // Written as the run goes, so that a hard kill leaves the poses so far and a run.json that says so; the
  // run's final files replace them.
  io::LiveTrajectoryWriter live_trajectory(out / "trajectory.txt",
                                           "cnnslam trajectory, written as the run goes (the odometry's; the run "
                                           "did not finish: see run.json)");
  slam.addSink(&live_trajectory);
  const auto write_running = [&] {
    const auto& st = slam.stats();
    const nlohmann::json running = {
        {"ended", "running"},
        {"input", source->describe()},
        {"counts", {{"frames", st.frames}, {"keyframes", st.keyframes}, {"lost_frames", st.lost_frames}}}};
    util::writeTextAtomic(out / "run.json", running.dump(2) + "\n");
  };
  write_running();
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

  const size_t total = dataset ? dataset->size() : 0;
  util::Progress progress(total, !args.no_progress && ::isatty(STDERR_FILENO));
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start_s = util::processCpuSeconds();
  std::string ended = "completed";
  bool failed = false;
  auto last_running = start;
  try {
    while (!util::StopSignals::requested()) {
      if (args.input.max_frames >= 0 && slam.stats().frames >= args.input.max_frames) break;
      std::optional<data::Frame> frame = source->next();
      if (!frame) break;
      if (view) view->setCurrentImage(frame->image_bgr);
      slam.track(*frame);
      progress.update(static_cast<size_t>(slam.stats().frames), slam.stats().keyframes, slam.stats().lost_frames);
      if (std::chrono::steady_clock::now() - last_running > std::chrono::seconds(5)) {
        write_running();
        last_running = std::chrono::steady_clock::now();
      }
    }
  } catch (const std::exception& e) {
    // Keep what was gathered: the files below are still written, and run.json says how the run ended.
    // Said once on stdout ("cnnslam run: error: ...") and once as the last line on stderr.
    ended = std::string("error: ") + e.what();
    failed = true;
  }
  const std::string finish_error = slam.finish(failed);
  if (!finish_error.empty() && !failed) ended = "error: " + finish_error;
  // A stop asked for at any time before the files (while the networks loaded, or during finish()).
  if (!failed && ended == "completed" && util::StopSignals::requested())
    ended = std::string("interrupted (") + util::StopSignals::name(util::StopSignals::signal()) + ")";
  ended = system::judgeEnding(ended, slam.stats());
  const std::string live_error = live_trajectory.close();
  if (!live_error.empty()) spdlog::warn("{}", live_error);
  progress.finish();
  if (view) view->setStatus(ended);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu_s = util::processCpuSeconds() - cpu_start_s;

  // Each output on its own: one that cannot be written (a full disk) is reported, the others are still
  // tried, and only what was written is listed at the end.
  system::RunFiles files = system::writeRunFiles(slam, out, dataset);
  std::vector<std::string> written = files.written;
  written.push_back("keyframes/");  // written as the run went
  ended = system::endingAfterFiles(ended, files);
  const auto failed_output = [&](const std::string& what) {
    if (system::endedFine(ended)) ended = "error: " + what;
  };
  if (!args.save_map.empty()) {
    try {
      slam.saveMap(args.save_map);
      written.push_back(args.save_map + "/");
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      failed_output(e.what());
    }
  }
  nlohmann::json run = system::runJson(slam, files, source->describe(), ended);
  const auto& stats = slam.stats();
  run["requested_depth_source"] = args.config.depth_source;
  run["keyframe_maps"] = {{"folder", "keyframes"},
                          {"depth_png_factor", maps.depth_png_factor},
                          {"files", "kf_NNNNNN_{depth,sigma,network}.png: 16-bit, value / 5000 = depth (or its "
                                    "standard deviation) in map units, metres when metric; _depth_color.png"}};
  run["anchored_to_ground_truth"] = args.anchor_to_gt;
  run["timing"]["wall_s"] = wall_s;
  run["timing"]["cpu_s"] = cpu_s;  // all threads, the run itself (the evaluation after it not counted)
  const double fps = wall_s > 0 ? stats.frames / wall_s : 0.0;
  run["timing"]["fps"] = fps;

  RunOutcome outcome;
  outcome.frames = stats.frames;
  outcome.keyframes = stats.keyframes;
  outcome.lost_frames = stats.lost_frames;
  outcome.fps = fps;
  outcome.ended = ended;
  std::printf("cnnslam run: %s\n%s", ended.c_str(), system::runSummary(slam, files, run, wall_s).c_str());
  if (files.evaluation) {
    for (const auto& r : files.evaluation->ate) {
      if (r.alignment == eval::Alignment::SE3) outcome.ate_se3_rmse_m = r.error_m.rmse;
      if (r.alignment == eval::Alignment::Sim3) outcome.ate_sim3_rmse_m = r.error_m.rmse;
    }
    outcome.has_ate = true;
  }
  try {
    util::writeTextAtomic(out / "run.json", run.dump(2) + "\n");
    written.push_back("run.json");
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    failed_output(e.what());
  }
  std::string list;
  for (const std::string& name : written) list += (list.empty() ? "" : ", ") + name;
  std::printf("  wrote %s/{%s}\n", out.string().c_str(), list.c_str());
  if (!system::endedFine(ended)) throw Error("run " + ended);
  return outcome;
}

}  // namespace cnnslam::app
