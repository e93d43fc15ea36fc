#include "cnnslam/cnn/segmenter.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::cnn {

std::vector<cv::Mat> softmaxChannels(const cv::Mat& scores) {
  if (scores.dims != 4 || scores.size[0] != 1 || scores.type() != CV_32F)
    throw Error("softmax: expected a 1xCxHxW CV_32F blob");
  const int C = scores.size[1], H = scores.size[2], W = scores.size[3];
  std::vector<cv::Mat> probs(C);
  std::vector<const float*> in(C);
  std::vector<float*> out(C);
  for (int c = 0; c < C; ++c) {
    probs[c] = cv::Mat(H, W, CV_32FC1);
    in[c] = scores.ptr<float>(0, c);
    out[c] = probs[c].ptr<float>();
  }
  const size_t n = static_cast<size_t>(H) * W;
  for (size_t i = 0; i < n; ++i) {
    float m = -INFINITY;
    bool finite = true;
    for (int c = 0; c < C; ++c) {
      finite = finite && std::isfinite(in[c][i]);
      m = std::max(m, in[c][i]);
    }
    if (!finite) {
      for (int c = 0; c < C; ++c) out[c][i] = 1.0f / C;
      continue;
    }
    double sum = 0;
    for (int c = 0; c < C; ++c) sum += (out[c][i] = std::exp(in[c][i] - m));
    const float inv = static_cast<float>(1.0 / sum);
    for (int c = 0; c < C; ++c) out[c][i] *= inv;
  }
  return probs;
}

cv::Mat argmaxLabels(const std::vector<cv::Mat>& probabilities) {
  if (probabilities.empty() || probabilities.size() > 256) throw Error("argmax: expected 1..256 class maps");
  const cv::Size size = probabilities[0].size();
  cv::Mat labels(size, CV_8UC1, cv::Scalar(0));
  cv::Mat best = probabilities[0].clone();
  for (size_t c = 1; c < probabilities.size(); ++c) {
    cv::Mat better;
    cv::compare(probabilities[c], best, better, cv::CMP_GT);
    probabilities[c].copyTo(best, better);
    labels.setTo(cv::Scalar(static_cast<double>(c)), better);
  }
  return labels;
}

cv::Mat colorizeLabels(const cv::Mat& labels, const std::vector<cv::Vec3b>& palette_bgr) {
  cv::Mat out(labels.size(), CV_8UC3);
  for (int y = 0; y < labels.rows; ++y) {
    const uchar* l = labels.ptr<uchar>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < labels.cols; ++x) o[x] = l[x] < palette_bgr.size() ? palette_bgr[l[x]] : cv::Vec3b(0, 0, 0);
  }
  return out;
}

cv::Mat overlayLabels(const cv::Mat& bgr, const cv::Mat& labels, const std::vector<cv::Vec3b>& palette_bgr,
                      double alpha) {
  cv::Mat colour = colorizeLabels(labels, palette_bgr);
  if (colour.size() != bgr.size()) cv::resize(colour, colour, bgr.size(), 0, 0, cv::INTER_NEAREST);
  cv::Mat out;
  cv::addWeighted(bgr, 1.0 - alpha, colour, alpha, 0.0, out);
  // Black palette entries (background, void) leave the image as it is, so the labelled objects stand out.
  cv::Mat black;
  cv::inRange(colour, cv::Scalar(0, 0, 0), cv::Scalar(0, 0, 0), black);
  bgr.copyTo(out, black);
  return out;
}

namespace {
ModelCard requireSegmentationCard(ModelCard card) {
  if (card.task != Task::Segmentation)
    throw Error(card.card_path, "field 'task': a segmenter needs a segmentation card");
  return card;
}
}  // namespace

OnnxSegmenter::OnnxSegmenter(ModelCard card, const OnnxOptions& options)
    : net_(requireSegmentationCard(std::move(card)), options) {}

Segmentation OnnxSegmenter::segment(const cv::Mat& bgr) {
  const cv::Mat scores = net_.forward(bgr);
  Segmentation s;
  s.probabilities = softmaxChannels(scores);
  for (auto& p : s.probabilities)
    if (p.size() != bgr.size()) cv::resize(p, p, bgr.size(), 0, 0, cv::INTER_LINEAR);
  // Bilinear weights are a convex combination, so the resampled maps still sum to 1 (up to rounding).
  s.labels = argmaxLabels(s.probabilities);
  return s;
}

}  // namespace cnnslam::cnn
