#pragma once
// Single-image depth prediction (paper Sec. 3.2) with the focal-length adjustment of eq. 5.
//
// Units of eq. 5: a metric network trained with a camera of focal length f_tr (pixels, at the network input
// resolution) predicts D~ in metres. An image from the current camera (fx_cur pixels at W_cam columns) is
// resized to the network input (W_in columns), so the focal length the network sees is
//   f_in = fx_cur * W_in / W_cam   [pixels at the network input],
// and the depth is D = (f_in / f_tr) * D~   [metres]. The ratio is dimensionless; a camera that sees the same
// scene with a longer lens makes objects look closer, so the network's depth is scaled up.
#include <memory>

#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/cnn/model_card.h"
#include "cnnslam/cnn/onnx_network.h"

namespace cnnslam::cnn {

struct DepthPrediction {
  cv::Mat depth_m;        // CV_32FC1 at the camera's resolution; 0 = invalid. Nominal units when !metric.
  bool metric = false;    // true when depth_m is in metres (metric card with f_tr, eq. 5 applied)
  cv::Mat raw;            // the network's output, CV_32FC1 at the network's output resolution, unmodified
  double focal_ratio = 1.0;  // f_in / f_tr applied (1 when not metric)
};

class DepthPredictor {
 public:
  virtual ~DepthPredictor() = default;
  // `bgr` is CV_8UC3 at `cam`'s resolution. Throws cnnslam::Error on failure.
  virtual DepthPrediction predict(const cv::Mat& bgr, const camera::PinholeCamera& cam) = 0;
};

// Pure helpers (tested directly).
// f_in = fx_cur * W_in / W_cam: the camera's focal length in pixels at the network input resolution.
double networkFocalPx(const camera::PinholeCamera& cam, int network_input_width);
// Eq. 5's factor f_in / f_tr.
double focalRatio(double f_in_px, double f_tr_px);
// Raw output (CV_32FC1, network resolution) to depth at the network resolution per the card: non-finite or
// non-positive outputs and the card's ignore pixels become 0; metric: D = focal_ratio * scale * raw; inverse:
// D = focal_ratio * scale / raw; relative: D = scale * raw (nominal). Throws cnnslam::Error naming the card when
// no pixel is valid.
cv::Mat rawToDepth(const cv::Mat& raw, const ModelCard& card, double focal_ratio);
// Bilinear resampling that ignores invalid (0) pixels: valid pixels are averaged with their valid neighbours
// only (normalised convolution); an output pixel whose neighbourhood is mostly invalid stays invalid.
cv::Mat resampleDepth(const cv::Mat& depth, cv::Size size);

class OnnxDepthPredictor : public DepthPredictor {
 public:
  // Throws cnnslam::Error naming the card if it is not a depth card or the weights do not load.
  explicit OnnxDepthPredictor(ModelCard card, const OnnxOptions& options = {});
  DepthPrediction predict(const cv::Mat& bgr, const camera::PinholeCamera& cam) override;
  const ModelCard& card() const { return net_.card(); }

 private:
  OnnxNetwork net_;
};

}  // namespace cnnslam::cnn
