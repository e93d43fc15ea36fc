#include "cnnslam/system/system.h"

#include <spdlog/spdlog.h>

#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/cnn/model_card.h"
#include "cnnslam/cnn/segmenter.h"
#include "cnnslam/cnn/simulated_depth.h"
#include "cnnslam/depth/depth_correction.h"
#include "cnnslam/eval/stats.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/publish/async_sink.h"
#include "cnnslam/system/cnn_depth_source.h"
#include "cnnslam/system/keyframe_graph.h"
#include "cnnslam/system/keyframe_maps.h"
#include "cnnslam/system/map_file.h"
#include "cnnslam/system/model_builder.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/process_memory.h"

namespace cnnslam::system {
namespace {
double median(const std::vector<double>& v) { return eval::percentile(v, 0.5); }

}  // namespace

// Logs the first tracking failures (the rest are counted in the summary).
class System::RunLog : public publish::OutputSink {
 public:
  void onFrame(const publish::FrameReport& r) override {
    if (r.tracked || r.failure.empty()) return;
    if (logged_ < 5)
      spdlog::warn("frame {}: tracking failed: {} (usable {:.2f}, residual rms {:.1f})", r.index, r.failure,
                   r.usable_share, r.residual_rms);
    if (++logged_ == 5) spdlog::warn("(further tracking failures are counted in the summary only)");
  }

