#pragma once
// The input of a run, as a front end names it: a dataset folder, a video file or a live camera.
#include <memory>
#include <string>

#include "cnnslam/io/frame_source.h"

namespace cnnslam::io {

struct InputSpec {
  std::string dataset, video;  // one of these, or
  int camera = -1;             // a camera device (>= 0)
  std::string calib;           // camera YAML overriding the dataset's (needed for videos and cameras); may be empty
  int max_frames = -1;         // a dataset's frames read (< 0: all)
};

struct OpenedInput {
  std::unique_ptr<FrameSource> source;
  Dataset* dataset = nullptr;  // the source, where it is a dataset (depth, ground truth, random access)
  std::string describe;        // for messages and run.json: the dataset's folder, else the source's own words
};

// Throws cnnslam::Error naming the file or device that cannot be opened, and unless exactly one is named.
OpenedInput openInput(const InputSpec& spec);

}  // namespace cnnslam::io
