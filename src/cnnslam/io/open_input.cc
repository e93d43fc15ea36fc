#include "cnnslam/io/open_input.h"

#include <optional>

#include "cnnslam/io/video_source.h"

namespace cnnslam::io {

OpenedInput openInput(const InputSpec& spec) {
  OpenedInput in;
  std::optional<std::string> calib;
  if (!spec.calib.empty()) calib = spec.calib;
  if (!spec.dataset.empty()) {
    DatasetOptions options;
    options.camera_yaml = calib;
    options.max_frames = spec.max_frames;
    auto dataset = openDataset(spec.dataset, options);
    in.dataset = dataset.get();
    in.source = std::move(dataset);
    in.describe = spec.dataset;
  } else {
    in.source = spec.video.empty() ? std::unique_ptr<FrameSource>(VideoSource::openCamera(spec.camera, calib))
                                   : VideoSource::openFile(spec.video, calib);
    in.describe = in.source->describe();
  }
  return in;
}

}  // namespace cnnslam::io
