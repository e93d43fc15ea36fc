// The pipeline on one input, for `cnnslam run` and `cnnslam demo` (see run_pipeline.h).
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <map>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/cnn/segmenter.h"
#include "cnnslam/eval/ate.h"
#include "cnnslam/eval/plot_svg.h"
#include "cnnslam/eval/report.h"
#include "cnnslam/eval/stats.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/io/video_source.h"
#include "cnnslam/publish/async_sink.h"
#include "cnnslam/publish/recorder.h"
#include "cnnslam/system/cnn_depth_source.h"
#include "cnnslam/system/keyframe_graph.h"
#include "cnnslam/system/odometry.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/process_memory.h"
#include "keyframe_outputs.h"
#include "model_outputs.h"
#include "progress.h"
#include "run_pipeline.h"

namespace cnnslam::app {
namespace fs = std::filesystem;

namespace {
std::atomic<bool> g_interrupted{false};
void onSigint(int) { g_interrupted = true; }

// Keeps what the pipeline reports for the files written at the end, and logs the first tracking failures.
class RunRecorder : public publish::Recorder {
 public:
  void onFrame(const publish::FrameReport& r) override {
    publish::Recorder::onFrame(r);
    if (!r.tracked && !r.failure.empty()) {
      if (failures_logged_ < 5)
        spdlog::warn("frame {}: tracking failed: {} (usable {:.2f}, residual rms {:.1f})", r.index, r.failure,
                     r.usable_share, r.residual_rms);
      if (++failures_logged_ == 5) spdlog::warn("(further tracking failures are counted in the summary only)");
    }
  }

 private:
  int failures_logged_ = 0;
};

double median(const std::vector<double>& v) { return eval::percentile(v, 0.5); }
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
  const int min_side = image::Pyramid::kMinLevelSize << std::max(0, args.levels - 1);
  if (args.levels < 1 || args.levels > 6)
    throw Error("--levels must be between 1 and 6, got " + std::to_string(args.levels));
  if (args.width < min_side || args.height < min_side || args.width > 4096 || args.height > 4096)
    throw Error("--width/--height must be between " + std::to_string(min_side) + " and 4096 with " +
                std::to_string(args.levels) + " pyramid levels, got " + std::to_string(args.width) + "x" +
                std::to_string(args.height));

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
    if (args.depth_source == "sensor" && !ds->hasDepth())
      throw Error(fs::path(args.dataset), "--depth-source sensor needs depth images, and this dataset has none");
    source = std::move(ds);
  } else if (!args.video.empty()) {
    source = io::VideoSource::openFile(args.video, calib);
  } else {
    source = io::VideoSource::openCamera(args.camera, calib);
  }
  // Monocular: the depth network is loaded (and its card checked) before anything is written.
  std::string mode = args.depth_source;
  std::unique_ptr<cnn::OnnxDepthPredictor> network;
  if (mode == "cnn" || mode == "auto") {
    cnn::OnnxOptions net_options;
    net_options.threads = args.threads;
    try {
      network = std::make_unique<cnn::OnnxDepthPredictor>(cnn::loadModelCard(cnn::resolveModelCardPath(args.model)),
                                                          net_options);
      mode = "cnn";
    } catch (const Error& e) {
      // "auto" falls back to RGB-D when the default network cannot be loaded (its weights are not there, most
      // often), saying why; a card named with --model that fails to load is an error.
      if (mode == "cnn" || args.model != RunArgs{}.model || !dataset || !dataset->hasDepth()) {
        if (mode == "cnn") throw;
        throw Error(std::string(e.what()) + " (monocular mode needs the depth network; give its card with --model, "
                    "or --depth-source sensor for a dataset with depth images)");
      }
      spdlog::warn("no depth network ({}); running in RGB-D mode on the dataset's depth images", e.what());
      mode = "sensor";
    }
  }
  if (mode == "sensor" && !dataset)
    throw Error(source->describe() + ": --depth-source sensor needs a dataset with depth images (videos and "
                "cameras have none)");
  if (mode == "simulated" && (!dataset || !dataset->hasDepth()))
    throw Error(source->describe() + ": --depth-source simulated degrades the dataset's exact depth, and this "
                "input has none");
  // With a network, the dataset's depth is read only for the evaluation, at the key-frames, after the run.
  if (dataset) dataset->setStreamDepth(mode != "cnn");
  system::CnnDepthSettings cnn_settings;
  cnn_settings.propagate = !args.no_propagation;
  cnn_settings.consistency_uncertainty = !args.no_uncertainty;
  const cnn::SimulatedDepthNetwork simulated(cnn::SimulatedDepthSettings::realistic());
  std::unique_ptr<system::KeyframeDepthSource> depth_source;
  if (mode == "cnn") {
    spdlog::info("depth network: {} ({}, card {})", network->card().name, cnn::toString(network->card().output_kind),
                 network->card().card_path.string());
    depth_source = std::make_unique<system::CnnDepthSource>(*network, network->card().name, cnn_settings);
  } else if (mode == "simulated") {
    spdlog::info("depth network: simulated (the dataset's depth degraded as a real network errs; not a network)");
    depth_source = std::make_unique<system::CnnDepthSource>(simulated, cnn_settings);
  } else {
    depth_source = std::make_unique<system::SensorDepthSource>();
  }
  const bool monocular = mode != "sensor";
  // Depth in metres: the sensor, a metric network, and the simulated one (the truth degraded); else the map
  // has a scale of its own that may drift.
  const bool metric_map = !monocular || mode == "simulated" || (network && network->card().isMetric());
  std::unique_ptr<cnn::OnnxSegmenter> segmenter;
  if (!args.semantic_model.empty()) {
    cnn::OnnxOptions seg_options;
    seg_options.threads = args.threads;
    segmenter = std::make_unique<cnn::OnnxSegmenter>(
        cnn::loadModelCard(cnn::resolveModelCardPath(args.semantic_model)), seg_options);
    spdlog::info("segmentation network: {} ({} classes)", segmenter->card().name, segmenter->classNames().size());
  }
  {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (!fs::is_directory(out, ec)) throw Error(out, "cannot create the output folder");
  }
  spdlog::info("input: {}", source->describe());

