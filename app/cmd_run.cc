// `cnnslam run`: the pipeline on a dataset, a video file or a live camera (see run_pipeline.h).
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cnnslam/system/system_config.h"
#include "commands.h"
#include "run_pipeline.h"

namespace cnnslam::app {
namespace {
// Options that set one configuration key (`cnnslam config --dump` lists them all), checked as a file's values.
struct KeyOption {
  const char* flag;
  const char* key;
  const char* help;
};
const KeyOption kValueOptions[] = {
    {"--depth-source", "depth_source",
     "Key-frame depth: 'cnn' (monocular: the depth network on each key-frame, refined by stereo), 'sensor' (the "
     "dataset's depth images: RGB-D odometry), 'simulated' (monocular with a simulated network that degrades the "
     "dataset's exact depth: rendered sequences), or 'auto' ('cnn' when the network's weights are found, else "
     "'sensor' where the dataset has depth)"},
    {"--model", "model", "Depth network card (monocular mode)"},
    {"--threads", "network_threads", "CPU threads of the depth network"},
    {"--semantic", "semantic_model",
     "Semantic label fusion with this segmentation card (e.g. models/espnetv2-pascal-s2.yaml)"},
    {"--width", "processing.width", "Processing width"},
    {"--height", "processing.height", "Processing height"},
    {"--levels", "processing.levels", "Pyramid levels"},
    {"--kf-translation", "keyframes.max_relative_translation", "New key-frame when translation / mean depth exceeds this"},
    {"--kf-rotation", "keyframes.max_rotation_deg", "New key-frame beyond this rotation (degrees)"},
    {"--kf-overlap", "keyframes.min_overlap",
     "New key-frame when fewer key-frame points than this share project into the frame"},
};
const KeyOption kOffFlags[] = {
    {"--no-refine", "depth.refine", "Ablation: no frame-wise stereo refinement of the key-frame depth (eq. 10-11)"},
    {"--no-propagation", "depth.propagation",
     "Ablation: do not fuse a new key-frame's depth with the previous key-frame's (eq. 7-9)"},
    {"--no-uncertainty", "depth.consistency_uncertainty",
     "Ablation: a constant prior uncertainty instead of the consistency one (eq. 6)"},
    {"--no-graph", "graph.enabled",
     "No pose graph: the trajectory is the odometry's (key-frames chained as they were tracked)"},
    {"--no-loops", "graph.loops", "Pose graph without loop closure (view-overlap edges only)"},
    {"--no-bundle", "graph.bundle", "Pose graph without the bundle adjustment over the newest key-frames' features"},
    {"--no-depth-correction", "graph.depth_correction",
     "Key-frame depth as refined, without the correction by the bundle adjustment's points"},
};

// The key's default as the help shows it (a text without the dump's quotes), and its type's name.
std::pair<std::string, std::string> shownDefault(const char* key) {
  std::string v = system::configValueText(system::SystemConfig{}, key);
  const std::string type = system::configValueType(key);
  if (type == "TEXT" && v.size() >= 2 && v.front() == '"') v = v.substr(1, v.size() - 2);
  return {v, type};
}
}  // namespace

void registerRun(CLI::App& root) {
  auto* cmd = root.add_subcommand("run", "Run cnnslam on a dataset, a video or a live camera");
  auto args = std::make_shared<RunArgs>();
  auto config_file = std::make_shared<std::string>();
  auto assignments = std::make_shared<std::vector<std::string>>();
  // Per key option: the option and the text it was given; per off flag: the flag and its key.
  auto values = std::make_shared<std::map<std::string, std::pair<CLI::Option*, std::string>>>();
  auto flags = std::make_shared<std::vector<std::pair<CLI::Option*, std::string>>>();
  auto* src = cmd->add_option_group("input", "Where frames come from (one of)");
  src->add_option("--dataset", args->input.dataset, "Dataset folder (TUM RGB-D, ICL-NUIM, 7-Scenes, image folder)");
  src->add_option("--video", args->input.video, "Video file");
  src->add_option("--camera", args->input.camera, "Live camera device number (e.g. 0)");
  src->require_option(1);
  cmd->add_option("--calib", args->input.calib, "Camera YAML (overrides the dataset's; needed for videos and cameras)");
  cmd->add_option("--out", args->out, "Output folder (created if its parent exists)")->required();
  cmd->add_option("--config", *config_file,
                  "Configuration YAML (cnnslam config --dump prints every key with its default); --set and the "
                  "options below override it")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", *assignments, "KEY=VALUE: one configuration key, as in the file (repeatable)");
  for (const KeyOption& o : kValueOptions) {
    auto& slot = (*values)[o.key];
    const auto [shown, type] = shownDefault(o.key);
    slot.first = cmd->add_option(o.flag, slot.second, o.help)->default_str(shown)->type_name(type);
  }
  for (const KeyOption& o : kOffFlags) flags->push_back({cmd->add_flag(o.flag, o.help), o.key});
  cmd->add_option("--max-frames", args->input.max_frames, "Stop after this many frames (< 0: all)");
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
  auto* seq = cmd->add_flag("--sequential")->description(
      "Run the depth network in the frame loop: identical results run to run (for evaluation and tests)");
  auto* async = cmd->add_flag("--async")
                    ->description("Run the depth network in the background while frames are tracked (the default)")
                    ->excludes(seq);

  cmd->callback([=] {
    system::SystemConfig c;
    if (!config_file->empty()) system::loadConfigYaml(*config_file, c);
    for (const std::string& a : *assignments) system::setConfigAssignment(c, a, "--set");
    for (const auto& [key, given] : *values)
      if (given.first->count() > 0) system::setConfigValue(c, key, given.second, given.first->get_name());
    for (const auto& [flag, key] : *flags)
      if (flag->count() > 0) system::setConfigValue(c, key, "false", flag->get_name());
    if (seq->count() > 0) c.sequential = true;
    if (async->count() > 0) c.sequential = false;
    args->config = c;
    runPipeline(*args);
  });
}

}  // namespace cnnslam::app
