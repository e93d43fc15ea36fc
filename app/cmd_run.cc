// `cnnslam run`: the pipeline on a dataset, a video file or a live camera (see run_pipeline.h).
#include <functional>
#include <memory>
#include <vector>

#include "cnnslam/system/system_config.h"
#include "commands.h"
#include "run_pipeline.h"

namespace cnnslam::app {

void registerRun(CLI::App& root) {
  auto* cmd = root.add_subcommand("run", "Run cnnslam on a dataset, a video or a live camera");
  auto args = std::make_shared<RunArgs>();
  auto config_file = std::make_shared<std::string>();
  // Options that set a configuration key: given on the command line, they override --config's file.
  using Copy = std::function<void(system::SystemConfig& to)>;
  auto overrides = std::make_shared<std::vector<std::pair<CLI::Option*, Copy>>>();
  auto cli = std::make_shared<system::SystemConfig>();  // what the options parse into
  const auto setting = [&](CLI::Option* opt, auto member) {
    overrides->push_back({opt, [cli, member](system::SystemConfig& to) { member(to) = member(*cli); }});
    return opt;
  };
  const auto off = [&](const std::string& name, const std::string& help, auto member) {
    CLI::Option* opt = cmd->add_flag(name, help);
    overrides->push_back({opt, [member](system::SystemConfig& to) { member(to) = false; }});
  };
  auto* src = cmd->add_option_group("input", "Where frames come from (one of)");
  src->add_option("--dataset", args->dataset, "Dataset folder (TUM RGB-D, ICL-NUIM, 7-Scenes, image folder)");
  src->add_option("--video", args->video, "Video file");
  src->add_option("--camera", args->camera, "Live camera device number (e.g. 0)");
  src->require_option(1);
  cmd->add_option("--calib", args->calib, "Camera YAML (overrides the dataset's; needed for videos and cameras)");
  cmd->add_option("--out", args->out, "Output folder (created if its parent exists)")->required();
  cmd->add_option("--config", *config_file,
                  "Configuration YAML (cnnslam config --dump prints every key with its default); the options "
                  "below override it")
      ->check(CLI::ExistingFile);
  setting(cmd->add_option("--depth-source", cli->depth_source,
                          "Key-frame depth: 'cnn' (monocular: the depth network on each key-frame, refined by "
                          "stereo), 'sensor' (the dataset's depth images: RGB-D odometry), 'simulated' (monocular "
                          "with a simulated network that degrades the dataset's exact depth: rendered sequences), "
                          "or 'auto' ('cnn' when the network's weights are found, else 'sensor' where the dataset "
                          "has depth)")
              ->check(CLI::IsMember({"auto", "cnn", "sensor", "simulated"}))
              ->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.depth_source; });
  setting(cmd->add_option("--model", cli->model, "Depth network card (monocular mode)")->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.model; });
  setting(cmd->add_option("--threads", cli->network_threads, "CPU threads of the depth network")->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.network_threads; });
  off("--no-refine", "Ablation: no frame-wise stereo refinement of the key-frame depth (eq. 10-11)",
      [](system::SystemConfig& c) -> auto& { return c.refine; });
  off("--no-propagation", "Ablation: do not fuse a new key-frame's depth with the previous key-frame's (eq. 7-9)",
      [](system::SystemConfig& c) -> auto& { return c.propagation; });
  off("--no-uncertainty", "Ablation: a constant prior uncertainty instead of the consistency one (eq. 6)",
      [](system::SystemConfig& c) -> auto& { return c.consistency_uncertainty; });
  off("--no-graph", "No pose graph: the trajectory is the odometry's (key-frames chained as they were tracked)",
      [](system::SystemConfig& c) -> auto& { return c.graph; });
  off("--no-loops", "Pose graph without loop closure (view-overlap edges only)",
      [](system::SystemConfig& c) -> auto& { return c.loops; });
  off("--no-bundle", "Pose graph without the bundle adjustment over the newest key-frames' features",
      [](system::SystemConfig& c) -> auto& { return c.bundle; });
  off("--no-depth-correction", "Key-frame depth as refined, without the correction by the bundle adjustment's points",
      [](system::SystemConfig& c) -> auto& { return c.depth_correction; });
  setting(cmd->add_option("--semantic", cli->semantic_model,
                          "Semantic label fusion with this segmentation card (e.g. models/espnetv2-pascal-s2.yaml)"),
          [](system::SystemConfig& c) -> auto& { return c.semantic_model; });
  cmd->add_option("--max-frames", args->max_frames, "Stop after this many frames (< 0: all)");
  setting(cmd->add_option("--width", cli->width, "Processing width")->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.width; });
  setting(cmd->add_option("--height", cli->height, "Processing height")->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.height; });
  setting(cmd->add_option("--levels", cli->levels, "Pyramid levels")->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.levels; });
  setting(cmd->add_option("--kf-translation", cli->keyframes.max_relative_translation,
                          "New key-frame when translation / mean depth exceeds this")
              ->check(CLI::Range(0.001, 10.0))
              ->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.keyframes.max_relative_translation; });
  setting(cmd->add_option("--kf-rotation", cli->keyframes.max_rotation_deg,
                          "New key-frame beyond this rotation (degrees)")
              ->check(CLI::Range(0.1, 180.0))
              ->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.keyframes.max_rotation_deg; });
  setting(cmd->add_option("--kf-overlap", cli->keyframes.min_overlap,
                          "New key-frame when fewer key-frame points than this share project into the frame")
              ->check(CLI::Range(0.0, 1.0))
              ->capture_default_str(),
          [](system::SystemConfig& c) -> auto& { return c.keyframes.min_overlap; });
  cmd->add_flag("--anchor-to-gt", args->anchor_to_gt,
                "Start at the first frame's ground-truth pose, so that ATE without alignment measures drift");
  cmd->add_flag("--no-progress", args->no_progress, "No progress bar");
  cmd->add_flag("--overwrite", args->overwrite,
                "Run into an --out that holds files: an earlier run's outputs there are removed first");
  cmd->add_option("--save-map", args->save_map,
                  "Write the run's key-frames (poses after the pose graph, depth, images) as a map to this folder");
  cmd->add_option("--load-map", args->load_map,
                  "Start in a map that --save-map wrote (same camera): relocalise in it and track in its frame");
  cmd->add_option("--serve", args->serve_port,
                  "The live viewer in a browser on this port while the run goes, with the model fused again after each "
                  "optimisation (0: any free port; the URL is printed)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--serve-address", args->serve_address,
                  "Address the viewer binds to (default 127.0.0.1: this machine only; 0.0.0.0: every interface)")
      ->capture_default_str();
  auto* seq = setting(cmd->add_flag("--sequential", cli->sequential,
                                    "Run the depth network in the frame loop: identical results run to run (for "
                                    "evaluation and tests)"),
                      [](system::SystemConfig& c) -> auto& { return c.sequential; });
  auto async_flag = std::make_shared<bool>(false);
  auto* async = cmd->add_flag("--async", *async_flag,
                              "Run the depth network in the background while frames are tracked (the default)")
                    ->excludes(seq);
  overrides->push_back({async, Copy([](system::SystemConfig& c) { c.sequential = false; })});

  cmd->callback([args, config_file, overrides, async_flag] {
    system::SystemConfig c;
    if (!config_file->empty()) system::loadConfigYaml(*config_file, c);
    for (const auto& [opt, copy] : *overrides)
      if (opt->count() > 0) copy(c);
    args->config = c;
    runPipeline(*args);
  });
}

}  // namespace cnnslam::app