  system::OdometrySettings settings;
  settings.width = args.width;
  settings.height = args.height;
  settings.pyramid_levels = args.levels;
  settings.keyframes = args.keyframes;
  // The paper's threads by default; --sequential for identical results run to run.
  const bool async = !args.sequential;
  settings.async_keyframes = async;
  // Refinement only where key-frame depth is an estimate: sensor depth is already better than stereo.
  settings.refinement.enabled = monocular && !args.no_refine;
  RunRecorder recorder;
  // The key-frames' maps are kept for the evaluation only where there is something to evaluate against.
  KeyframeOutputs keyframe_outputs(out / "keyframes", 5000.0, monocular && dataset && dataset->hasDepth());
  publish::SinkList sinks;
  sinks.add(&recorder);
  // Writing key-frame maps and fusing (and segmenting) key-frames into the model run off the frame thread.
  publish::AsyncSink keyframe_writer(keyframe_outputs, "key-frame maps");
  sinks.add(&keyframe_writer);
  system::Odometry odometry(source->camera(), settings, *depth_source, sinks);
  ModelOutputs model_outputs(odometry.processingCamera(), segmenter.get());
  publish::AsyncSink model_builder(model_outputs, "global model");
  sinks.add(&model_builder);
  std::unique_ptr<system::KeyframeGraph> graph;
  if (!args.no_graph) {
    system::KeyframeGraphSettings graph_settings;
    // A relative network's map can drift in scale; metric depth (a metric network, the sensor) cannot.
    graph_settings.optimise_scale = !metric_map;
    graph_settings.loop_closure = !args.no_loops;
    // Rotations from features beat direct tracking's only on a network's depth, which bends them; with the
    // sensor's depth the tracking's are better (RGB-D on 7-Scenes: 0.040 m ATE with them, 0.033 m without).
    graph_settings.feature_rotations = mode == "cnn";
    // The bundle adjustment where depth is an estimate; with the sensor's it only adds noise (RGB-D on
    // 7-Scenes: ATE Sim(3) 0.038 m with it, 0.033 m without).
    if (args.no_bundle || mode == "sensor") graph_settings.bundle_window = 0;
    // On a network's depth, direct alignment of two key-frames is bent as the tracking is; with the bundle
    // adjustment's edges, view-overlap edges only add that (7-Scenes, five key-frame spacings, --sequential:
    // ATE Sim(3) 0.082 m with two per key-frame, 0.077 m without), and cost the worker time.
    if (mode == "cnn") graph_settings.view_candidates = 0;
    graph = std::make_unique<system::KeyframeGraph>(odometry.processingCamera(), settings.pyramid_levels,
                                                    settings.tracker, settings.selection, graph_settings);
    sinks.add(graph.get());
  }
  if (args.anchor_to_gt) {
    if (!dataset || !dataset->hasGroundTruth())
      throw Error(source->describe() + ": --anchor-to-gt needs a dataset with ground truth");
    const data::Frame first = dataset->frame(0);
    if (!first.T_w_c_gt) throw Error(first.image_path + ": --anchor-to-gt: the first frame has no ground-truth pose");
    odometry.setInitialPose(*first.T_w_c_gt);
  }

