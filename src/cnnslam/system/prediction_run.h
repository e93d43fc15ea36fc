#pragma once
// The networks alone, outside SLAM (`cnnslam predict`): the depth network (and optionally a segmentation
// network) on one image or on a dataset's frames, their outputs written as images, and, where the dataset has
// depth, how accurate the raw prediction is at the card's scale (eq. 5) and at the best scale per frame.
#include <string>

namespace cnnslam::system {

struct PredictionSettings {
  std::string image;    // one colour image, or
  std::string dataset;  // a dataset folder (one of the two)
  std::string calib;    // camera YAML (for eq. 5 with a metric network); may be empty
  std::string model = "models/pydnet-matterport.yaml";
  std::string segment;  // segmentation card; empty: none
  int every = 1;        // every N-th frame
  int max_frames = -1;  // < 0: all
  int threads = 2;      // CPU threads of the networks
  std::string out;      // output folder, created if its parent exists
};

struct PredictionRun {
  int frames = 0;        // frames predicted
  std::string printed;   // the accuracy table (empty without ground-truth depth), for a terminal
};

// Writes per frame STEM.depth.png (16-bit, 1/5000 m), STEM.depth_color.png and, with a segmenter,
// STEM.labels.png and STEM.overlay.png, then predict.json (per frame and overall). Throws cnnslam::Error on bad
// settings or input, naming the file.
PredictionRun runPrediction(const PredictionSettings& settings);

}  // namespace cnnslam::system
