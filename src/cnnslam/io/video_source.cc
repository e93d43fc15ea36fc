#include "cnnslam/io/video_source.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include <opencv2/imgproc.hpp>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

std::unique_ptr<VideoSource> VideoSource::openFile(const fs::path& file, const std::optional<std::string>& camera_yaml) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw Error(file, "video file does not exist");
  std::unique_ptr<VideoSource> source(new VideoSource());
  // FFmpeg directly: no GStreamer fallback chatter on a bad file.
  if (!source->capture_.open(file.string(), cv::CAP_FFMPEG)) throw Error(file, "cannot open video (unsupported or corrupt file)");
  source->description_ = "video " + file.string();
  source->init(camera_yaml);
  return source;
}

std::unique_ptr<VideoSource> VideoSource::openCamera(int device, const std::optional<std::string>& camera_yaml) {
  std::unique_ptr<VideoSource> source(new VideoSource());
  if (!source->capture_.open(device, cv::CAP_V4L2))
    throw Error("camera " + std::to_string(device) + ": cannot open (no such device or busy)");
  source->live_ = true;
  source->description_ = "live camera " + std::to_string(device);
  source->init(camera_yaml);
  return source;
}

void VideoSource::init(const std::optional<std::string>& camera_yaml) {
  cv::Mat first;
  if (!capture_.read(first) || first.empty()) throw Error(description_ + ": delivers no frames");
  if (first.channels() == 1) cv::cvtColor(first, first, cv::COLOR_GRAY2BGR);
  first_ = first;
  const double fps = capture_.get(cv::CAP_PROP_FPS);
  if (fps > 1 && fps < 1000) fps_ = fps;
  if (camera_yaml) {
    camera_ = camera::loadCameraYaml(*camera_yaml, camera::ImageSize{first.cols, first.rows});
    if (camera_.width() != first.cols || camera_.height() != first.rows)
      throw Error(*camera_yaml, "camera is " + std::to_string(camera_.width()) + "x" +
                                    std::to_string(camera_.height()) + " but " + description_ + " delivers " +
                                    std::to_string(first.cols) + "x" + std::to_string(first.rows));
  } else {
    const double f = 0.9 * first.cols;
    camera_ = camera::PinholeCamera(first.cols, first.rows, f, f, (first.cols - 1) / 2.0, (first.rows - 1) / 2.0);
    spdlog::warn("{}: no camera file given; guessing fx = fy = {:.1f} px (pass --calib FILE.yaml for real metric "
                 "results)", description_, f);
  }
  start_ = std::chrono::steady_clock::now();
}

std::optional<data::Frame> VideoSource::next() {
  cv::Mat image;
  if (first_) {
    image = *first_;
    first_.reset();
  } else {
    int failures = 0;
    while (!capture_.read(image) || image.empty()) {
      if (!live_ || ++failures >= max_failed_reads_) {
        if (live_) spdlog::warn("{}: stopped delivering frames", description_);
        return std::nullopt;
      }
    }
    if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  }
  if (image.cols != camera_.width() || image.rows != camera_.height()) {
    spdlog::warn("{}: frame {} has a different size; stopping", description_, index_);
    return std::nullopt;
  }
  data::Frame frame;
  frame.index = index_;
  frame.timestamp_s = live_ ? std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count()
                            : index_ / fps_;
  frame.image_bgr = image;
  ++index_;
  return frame;
}

}  // namespace cnnslam::io
