// `cnnslam info --dataset PATH`: what a reader makes of a dataset folder (format, frames, camera, depth, truth).
#include <cstdio>

#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/util/error.h"
#include "commands.h"

namespace cnnslam::app {

void registerInfo(CLI::App& root) {
  auto* cmd = root.add_subcommand("info", "Describe a dataset: format, frames, camera, depth and ground truth");
  struct Args {
    std::string dataset;
    std::string camera, export_gt;
    bool check = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--dataset", args->dataset, "Dataset folder (TUM RGB-D, ICL-NUIM, 7-Scenes, image folder)")
      ->required();
  cmd->add_option("--calib", args->camera, "Camera YAML overriding the dataset's calibration");
  cmd->add_flag("--check", args->check, "Read every frame (images, depth) to find unreadable files");
  cmd->add_option("--export-gt", args->export_gt,
                  "Write the dataset's ground truth as a TUM trajectory (for evo, evaluate_ate.py)");
  cmd->callback([args] {
    io::DatasetOptions options;
    if (!args->camera.empty()) options.camera_yaml = args->camera;
    auto dataset = io::openDataset(args->dataset, options);
    const auto& cam = dataset->camera();
    std::printf("%s\n", dataset->describe().c_str());
    std::printf("camera: %dx%d fx=%.3f fy=%.3f cx=%.3f cy=%.3f%s\n", cam.width(), cam.height(), cam.fx(), cam.fy(),
                cam.cx(), cam.cy(), cam.isDistorted() ? " (distorted)" : "");
    const data::Frame first = dataset->frame(0);
    const data::Frame last = dataset->frame(dataset->size() - 1);
    std::printf("time: %.3f s to %.3f s (%.1f s)\n", first.timestamp_s, last.timestamp_s,
                last.timestamp_s - first.timestamp_s);
    if (dataset->hasGroundTruth()) {
      const auto gt = dataset->groundTruth();
      std::printf("ground truth: %zu poses, path length %.2f m\n", gt.size(), data::pathLength(gt));
    }
    if (!args->export_gt.empty()) {
      if (!dataset->hasGroundTruth()) throw Error(args->dataset, "--export-gt: the dataset has no ground truth");
      io::writeTrajectoryTum(args->export_gt, dataset->groundTruth(),
                             "ground truth of " + dataset->describe() + " (camera-to-world)");
      std::printf("ground truth written to %s\n", args->export_gt.c_str());
    }
    if (args->check) {
      for (size_t i = 0; i < dataset->size(); ++i) dataset->frame(i);
      std::printf("check: all %zu frames read\n", dataset->size());
    }
  });
}

}  // namespace cnnslam::app
