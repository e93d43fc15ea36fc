#pragma once
// Where frames come from. A FrameSource streams (a live camera, a video); a Dataset is a FrameSource with
// random access, a known length and, where the format has them, depth and ground truth.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/data/frame.h"
#include "cnnslam/data/trajectory.h"

namespace cnnslam::io {

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame, or nullopt at the end (or when a live camera stops delivering).
  virtual std::optional<data::Frame> next() = 0;
  // Intrinsics of the images this source delivers (before any resizing to the processing resolution).
  virtual const camera::PinholeCamera& camera() const = 0;
  // One line for logs: format and where it reads from.
  virtual std::string describe() const = 0;
};

class Dataset : public FrameSource {
 public:
  virtual size_t size() const = 0;
  // Loads frame i (image, depth when present, ground truth when present). Throws cnnslam::Error naming the file.
  data::Frame frame(size_t i) const { return load(i, true); }
  virtual bool hasDepth() const = 0;
  virtual bool hasGroundTruth() const = 0;
  // Ground-truth camera-to-world poses at the frames' timestamps (only frames that have one).
  virtual data::Trajectory groundTruth() const;

  // The frames in order; their depth only while streamDepth is on (the default). A monocular run needs the
  // dataset's depth only at its key-frames, afterwards, for the evaluation: reading every frame's 16-bit PNG
  // cost about 5% of the run's CPU on 7-Scenes.
  std::optional<data::Frame> next() override;
  void setStreamDepth(bool on) { stream_depth_ = on; }
  void rewind() { cursor_ = 0; }

 protected:
  virtual data::Frame load(size_t i, bool with_depth) const = 0;

 private:
  size_t cursor_ = 0;
  bool stream_depth_ = true;
};

struct DatasetOptions {
  double max_time_difference_s = 0.02;            // rgb/depth association, as TUM's associate.py
  std::optional<std::string> camera_yaml;         // overrides the format's built-in calibration
  bool load_depth = true;                         // skip reading depth images when unused
  int max_frames = -1;                            // < 0: all
};

// Opens a dataset folder, detecting its format: TUM RGB-D (rgb.txt), ICL-NUIM TUM-compatible (associations.txt +
// *.gt.freiburg), 7-Scenes (frame-000000.color.*), or a plain image folder (needs a camera YAML: camera.yaml
// inside or `camera_yaml`). Throws cnnslam::Error naming the folder when it is none of these, missing, or empty.
std::unique_ptr<Dataset> openDataset(const std::filesystem::path& path, const DatasetOptions& options = {});

}  // namespace cnnslam::io
