#pragma once
// Per-pixel semantic segmentation (paper Sec. 3.2: the same kind of network retrained with a soft-max output).
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "cnnslam/cnn/model_card.h"
#include "cnnslam/cnn/onnx_network.h"

namespace cnnslam::cnn {

struct Segmentation {
  cv::Mat labels;                     // CV_8UC1 at the image's resolution: argmax class index
  std::vector<cv::Mat> probabilities;  // one CV_32FC1 per class at the image's resolution; they sum to 1
};

class Segmenter {
 public:
  virtual ~Segmenter() = default;
  // `bgr` is CV_8UC3 at any resolution. Throws cnnslam::Error on failure.
  virtual Segmentation segment(const cv::Mat& bgr) = 0;
  virtual const std::vector<std::string>& classNames() const = 0;
  virtual const std::vector<cv::Vec3b>& paletteBgr() const = 0;
};

// Softmax over the channels of a 1xCxHxW score blob: C CV_32FC1 maps summing to 1 per pixel. Non-finite scores
// make the pixel uniform. Max-subtracted, so large logits do not overflow.
std::vector<cv::Mat> softmaxChannels(const cv::Mat& scores);
// Argmax over probability maps (CV_8UC1; at most 256 classes).
cv::Mat argmaxLabels(const std::vector<cv::Mat>& probabilities);
// Labels coloured by the palette (CV_8UC3); labels beyond the palette are black.
cv::Mat colorizeLabels(const cv::Mat& labels, const std::vector<cv::Vec3b>& palette_bgr);
// The image blended with the coloured labels: (1 - alpha) * image + alpha * colour; where the label's colour
// is black (background / void) the image is left as it is.
cv::Mat overlayLabels(const cv::Mat& bgr, const cv::Mat& labels, const std::vector<cv::Vec3b>& palette_bgr,
                      double alpha = 0.5);

class OnnxSegmenter : public Segmenter {
 public:
  // Throws cnnslam::Error naming the card if it is not a segmentation card or the weights do not load.
  explicit OnnxSegmenter(ModelCard card, const OnnxOptions& options = {});
  Segmentation segment(const cv::Mat& bgr) override;
  const std::vector<std::string>& classNames() const override { return net_.card().class_names; }
  const std::vector<cv::Vec3b>& paletteBgr() const override { return net_.card().palette_bgr; }
  const ModelCard& card() const { return net_.card(); }

 private:
  OnnxNetwork net_;
};

}  // namespace cnnslam::cnn
