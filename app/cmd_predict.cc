// `cnnslam predict`: run the depth network (and optionally a segmentation network) on an image or a dataset and
// write what they predict; where the dataset has depth, report how accurate the raw prediction is.
#include <cstdio>
#include <memory>

#include "cnnslam/system/prediction_run.h"
#include "commands.h"

namespace cnnslam::app {

void registerPredict(CLI::App& root) {
  auto* cmd = root.add_subcommand("predict", "Run the depth (and segmentation) networks on an image or a dataset");
  auto args = std::make_shared<system::PredictionSettings>();
  cmd->add_option("image", args->image, "One colour image");
  cmd->add_option("--dataset", args->dataset, "Dataset folder (TUM RGB-D, ICL-NUIM, 7-Scenes, image folder)");
  cmd->add_option("--calib", args->calib, "Camera YAML (for eq. 5 with a metric network)");
  cmd->add_option("--model", args->model, "Depth model card")->capture_default_str();
  cmd->add_option("--segment", args->segment, "Segmentation model card (e.g. models/espnetv2-pascal-s1.yaml)");
  cmd->add_option("--every", args->every, "Use every N-th frame")->capture_default_str();
  cmd->add_option("--max-frames", args->max_frames, "At most this many frames (< 0: all)")->capture_default_str();
  cmd->add_option("--threads", args->threads, "CPU threads for the networks")->capture_default_str();
  cmd->add_option("--out,-o", args->out, "Output folder (created if its parent exists)")->required();
  cmd->callback([args] {
    const system::PredictionRun run = system::runPrediction(*args);
    std::printf("%swrote %d frame(s) and predict.json to %s\n", run.printed.c_str(), run.frames, args->out.c_str());
  });
}

}  // namespace cnnslam::app
