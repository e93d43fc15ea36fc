#include "cnnslam/cnn/depth_predictor.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::cnn {

double networkFocalPx(const camera::PinholeCamera& cam, int network_input_width) {
  return cam.fx() * static_cast<double>(network_input_width) / cam.width();
}

double focalRatio(double f_in_px, double f_tr_px) {
  if (!(f_in_px > 0) || !(f_tr_px > 0)) throw Error("eq. 5: focal lengths must be positive");
  return f_in_px / f_tr_px;
}

cv::Mat rawToDepth(const cv::Mat& raw, const ModelCard& card, double focal_ratio) {
  if (raw.empty() || raw.type() != CV_32FC1) throw Error(card.card_path, "raw depth output must be CV_32FC1");
  cv::Mat depth(raw.size(), CV_32FC1);
  const bool metric = card.isMetric();
  const double s = card.output_scale * (metric ? focal_ratio : 1.0);
  size_t valid = 0;
  for (int y = 0; y < raw.rows; ++y) {
    const float* r = raw.ptr<float>(y);
    float* d = depth.ptr<float>(y);
    for (int x = 0; x < raw.cols; ++x) {
      const double v = r[x];
      double out = 0;
      if (std::isfinite(v) && v > 0) out = card.output_kind == DepthOutput::Inverse ? s / v : s * v;
      if (!std::isfinite(out)) out = 0;
      d[x] = static_cast<float>(out);
      valid += out > 0;
    }
  }
  for (const auto& p : card.ignore_pixels)
    if (p.x < depth.cols && p.y < depth.rows) {
      valid -= depth.at<float>(p) > 0;
      depth.at<float>(p) = 0;
    }
  if (valid == 0) throw Error(card.card_path, "the network output has no valid (finite, positive) pixel");
  return depth;
}

cv::Mat resampleDepth(const cv::Mat& depth, cv::Size size) {
  if (depth.size() == size) return depth.clone();
  cv::Mat mask;
  cv::compare(depth, 0, mask, cv::CMP_GT);
  cv::Mat maskf, weighted, d_rs, m_rs;
  mask.convertTo(maskf, CV_32F, 1.0 / 255);
  cv::multiply(depth, maskf, weighted);
  cv::resize(weighted, d_rs, size, 0, 0, cv::INTER_LINEAR);
  cv::resize(maskf, m_rs, size, 0, 0, cv::INTER_LINEAR);
  cv::Mat out(size, CV_32FC1);
  for (int y = 0; y < size.height; ++y) {
    const float* d = d_rs.ptr<float>(y);
    const float* m = m_rs.ptr<float>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < size.width; ++x) o[x] = m[x] >= 0.5f ? d[x] / m[x] : 0.0f;
  }
  return out;
}

namespace {
ModelCard requireDepthCard(ModelCard card) {
  if (card.task != Task::Depth) throw Error(card.card_path, "field 'task': a depth predictor needs a depth card");
  return card;
}
}  // namespace

OnnxDepthPredictor::OnnxDepthPredictor(ModelCard card, const OnnxOptions& options)
    : net_(requireDepthCard(std::move(card)), options) {}

DepthPrediction OnnxDepthPredictor::predict(const cv::Mat& bgr, const camera::PinholeCamera& cam) {
  const ModelCard& c = net_.card();
  if (bgr.cols != cam.width() || bgr.rows != cam.height())
    throw Error(c.card_path, "image size differs from the camera's");
  const cv::Mat out = net_.forward(bgr);
  DepthPrediction p;
  p.raw = cv::Mat(c.output_height, c.output_width, CV_32FC1, const_cast<float*>(out.ptr<float>())).clone();
  p.metric = c.isMetric();
  if (p.metric) p.focal_ratio = focalRatio(networkFocalPx(cam, c.input_width), *c.train_focal_px);
  const cv::Mat depth_net = rawToDepth(p.raw, c, p.focal_ratio);
  p.depth_m = resampleDepth(depth_net, bgr.size());
  return p;
}

}  // namespace cnnslam::cnn
