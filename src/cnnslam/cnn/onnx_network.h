#pragma once
// The part OnnxDepthPredictor and OnnxSegmenter share: load an ONNX file with OpenCV dnn on the CPU, turn a
// BGR image into the card's input tensor, run it, and check the output shape against the card once.
#include <opencv2/core/mat.hpp>
#include <opencv2/dnn.hpp>

#include "cnnslam/cnn/model_card.h"

namespace cnnslam::cnn {

struct OnnxOptions {
  int threads = 2;  // cv::setNumThreads (process-wide in OpenCV); <= 0 leaves OpenCV's default
};

// The card's input tensor (1x3xHxW CV_32F) for a CV_8UC3 BGR image of any size.
cv::Mat makeInputBlob(const cv::Mat& bgr, const ModelCard& card);

class OnnxNetwork {
 public:
  // Throws cnnslam::Error naming the card when the weights cannot be loaded.
  OnnxNetwork(ModelCard card, const OnnxOptions& options);
  // Runs the network; the result is the 4-D output blob (1 x C x H x W). Throws cnnslam::Error naming the card
  // when the output shape differs from the card's.
  cv::Mat forward(const cv::Mat& bgr);
  const ModelCard& card() const { return card_; }

 private:
  ModelCard card_;
  cv::dnn::Net net_;
  bool shape_checked_ = false;
};

}  // namespace cnnslam::cnn
