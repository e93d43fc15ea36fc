#include "cnnslam/cnn/onnx_network.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::cnn {

cv::Mat makeInputBlob(const cv::Mat& bgr, const ModelCard& card) {
  if (bgr.empty() || bgr.type() != CV_8UC3) throw Error("network input: expected a CV_8UC3 BGR image");
  cv::Mat resized;
  const cv::Size size(card.input_width, card.input_height);
  // Area averaging when shrinking avoids aliasing; bilinear when enlarging.
  const bool shrink = bgr.cols > size.width || bgr.rows > size.height;
  cv::resize(bgr, resized, size, 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  if (card.channel_order == ChannelOrder::Rgb) cv::cvtColor(resized, resized, cv::COLOR_BGR2RGB);
  cv::Mat f;
  resized.convertTo(f, CV_32FC3, card.scale);
  const cv::Scalar mean(card.mean[0], card.mean[1], card.mean[2]);
  const cv::Scalar inv_std(1.0 / card.std[0], 1.0 / card.std[1], 1.0 / card.std[2]);
  cv::subtract(f, mean, f);
  cv::multiply(f, inv_std, f);
  return cv::dnn::blobFromImage(f, 1.0, cv::Size(), cv::Scalar(), /*swapRB=*/false, /*crop=*/false, CV_32F);
}

namespace {
// OpenCV's own message (not its file:line prefix), on one line: what goes after "card: " in an error.
std::string oneLine(const cv::Exception& e) {
  std::string m = !e.err.empty() ? e.err : e.msg.empty() ? std::string(e.what()) : e.msg;
  for (char& c : m)
    if (c == '\n' || c == '\r') c = ' ';
  return m;
}
}  // namespace

OnnxNetwork::OnnxNetwork(ModelCard card, const OnnxOptions& options) : card_(std::move(card)) {
  if (options.threads > 0) cv::setNumThreads(options.threads);
  try {
    net_ = cv::dnn::readNetFromONNX(card_.weights.string());
  } catch (const cv::Exception& e) {
    throw Error(card_.card_path, "cannot load weights " + card_.weights.string() + " (not an ONNX network OpenCV "
                                 "reads?): " + oneLine(e));
  }
  if (net_.empty()) throw Error(card_.card_path, "cannot load weights " + card_.weights.string());
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // One forward pass on a grey image now: a network whose output disagrees with its card (another input
  // size, another export) is refused at load, not at the first key-frame. It warms the network up too.
  forward(cv::Mat(card_.input_height, card_.input_width, CV_8UC3, cv::Scalar::all(128)));
}

cv::Mat OnnxNetwork::forward(const cv::Mat& bgr) {
  net_.setInput(makeInputBlob(bgr, card_));
  cv::Mat out;
  try {
    out = net_.forward().clone();  // the net reuses its buffers on the next forward
  } catch (const cv::Exception& e) {
    throw Error(card_.card_path, "network forward failed (does the card's input size suit the network?): " + oneLine(e));
  }
  if (!shape_checked_) {
    const bool ok = out.dims == 4 && out.size[0] == 1 && out.size[1] == card_.output_channels &&
                    out.size[2] == card_.output_height && out.size[3] == card_.output_width && out.type() == CV_32F;
    if (!ok) {
      std::string got;
      for (int i = 0; i < out.dims; ++i) {
        if (i) got += 'x';
        got += std::to_string(out.size[i]);
      }
      throw Error(card_.card_path, "network output is " + got + " but the card says 1x" +
                                       std::to_string(card_.output_channels) + "x" +
                                       std::to_string(card_.output_height) + "x" + std::to_string(card_.output_width));
    }
    shape_checked_ = true;
  }
  return out;
}

}  // namespace cnnslam::cnn