  g_interrupted = false;
  auto previous = std::signal(SIGINT, onSigint);
  const size_t total = dataset ? dataset->size() : 0;
  Progress progress(total, !args.no_progress && ::isatty(STDERR_FILENO));
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start_s = util::processCpuSeconds();
  std::string ended = "completed";
  try {
    while (!g_interrupted) {
      if (args.max_frames >= 0 && odometry.stats().frames >= args.max_frames) break;
      std::optional<data::Frame> frame = source->next();
      if (!frame) break;
      odometry.process(*frame);
      keyframe_writer.check();  // a full disk, say: stop now rather than at the end
      model_builder.check();
      progress.update(static_cast<size_t>(odometry.stats().frames), odometry.stats().keyframes,
                      odometry.stats().lost_frames);
    }
    if (g_interrupted) ended = "interrupted";
    odometry.finish();
  } catch (const std::exception& e) {
    // Keep what was gathered: the files below are still written, and run.json says how the run ended.
    ended = std::string("error: ") + e.what();
    spdlog::error("{}", e.what());
    try {
      odometry.finish();  // the active key-frame's final depth still goes into keyframes/ and the model
    } catch (const std::exception& e2) {
      spdlog::warn("after the error, the last key-frame could not be finished: {}", e2.what());
    }
  }
  std::signal(SIGINT, previous);
  for (publish::AsyncSink* worker : {&keyframe_writer, &model_builder}) {
    try {
      worker->flush();
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      if (ended == "completed" || ended == "interrupted") ended = std::string("error: ") + e.what();
    }
  }
  // The graph's last key-frames are part of the run's time.
  std::string graph_error;
  if (graph) {
    try {
      graph->finish();
    } catch (const std::exception& e) {
      graph_error = e.what();
    }
  }
  progress.finish();
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu_s = util::processCpuSeconds() - cpu_start_s;

