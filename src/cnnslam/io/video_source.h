#pragma once
// Video files and live cameras through cv::VideoCapture.
#include <memory>
#include <chrono>
#include <optional>
#include <string>

#include <opencv2/videoio.hpp>

#include "cnnslam/io/frame_source.h"

namespace cnnslam::io {

class VideoSource : public FrameSource {
 public:
  // `device` >= 0 opens a live camera, else `file` is opened. Without a camera YAML the intrinsics are a guess
  // (fx = fy = 0.9 * width, centred; about 58 degrees horizontal field of view) and a warning says so.
  // Throws cnnslam::Error naming the file/device when it cannot be opened or delivers no first frame.
  static std::unique_ptr<VideoSource> openFile(const std::filesystem::path& file,
                                               const std::optional<std::string>& camera_yaml);
  static std::unique_ptr<VideoSource> openCamera(int device, const std::optional<std::string>& camera_yaml);

  std::optional<data::Frame> next() override;
  const camera::PinholeCamera& camera() const override { return camera_; }
  std::string describe() const override { return description_; }
  // Live sources end after this many consecutive failed reads (a camera that stops delivering).
  void setMaxFailedReads(int n) { max_failed_reads_ = n; }

 private:
  VideoSource() = default;
  void init(const std::optional<std::string>& camera_yaml);

  cv::VideoCapture capture_;
  camera::PinholeCamera camera_;
  std::string description_;
  bool live_ = false;
  double fps_ = 30.0;
  int index_ = 0;
  int max_failed_reads_ = 30;
  std::optional<cv::Mat> first_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace cnnslam::io