 private:
  int logged_ = 0;
};

System::System(const camera::PinholeCamera& input_camera, SystemConfig config, SystemInput input,
               KeyframeMapOptions maps)
    : config_(std::move(config)), input_(std::move(input)) {
  const SystemConfig& c = config_;
  const std::string what = input_.describe.empty() ? std::string("the input") : input_.describe;
  // The range first: the shift below is undefined for large counts.
  if (c.levels < 1 || c.levels > 6)
    throw Error("levels must be between 1 and 6, got " + std::to_string(c.levels));
  const int min_side = image::Pyramid::kMinLevelSize << (c.levels - 1);
  if (c.width < min_side || c.height < min_side || c.width > 4096 || c.height > 4096)
    throw Error("width/height must be between " + std::to_string(min_side) + " and 4096 with " +
                std::to_string(c.levels) + " pyramid levels, got " + std::to_string(c.width) + "x" +
                std::to_string(c.height));
  if (c.network_threads < 1) throw Error("network_threads must be at least 1");
  if (!(c.keyframes.max_relative_translation > 0) || !(c.keyframes.max_rotation_deg > 0))
    throw Error("keyframes.max_relative_translation and keyframes.max_rotation_deg must be positive");
  const KeyframeGraphSettings& g = c.graph_tuning;
  if (!(g.geometric_voxel > 0) || !(g.geometric_max_distance > 0) || g.geometric_window < 1 ||
      !(g.geometric_min_fitness >= 0 && g.geometric_min_fitness <= 1))
    throw Error(fmt::format("graph.geometric_voxel and graph.geometric_max_distance must be positive, "
                            "graph.geometric_window at least 1 and graph.geometric_min_fitness between 0 and 1; "
                            "got {}, {}, {}, {}",
                            g.geometric_voxel, g.geometric_max_distance, g.geometric_window, g.geometric_min_fitness));
  if (!g.bundleSigmaFocalValid())  // also checked by the graph, which is not made with --no-graph
    throw Error(fmt::format("graph.bundle_sigma_focal_px must be 0 (off) or a focal length of at least 1 px, got {}",
                            g.bundle_sigma_focal_px));
  if (c.odometry.tracker.occlusion_frames < 0 || c.odometry.tracker.occlusion_frames > 255)
    throw Error(fmt::format("tracker.occlusion_frames must be between 0 (off) and 255, got {}",
                            c.odometry.tracker.occlusion_frames));
  if (!(c.keyframes.min_overlap >= 0 && c.keyframes.min_overlap <= 1))
    throw Error(fmt::format("keyframes.min_overlap must be between 0 and 1, got {}", c.keyframes.min_overlap));
  if (c.depth_source != "auto" && c.depth_source != "cnn" && c.depth_source != "sensor" &&
      c.depth_source != "simulated")
    throw Error("depth_source must be auto, cnn, sensor or simulated, got '" + c.depth_source + "'");
  if (c.depth_source == "sensor" && !input_.has_depth)
    throw Error(what + ": depth_source sensor (--depth-source sensor) needs depth images, and this input has none "
                "(videos and cameras have none)");

  // Monocular: the depth network is loaded (and its card checked) before anything runs.
  mode_ = c.depth_source;
  if (mode_ == "cnn" || mode_ == "auto") {
    cnn::OnnxOptions net_options;
    net_options.threads = c.network_threads;
    try {
      network_ = std::make_unique<cnn::OnnxDepthPredictor>(cnn::loadModelCard(cnn::resolveModelCardPath(c.model)),
                                                           net_options);
      if (mode_ == "auto") mode_reason_ = "auto: the depth network's weights were found: monocular";
      mode_ = "cnn";
    } catch (const Error& e) {
      // "auto" falls back to RGB-D when the default network cannot be loaded (its weights are not there, most
      // often), saying why; a card named in the configuration that fails to load is an error.
      if (mode_ == "cnn" || c.model != SystemConfig{}.model || !input_.has_depth) {
        if (mode_ == "cnn") throw;
        throw Error(std::string(e.what()) + " (monocular mode needs the depth network; give its card with --model, "
                    "or --depth-source sensor for a dataset with depth images)");
      }
      mode_reason_ = std::string("auto: no depth network (") + e.what() +
                     "); RGB-D on the dataset's depth images instead of monocular (cnnslam models says how to get the "
                     "weights)";
      spdlog::warn("{}", mode_reason_);
      mode_ = "sensor";
    }
  }
  if (mode_ == "simulated" && !input_.has_depth)
    throw Error(what + ": --depth-source simulated degrades the dataset's exact depth, and this input has none");
  CnnDepthSettings cnn_settings = c.cnn_depth;
  cnn_settings.propagate = c.propagation;
  cnn_settings.consistency_uncertainty = c.consistency_uncertainty;
  if (mode_ == "cnn") {
    spdlog::info("depth network: {} ({}, card {})", network_->card().name, cnn::toString(network_->card().output_kind),
                 network_->card().card_path.string());
    depth_source_ = std::make_unique<CnnDepthSource>(*network_, network_->card().name, cnn_settings);
  } else if (mode_ == "simulated") {
    spdlog::info("depth network: simulated (the dataset's depth degraded as a real network errs; not a network)");
    simulated_ = std::make_unique<cnn::SimulatedDepthNetwork>(c.simulated_network);
    depth_source_ = std::make_unique<CnnDepthSource>(*simulated_, cnn_settings);
  } else {
    depth_source_ = std::make_unique<SensorDepthSource>();
  }
  // Depth in metres: the sensor, a metric network, and the simulated one (the truth degraded); else the map
  // has a scale of its own that may drift.
  metric_map_ = !monocular() || (mode_ == "simulated" && !c.simulated_network.relative) ||
                (network_ && network_->card().isMetric());
  if (!c.semantic_model.empty()) {
    cnn::OnnxOptions seg_options;
    seg_options.threads = c.network_threads;
    segmenter_ = std::make_unique<cnn::OnnxSegmenter>(cnn::loadModelCard(cnn::resolveModelCardPath(c.semantic_model)),
                                                      seg_options);
    spdlog::info("segmentation network: {} ({} classes)", segmenter_->card().name, segmenter_->classNames().size());
  }

  OdometrySettings settings = c.odometry;
  settings.width = c.width;
  settings.height = c.height;
  settings.pyramid_levels = c.levels;
  settings.keyframes = c.keyframes;
  settings.async_keyframes = !c.sequential;
  // Refinement only where key-frame depth is an estimate: sensor depth is already better than stereo.
  settings.refinement.enabled = monocular() && c.refine;
  // The tracker's depth residual on the sensor's depth (RGB-D); a simulated network's input is not a
  // measurement the tracker may see.
  settings.track_frame_depth = mode_ == "sensor";

  run_log_ = std::make_unique<RunLog>();
  // The key-frame store first: the sinks after it may read what a report has just put there.
  const bool keep = maps.keep == KeyframeMapOptions::Keep::Always || (monocular() && input_.has_depth);
  store_ = std::make_unique<KeyframeStore>(KeyframeStoreRetention{keep, false});
  sinks_.add(store_.get());
  sinks_.add(&recorder_);
  sinks_.add(run_log_.get());
  // Writing key-frame maps and fusing (and segmenting) key-frames into the model run off the frame thread.
  keyframe_maps_ = std::make_unique<KeyframeMaps>(maps.folder, maps.depth_png_factor, *store_);
  keyframe_writer_ = std::make_unique<publish::AsyncSink>(*keyframe_maps_, "key-frame maps");
  sinks_.add(keyframe_writer_.get());
  odometry_ = std::make_unique<Odometry>(input_camera, settings, *depth_source_, sinks_);
  model_ = std::make_unique<ModelBuilder>(odometry_->processingCamera(), segmenter_.get(), config_.global_model,
                                          config_.mesh ? std::optional<map::MeshSettings>(config_.mesh_settings) : std::nullopt,
                                          config_.live_model);
  model_worker_ = std::make_unique<publish::AsyncSink>(*model_, "global model");
  sinks_.add(model_worker_.get());
  if (c.graph) {
    KeyframeGraphSettings graph_settings = c.graph_tuning;
    // A relative network's map can drift in scale; metric depth (a metric network, the sensor) cannot.
    graph_settings.optimise_scale = !metric_map_;
    graph_settings.loop_closure = c.loops;
    // Rotations from features beat direct tracking's only on a network's depth, which bends them; with the
    // sensor's depth the tracking's are better (RGB-D on 7-Scenes: 0.040 m ATE with them, 0.033 m without).
    graph_settings.feature_rotations = graph_settings.feature_rotations && mode_ == "cnn";
    // The bundle adjustment where depth is an estimate; with the sensor's it only adds noise (RGB-D on
    // 7-Scenes: ATE Sim(3) 0.038 m with it, 0.033 m without).
    if (!c.bundle || mode_ == "sensor") graph_settings.bundle_window = 0;
    // The sensor's depth measures the scene's shape, so key-frames are also aligned by it.
    graph_settings.geometric_edges = c.geometric_edges && mode_ == "sensor";
    // On a network's depth, direct alignment of two key-frames is bent as the tracking is; with the bundle
    // adjustment's edges, view-overlap edges only add that (7-Scenes, five key-frame spacings, --sequential:
    // ATE Sim(3) 0.082 m with two per key-frame, 0.077 m without), and cost the worker time.
    if (mode_ == "cnn") graph_settings.view_candidates = 0;
    graph_ = std::make_unique<KeyframeGraph>(odometry_->processingCamera(), settings.pyramid_levels, settings.tracker,
                                             settings.selection, graph_settings);
    sinks_.add(graph_.get());
  }
}

System::~System() = default;

void System::loadMap(const std::filesystem::path& dir) {
  if (started_) throw Error(dir, "a map is loaded before the first frame");
  const SavedMap map = system::loadMap(dir);
  checkMapCamera(dir, map, odometry_->processingCamera());
  odometry_->loadMap(map.keyframes);
  if (graph_) graph_->loadMap(map.keyframes);
  spdlog::info("map {}: {} key-frames; relocalising in it", dir.string(), map.keyframes.size());
}

void System::recordMap() {
  if (started_) throw Error("System::recordMap: before the first frame");
  KeyframeStoreRetention retention = store_->retention();
  retention.images = true;
  store_->setRetention(retention);
}

void System::saveMap(const std::filesystem::path& dir) const {
  if (!store_->retention().images) throw Error(dir, "the run did not record its map (System::recordMap before the first frame)");
  if (!finished_) throw Error(dir, "a map is saved after finish()");
  SavedMap map;
  map.camera = odometry_->processingCamera();
  const std::map<int, geometry::Sim3> poses = keyframePoses();
  for (const StoredKeyframe& stored : store_->all()) {
    // Each key-frame's refined depth of its latest final report (a depth correction is not saved).
    if (!stored.final || stored.refined_depth_m.empty() || stored.gray8.empty()) continue;
    const auto pose = poses.find(stored.id);
    if (pose == poses.end()) continue;
    MapKeyframe k;
    k.id = stored.id;
    k.timestamp_s = stored.timestamp_s;
    // The graph's pose; its scale goes into the depth, so the map is in one frame and one unit.
    k.T_w_kf = pose->second.toSE3();
    const double s = pose->second.scale();
    k.depth_m = stored.refined_depth_m * s;
    if (!stored.depth_var_m2.empty()) k.depth_var_m2 = stored.depth_var_m2 * (s * s);
    k.gray8 = stored.gray8;
    k.gray8_detail = stored.gray8_detail;
    map.keyframes.push_back(std::move(k));
  }
  if (map.keyframes.empty()) throw Error(dir, "the run made no key-frame to save");
  system::saveMap(dir, map);
  spdlog::info("map: {} key-frames written to {}", map.keyframes.size(), dir.string());
}

void System::addSink(publish::OutputSink* sink) {
  if (started_) throw Error("System::addSink: sinks are added before the first frame");
  if (sink) sinks_.add(sink);
}

void System::setInitialPose(const geometry::SE3& T_w_c0) { odometry_->setInitialPose(T_w_c0); }

const camera::PinholeCamera& System::processingCamera() const { return odometry_->processingCamera(); }
const camera::Undistorter& System::undistorter() const { return odometry_->undistorter(); }
const OdometryStats& System::stats() const { return odometry_->stats(); }

std::string System::depthDescription() const {
  if (mode_ == "sensor") return "the dataset's depth images (RGB-D)";
  return (network_ ? network_->card().name : std::string("simulated network")) +
         (config_.refine ? ", refined by stereo" : ", not refined");
}

publish::FrameReport System::track(const data::Frame& frame) {
  if (finished_) throw Error("System::track: the run has finished");
  started_ = true;
  publish::FrameReport r = odometry_->process(frame);
  // The graph's latest poses, on the frame thread as every report (the graph optimises on its own thread).
  if (graph_ && graph_->latestPoses(published_poses_)) sinks_.onKeyframePoses(published_poses_);
  // The live model, fused on the model's thread at the latest poses.
  std::shared_ptr<const publish::ModelReport> live_model;
  if (model_->latestLiveModel(live_model_serial_, live_model)) sinks_.onModel(*live_model);
  keyframe_writer_->check();  // a full disk, say: stop now rather than at the end
  model_worker_->check();
  return r;
}

std::string System::finish(bool after_error) {
  if (finished_) return finish_error_;
  finished_ = true;
  std::string error;
  try {
    odometry_->finish();  // the active key-frame's final depth still goes into the maps and the model
  } catch (const std::exception& e) {
    if (!after_error) {
      spdlog::error("{}", e.what());
      error = e.what();
    } else {
      spdlog::warn("after the error, the last key-frame could not be finished: {}", e.what());
    }
  }
  for (publish::AsyncSink* worker : {keyframe_writer_.get(), model_worker_.get()}) {
    try {
      worker->flush();
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      if (error.empty()) error = e.what();
    }
  }
  // The graph's last key-frames are part of the run's time.
  std::string graph_error;
  if (graph_) {
    try {
      graph_->finish();
    } catch (const std::exception& e) {
      graph_error = e.what();
    }
  }

  // The pose graph's trajectory: every frame re-placed with its key-frame's optimised pose. If the graph
  // failed, the odometry's trajectory stands, and report() says so.
  trajectory_ = recorder_.trajectory;
  keyframe_trajectory_ = recorder_.keyframes;
  if (graph_) {
    try {
      if (!graph_error.empty()) throw Error(graph_error);
      trajectory_ = graph_->trajectory();
      keyframe_trajectory_ = graph_->keyframeTrajectory();
      const std::map<int, geometry::Sim3> poses = graph_->keyframePoses();
      model_->setKeyframePoses(poses);
      std::map<int, double> scales;
      for (const auto& [id, S] : poses) scales[id] = S.scale();
      keyframe_maps_->setKeyframeScales(scales);
      // Each key-frame's depth corrected by the bundle adjustment's points in it (depth/depth_correction.h).
      std::map<int, depth::ChosenCorrection> corrections;
      int on_network = 0, corrections_refused = 0;
      if (config_.depth_correction)
        for (const auto& [id, samples] : graph_->bundleDepthSamples())
          if (auto c = depth::fitDepthCorrectionOnBest(samples.on_refined, samples.on_network)) {
            if (config_.depth_correction_image_check && !graph_->correctionAgreesWithImages(id, *c)) {
              ++corrections_refused;
              continue;
            }
            on_network += c->base == depth::CorrectionBase::Network;
            corrections.emplace(id, *c);
          }
      std::string correction_error;
      try {
        // The model first: a full disk does not stop it (a spill file that cannot take a correction keeps the
        // key-frame in memory); the maps' files may fail there, leaving each file valid.
        model_->applyDepthCorrections(corrections, *store_);
        // Then the store's final depth, which the maps' files take (else they correct themselves).
        store_->applyDepthCorrections(corrections);
        keyframe_maps_->applyDepthCorrections(corrections);
      } catch (const std::exception& e) {
        correction_error = e.what();
        spdlog::error("key-frame depth correction: {}", correction_error);
      }
      const KeyframeGraphStats gs = graph_->stats();
      graph_json_ = {{"keyframes", gs.keyframes},
                     {"tracking_edges", gs.tracking_edges},
                     {"reuse_edges", gs.reuse_edges},
                     {"view_edges", gs.view_edges},
                     {"loop_edges", gs.loop_edges},
                     {"feature_rotations", gs.feature_rotations},
                     {"rotation_edges", gs.rotation_edges},
                     {"bundle_adjustments", gs.bundle_adjustments},
                     {"bundle_edges", gs.bundle_edges},
                     {"bundle_edges_rejected", gs.bundle_edges_rejected},
                     {"bundle_loop_edges", gs.bundle_loop_edges},
                     {"bundle_s", gs.bundle_s},
                     {"geometric_edges", gs.geometric_edges},
                     {"geometric_attempts", gs.geometric_attempts},
                     {"geometric_s", gs.geometric_s},
                     {"depth_corrections", corrections.size()},
                     {"depth_corrections_on_network", on_network},
                     {"depth_corrections_refused_by_images", corrections_refused},
                     {"depth_correction_error", correction_error},
                     {"view_alignments_tried", gs.view_attempts},
                     {"loop_candidates", gs.loop_candidates},
                     {"alignments_rejected", gs.rejected_alignments},
                     {"edges_rejected_by_optimiser", gs.rejected_edges},
                     {"optimisations", gs.optimisations},
                     {"worker_s", gs.work_s},
                     {"optimise_s", gs.optimise_s},
                     {"loops", gs.loops},
                     {"scale_optimised", !metric_map_}};
      spdlog::info("pose graph: {} key-frames, {} view edges, {} loop edges ({} rejected by the optimiser)",
                   gs.keyframes, gs.view_edges, gs.loop_edges, gs.rejected_edges);
      graph_used_ = true;
      // The final poses to the live consumers (the last key-frames' optimisations came after the last frame).
      publish::KeyframePosesReport final_poses;
      final_poses.optimisation = published_poses_.optimisation + 1;
      final_poses.S_w_kf = poses;
      sinks_.onKeyframePoses(final_poses);
    } catch (const std::exception& e) {
      spdlog::error("{}; the trajectory is the odometry's", e.what());
      graph_json_ = {{"error", e.what()}};
    }
  }
  finish_error_ = error;
  return error;
}

std::string System::buildModel() {
  if (!finished_) throw Error("System::buildModel: finish() the run first");
  if (!model_json_.is_null()) return {};
  try {
    model_json_ = model_->fuse();
  } catch (const std::exception& e) {
    spdlog::error("global model: {}", e.what());
    return e.what();
  }
  sinks_.onModel(model_->finalReport());
  return {};
}

std::map<int, geometry::Sim3> System::keyframePoses() const {
  if (graph_used_) return graph_->keyframePoses();
  std::map<int, geometry::Sim3> out;
  for (const StoredKeyframe& k : store_->all()) out[k.id] = geometry::Sim3::fromSE3(k.T_w_kf_odometry);
  return out;
}

nlohmann::json System::report() const {
  nlohmann::json run;
  const OdometryStats& stats = odometry_->stats();
  run["depth_source"] = mode_;
  if (!mode_reason_.empty()) run["depth_source_reason"] = mode_reason_;
  if (monocular())
    run["depth_network"] = {{"name", network_ ? network_->card().name : std::string("simulated")},
                            {"card", network_ ? network_->card().card_path.string() : std::string()},
                            {"refinement", config_.refine},
                            {"propagation", config_.propagation},
                            {"consistency_uncertainty", config_.consistency_uncertainty}};
  run["pose_graph"] = graph_ ? graph_json_ : nlohmann::json{{"enabled", false}};
  run["keyframe_depth_in_background"] = !config_.sequential;
  run["processing"] = {{"width", config_.width}, {"height", config_.height}, {"levels", config_.levels}};
  run["counts"] = {{"frames", stats.frames},
                   {"keyframes", stats.keyframes},
                   {"lost_frames", stats.lost_frames},
                   {"recoveries", stats.recoveries},
                   {"duplicate_frames", stats.duplicate_frames},
                   {"hypothesis_recoveries", stats.hypothesis_recoveries},
                   {"occluded_frames", stats.occluded_frames},
                   {"relocalisations", stats.relocalisations},
                   {"reinitialisations", stats.reinitialisations},
                   {"keyframe_reuses", stats.keyframe_reuses},
                   {"keyframe_depth_failures", stats.keyframe_depth_failures},
                   {"refined_frames", stats.refined_frames},
                   {"refined_pixels", stats.refined_pixels}};
  if (!model_json_.is_null()) run["global_model"] = model_json_;
  // Quality over frames tracked against an existing key-frame (a new key-frame's own frame says nothing).
  std::vector<double> tracking_ms, usable_share, residual_rms;
  for (const auto& r : recorder_.frames) {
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
    for (const auto& r : recorder_.frames) {
      v.push_back(r.*field);
      total += r.*field;
    }
    stages[name] = {{"total_s", total / 1000.0}, {"median_ms", median(v)}};
  }
  run["timing"] = {{"tracking_ms_median", median(tracking_ms)},
                   {"stages", stages},
                   {"peak_memory_mib", util::peakMemoryMib()}};
  run["tracking_quality"] = {{"usable_share_p10", eval::percentile(usable_share, 0.1)},
                             {"usable_share_median", median(usable_share)},
                             {"residual_rms_median", median(residual_rms)},
                             {"residual_rms_p90", eval::percentile(residual_rms, 0.9)}};
  run["keyframe_frames"] = recorder_.keyframe_frames;
  return run;
}

}  // namespace cnnslam::system