  // The pose graph's trajectory: every frame re-placed with its key-frame's optimised pose. If the graph
  // failed, the odometry's trajectory stands, and run.json says so.
  data::Trajectory trajectory = recorder.trajectory, keyframe_poses = recorder.keyframes;
  nlohmann::json graph_json;
  bool graph_used = false;
  if (graph) {
    try {
      if (!graph_error.empty()) throw Error(graph_error);
      trajectory = graph->trajectory();
      keyframe_poses = graph->keyframeTrajectory();
      const std::map<int, geometry::Sim3> poses = graph->keyframePoses();
      model_outputs.setKeyframePoses(poses);
      std::map<int, double> scales;
      for (const auto& [id, S] : poses) scales[id] = S.scale();
      keyframe_outputs.setKeyframeScales(scales);
      // Each key-frame's depth corrected by the bundle adjustment's points in it (depth/depth_correction.h).
      std::map<int, depth::ChosenCorrection> corrections;
      int on_network = 0;
      if (!args.no_depth_correction)
        for (const auto& [id, samples] : graph->bundleDepthSamples())
          if (auto c = depth::fitDepthCorrectionOnBest(samples.on_refined, samples.on_network)) {
            on_network += c->base == depth::CorrectionBase::Network;
            corrections.emplace(id, *c);
          }
      std::string correction_error;
      try {
        // The model first: it is in memory; the maps' files may fail (a full disk), leaving each file valid.
        model_outputs.applyDepthCorrections(corrections);
        keyframe_outputs.applyDepthCorrections(corrections);
      } catch (const std::exception& e) {
        correction_error = e.what();
        spdlog::error("key-frame depth correction: {}", correction_error);
      }
      const system::KeyframeGraphStats gs = graph->stats();
      graph_json = {{"keyframes", gs.keyframes},
                    {"tracking_edges", gs.tracking_edges},
                    {"view_edges", gs.view_edges},
                    {"loop_edges", gs.loop_edges},
                    {"feature_rotations", gs.feature_rotations},
                    {"rotation_edges", gs.rotation_edges},
                    {"bundle_adjustments", gs.bundle_adjustments},
                    {"bundle_edges", gs.bundle_edges},
                    {"bundle_edges_rejected", gs.bundle_edges_rejected},
                    {"bundle_loop_edges", gs.bundle_loop_edges},
                    {"bundle_s", gs.bundle_s},
                    {"depth_corrections", corrections.size()},
                    {"depth_corrections_on_network", on_network},
                    {"depth_correction_error", correction_error},
                    {"view_alignments_tried", gs.view_attempts},
                    {"loop_candidates", gs.loop_candidates},
                    {"alignments_rejected", gs.rejected_alignments},
                    {"edges_rejected_by_optimiser", gs.rejected_edges},
                    {"optimisations", gs.optimisations},
                    {"worker_s", gs.work_s},
                    {"optimise_s", gs.optimise_s},
                    {"loops", gs.loops},
                    {"scale_optimised", !metric_map}};
      spdlog::info("pose graph: {} key-frames, {} view edges, {} loop edges ({} rejected by the optimiser)",
                   gs.keyframes, gs.view_edges, gs.loop_edges, gs.rejected_edges);
      graph_used = true;
    } catch (const std::exception& e) {
      spdlog::error("{}; the trajectory is the odometry's", e.what());
      graph_json = {{"error", e.what()}};
    }
  }
  const auto& stats = odometry.stats();
  io::writeTrajectoryTum(out / "trajectory.txt", trajectory,
                         graph_used ? "cnnslam trajectory, every frame, after the pose graph"
                                    : "cnnslam trajectory, every frame (the odometry's)");
  if (graph)
    io::writeTrajectoryTum(out / "trajectory_odometry.txt", recorder.trajectory,
                           "cnnslam odometry trajectory, every frame, before the pose graph");
  io::writeTrajectoryTum(out / "keyframes.txt", keyframe_poses, "cnnslam key-frame poses");

