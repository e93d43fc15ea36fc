// `cnnslam run`: the pipeline on a dataset, a video file or a live camera (see run_pipeline.h).
#include "commands.h"
#include "run_pipeline.h"

namespace cnnslam::app {

void registerRun(CLI::App& root) {
  auto* cmd = root.add_subcommand("run", "Run cnnslam on a dataset, a video or a live camera");
  auto args = std::make_shared<RunArgs>();
  auto* src = cmd->add_option_group("input", "Where frames come from (one of)");
  src->add_option("--dataset", args->dataset, "Dataset folder (TUM RGB-D, ICL-NUIM, 7-Scenes, image folder)");
  src->add_option("--video", args->video, "Video file");
  src->add_option("--camera", args->camera, "Live camera device number (e.g. 0)");
  src->require_option(1);
  cmd->add_option("--calib", args->calib, "Camera YAML (overrides the dataset's; needed for videos and cameras)");
  cmd->add_option("--out", args->out, "Output folder (created if its parent exists)")->required();
  cmd->add_option("--depth-source", args->depth_source,
                  "Key-frame depth: 'cnn' (monocular: the depth network on each key-frame, refined by stereo), "
                  "'sensor' (the dataset's depth images: RGB-D odometry), 'simulated' (monocular with a "
                  "simulated network that degrades the dataset's exact depth: rendered sequences), or 'auto' "
                  "('cnn' when the network's weights are found, else 'sensor' where the dataset has depth)")
      ->check(CLI::IsMember({"auto", "cnn", "sensor", "simulated"}))
      ->capture_default_str();
  cmd->add_option("--model", args->model, "Depth network card (monocular mode)")->capture_default_str();
  cmd->add_option("--threads", args->threads, "CPU threads of the depth network")->capture_default_str();
  cmd->add_flag("--no-refine", args->no_refine,
                "Ablation: no frame-wise stereo refinement of the key-frame depth (eq. 10-11)");
  cmd->add_flag("--no-propagation", args->no_propagation,
                "Ablation: do not fuse a new key-frame's depth with the previous key-frame's (eq. 7-9)");
  cmd->add_flag("--no-uncertainty", args->no_uncertainty,
                "Ablation: a constant prior uncertainty instead of the consistency one (eq. 6)");
  cmd->add_flag("--no-graph", args->no_graph,
                "No pose graph: the trajectory is the odometry's (key-frames chained as they were tracked)");
  cmd->add_flag("--no-loops", args->no_loops, "Pose graph without loop closure (view-overlap edges only)");
  cmd->add_flag("--no-bundle", args->no_bundle,
                "Pose graph without the bundle adjustment over the newest key-frames' features");
  cmd->add_flag("--no-depth-correction", args->no_depth_correction,
                "Key-frame depth as refined, without the correction by the bundle adjustment's points");
  cmd->add_option("--semantic", args->semantic_model,
                  "Semantic label fusion with this segmentation card (e.g. models/espnetv2-pascal-s2.yaml)");
  cmd->add_option("--max-frames", args->max_frames, "Stop after this many frames (< 0: all)");
  cmd->add_option("--width", args->width, "Processing width")->capture_default_str();
  cmd->add_option("--height", args->height, "Processing height")->capture_default_str();
  cmd->add_option("--levels", args->levels, "Pyramid levels")->capture_default_str();
  cmd->add_option("--kf-translation", args->keyframes.max_relative_translation,
                  "New key-frame when translation / mean depth exceeds this")
      ->check(CLI::Range(0.001, 10.0))
      ->capture_default_str();
  cmd->add_option("--kf-rotation", args->keyframes.max_rotation_deg, "New key-frame beyond this rotation (degrees)")
      ->check(CLI::Range(0.1, 180.0))
      ->capture_default_str();
  cmd->add_option("--kf-overlap", args->keyframes.min_overlap,
                  "New key-frame when fewer key-frame points than this share project into the frame")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_flag("--anchor-to-gt", args->anchor_to_gt,
                "Start at the first frame's ground-truth pose, so that ATE without alignment measures drift");
  cmd->add_flag("--no-progress", args->no_progress, "No progress bar");
  auto* seq = cmd->add_flag("--sequential", args->sequential,
                             "Run the depth network in the frame loop: identical results run to run (for evaluation "
                             "and tests)");
  cmd->add_flag("--async", args->async,
                "Run the depth network in the background while frames are tracked (the default)")
      ->excludes(seq);

  cmd->callback([args] { runPipeline(*args); });
}

}  // namespace cnnslam::app
