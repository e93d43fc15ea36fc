#pragma once
// Undistortion and resizing of input images to the processing camera, by one precomputed remap.
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"

namespace cnnslam::camera {

class Undistorter {
 public:
  // Maps images of `input` (possibly distorted) to the undistorted `output` camera at its own resolution.
  // With no distortion and equal intrinsics the map is the identity.
  Undistorter(const PinholeCamera& input, const PinholeCamera& output);
  // Input camera undistorted and scaled to width x height (the usual processing camera).
  static Undistorter toResolution(const PinholeCamera& input, int width, int height);

  const PinholeCamera& input() const { return input_; }
  const PinholeCamera& output() const { return output_; }
  // Throws cnnslam::Error if `image` is not the input camera's size.
  void apply(const cv::Mat& image, cv::Mat& out, int interpolation = -1) const;
  cv::Mat apply(const cv::Mat& image, int interpolation = -1) const;

 private:
  PinholeCamera input_, output_;
  bool identity_ = false;
  bool resize_only_ = false;
  cv::Mat map1_, map2_;
};

}  // namespace cnnslam::camera