  nlohmann::json run;
  try {
    run["global_model"] = model_outputs.write(out);
  } catch (const std::exception& e) {
    spdlog::error("global model: {}", e.what());
    if (ended == "completed" || ended == "interrupted") ended = std::string("error: ") + e.what();
  }
  run["input"] = source->describe();
  run["ended"] = ended;
  run["depth_source"] = mode;
  run["requested_depth_source"] = args.depth_source;
  if (monocular)
    run["depth_network"] = {{"name", network ? network->card().name : std::string("simulated")},
                            {"card", network ? network->card().card_path.string() : std::string()},
                            {"refinement", !args.no_refine},
                            {"propagation", !args.no_propagation},
                            {"consistency_uncertainty", !args.no_uncertainty}};
  run["keyframe_maps"] = {{"folder", "keyframes"},
                          {"depth_png_factor", 5000},
                          {"files", "kf_NNNNNN_{depth,sigma,network}.png: 16-bit, value / 5000 = depth (or its "
                                    "standard deviation) in map units, metres when metric; _depth_color.png"}};
  run["anchored_to_ground_truth"] = args.anchor_to_gt;
  run["pose_graph"] = graph ? graph_json : nlohmann::json{{"enabled", false}};
  run["keyframe_depth_in_background"] = async;
  run["processing"] = {{"width", args.width}, {"height", args.height}, {"levels", args.levels}};
  run["counts"] = {{"frames", stats.frames},         {"keyframes", stats.keyframes},
                   {"lost_frames", stats.lost_frames}, {"recoveries", stats.recoveries},
                   {"duplicate_frames", stats.duplicate_frames},
                   {"hypothesis_recoveries", stats.hypothesis_recoveries},
                   {"relocalisations", stats.relocalisations}, {"reinitialisations", stats.reinitialisations},
                   {"keyframe_depth_failures", stats.keyframe_depth_failures},
                   {"refined_frames", stats.refined_frames}, {"refined_pixels", stats.refined_pixels}};
  // Quality over frames tracked against an existing key-frame (a new key-frame's own frame says nothing).
  std::vector<double> tracking_ms, usable_share, residual_rms;
  for (const auto& r : recorder.frames) {
    tracking_ms.push_back(r.tracking_ms);
    if (r.tracked && !r.new_keyframe) {
      usable_share.push_back(r.usable_share);
      residual_rms.push_back(r.residual_rms);
    }
  }
  // Where the time went: per stage, the total over the run and the median per frame.
  nlohmann::json stages;
  const std::pair<const char*, double publish::FrameReport::*> stage_fields[] = {
      {"preprocess", &publish::FrameReport::preprocess_ms}, {"pyramid", &publish::FrameReport::pyramid_ms},
      {"align", &publish::FrameReport::align_ms},           {"keyframe", &publish::FrameReport::keyframe_ms},
      {"refine", &publish::FrameReport::refine_ms}};
  for (const auto& [name, field] : stage_fields) {
    std::vector<double> v;
    double total = 0;
    for (const auto& r : recorder.frames) {
      v.push_back(r.*field);
      total += r.*field;
    }
    stages[name] = {{"total_s", total / 1000.0}, {"median_ms", median(v)}};
  }
  run["timing"] = {{"wall_s", wall_s},
                   {"cpu_s", cpu_s},  // all threads, the run itself (the evaluation after it not counted)
                   {"fps", wall_s > 0 ? stats.frames / wall_s : 0.0},
                   {"tracking_ms_median", median(tracking_ms)},
                   {"stages", stages},
                   {"peak_memory_mib", util::peakMemoryMib()}};
  run["tracking_quality"] = {{"usable_share_p10", eval::percentile(usable_share, 0.1)},
                             {"usable_share_median", median(usable_share)},
                             {"residual_rms_median", median(residual_rms)},
                             {"residual_rms_p90", eval::percentile(residual_rms, 0.9)}};
  run["keyframe_frames"] = recorder.keyframe_frames;

  RunOutcome outcome;
  outcome.frames = stats.frames;
  outcome.keyframes = stats.keyframes;
  outcome.lost_frames = stats.lost_frames;
  outcome.fps = wall_s > 0 ? stats.frames / wall_s : 0.0;
  outcome.ended = ended;
  std::printf("cnnslam run: %s\n", ended.c_str());
  std::printf("  key-frame depth: %s\n",
              mode == "sensor" ? "the dataset's depth images (RGB-D)"
                               : ((network ? network->card().name : std::string("simulated network")) +
                                  (args.no_refine ? ", not refined" : ", refined by stereo"))
                                     .c_str());
  std::printf("  frames %d, key-frames %d, lost %d, recoveries %d, relocalisations %d, re-initialisations %d\n",
              stats.frames, stats.keyframes, stats.lost_frames, stats.recoveries, stats.relocalisations,
              stats.reinitialisations);
  std::printf("  %.1f fps overall (%.2f s); tracking median %.2f ms/frame; peak memory %.0f MiB\n",
              wall_s > 0 ? stats.frames / wall_s : 0.0, wall_s, median(tracking_ms), util::peakMemoryMib());
  std::printf("  time per stage (s): align %.2f, refine %.2f, key-frames %.2f, pyramid %.2f, preprocess %.2f\n",
              stages["align"]["total_s"].get<double>(), stages["refine"]["total_s"].get<double>(),
              stages["keyframe"]["total_s"].get<double>(), stages["pyramid"]["total_s"].get<double>(),
              stages["preprocess"]["total_s"].get<double>());

