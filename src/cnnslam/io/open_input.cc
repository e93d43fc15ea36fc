#include "cnnslam/io/open_input.h"

#include <optional>

#include "cnnslam/io/video_source.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {

OpenedInput openInput(const InputSpec& spec) {
  const int given = !spec.dataset.empty() + !spec.video.empty() + (spec.camera >= 0);
  if (given != 1)
    throw Error(std::string("the input: name one of a dataset folder, a video file or a camera device (") +
                (given == 0 ? "none" : std::to_string(given)) + " given)");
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