  bool wrote_eval = false;
  try {
    if (dataset && dataset->hasGroundTruth() && trajectory.size() >= 3) {
      const data::Trajectory gt = dataset->groundTruth();
      nlohmann::json ev;
      std::vector<eval::AteResult> results;
      for (auto alignment : {eval::Alignment::None, eval::Alignment::SE3, eval::Alignment::Sim3}) {
        eval::AteOptions o;
        o.alignment = alignment;
        try {
          results.push_back(eval::computeAte(gt, trajectory, o, "ground truth", "trajectory.txt"));
          ev["ate"][eval::toString(alignment)] = results.back().toJson(false);
          if (graph) {
            // What the pose graph bought: the odometry alone, measured the same way.
            const eval::AteResult odo =
                eval::computeAte(gt, recorder.trajectory, o, "ground truth", "trajectory_odometry.txt");
            ev["ate_odometry"][eval::toString(alignment)] = odo.toJson(false);
            run["ate_rmse_m_odometry"][eval::toString(alignment)] = odo.error_m.rmse;
          }
        } catch (const Error& e) {
          spdlog::warn("ATE ({}): {}", eval::toString(alignment), e.what());
        }
      }
      if (!results.empty()) {
        std::printf("%s", eval::formatAteTable(results).c_str());
        if (graph && run.contains("ate_rmse_m_odometry") && run["ate_rmse_m_odometry"].contains("sim3"))
          std::printf("odometry alone (before the pose graph): ATE Sim(3) %.3f m\n",
                      run["ate_rmse_m_odometry"]["sim3"].get<double>());
        util::writeTextAtomic(out / "eval.json", ev.dump(2) + "\n");
        wrote_eval = true;
        run["ate_rmse_m"] = {};
        for (const auto& r : results) {
          run["ate_rmse_m"][eval::toString(r.alignment)] = r.error_m.rmse;
          if (r.alignment == eval::Alignment::SE3) outcome.ate_se3_rmse_m = r.error_m.rmse;
          if (r.alignment == eval::Alignment::Sim3) outcome.ate_sim3_rmse_m = r.error_m.rmse;
        }
        outcome.has_ate = true;
        eval::writeTrajectoryPlotSvg(out / "trajectory.svg", results.size() > 1 ? results[1] : results[0], gt,
                                     "cnnslam " + mode + " vs ground truth");
      }
      // Key-frame depth accuracy (monocular): a relative map is brought to metres by the trajectory's Sim(3)
      // scale, one number for the whole run.
      if (monocular && dataset->hasDepth()) {
        double map_to_metric = 1.0;
        if (!metric_map)
          for (const auto& r : results)
            if (r.alignment == eval::Alignment::Sim3) map_to_metric = r.transform.scale;
        // The dataset's depth at every key-frame, read once for both evaluations.
        std::map<int, cv::Mat> gt_depth;
        for (const int index : recorder.keyframe_frames) {
          const data::Frame frame = dataset->frame(static_cast<size_t>(index));
          if (!frame.depth_m.empty())
            odometry.undistorter().apply(frame.depth_m, gt_depth[index], cv::INTER_NEAREST);
        }
        std::string table;
        ev["keyframe_depth"] = keyframe_outputs.evaluate(gt_depth, map_to_metric, &table);
        std::printf("%s", table.c_str());
        ev["global_model"] = model_outputs.evaluate(gt_depth, map_to_metric);
        if (!ev["global_model"].is_null())
          std::printf("global model projected into the key-frames, within 10%% of ground truth: %.1f%% (run scale), "
                      "%.1f%% (per key-frame median scale)\n",
                      100 * ev["global_model"]["within_10_percent_share"].get<double>(),
                      100 * ev["global_model"]["within_10_percent_share_keyframe_median_scale"].get<double>());
        util::writeTextAtomic(out / "eval.json", ev.dump(2) + "\n");
      }
    }
  } catch (const std::exception& e) {
    // The run's own outputs stand; run.json says what could not be evaluated.
    spdlog::error("evaluation: {}", e.what());
    run["evaluation_error"] = e.what();
  }
  util::writeTextAtomic(out / "run.json", run.dump(2) + "\n");
  std::printf("  wrote %s/{trajectory.txt%s, keyframes.txt, keyframes/, map.ply%s, run.json%s}\n", out.string().c_str(),
              graph ? ", trajectory_odometry.txt" : "", run.contains("global_model") && run["global_model"].contains("semantic") ? ", map_semantic.ply" : "",
              wrote_eval ? ", eval.json, trajectory.svg" : "");
  if (ended != "completed" && ended != "interrupted") throw Error("run ended early: " + ended.substr(7));
  return outcome;
}

}  // namespace cnnslam::app
