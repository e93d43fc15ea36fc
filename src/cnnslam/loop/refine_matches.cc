#include "cnnslam/loop/refine_matches.h"

#include <opencv2/video/tracking.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::loop {

std::vector<bool> refineMatches(const cv::Mat& a, const cv::Mat& b, const std::vector<cv::Point2f>& from,
                                std::vector<cv::Point2f>& to, const MatchRefinement& s) {
  if (a.type() != CV_8UC1 || b.type() != CV_8UC1 || a.size() != b.size())
    throw Error("refineMatches: two 8-bit grey images of one size expected");
  if (from.size() != to.size()) throw Error("refineMatches: as many points in each image expected");
  std::vector<bool> moved(from.size(), false);
  if (from.empty()) return moved;
  const cv::Size window(s.window_px, s.window_px);
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  std::vector<cv::Point2f> refined = to, back = from;
  std::vector<uchar> ok_to, ok_back;
  std::vector<float> err;
  // One pyramid level: the corners are within a few pixels already.
  cv::calcOpticalFlowPyrLK(a, b, from, refined, ok_to, err, window, 1, stop, cv::OPTFLOW_USE_INITIAL_FLOW);
  cv::calcOpticalFlowPyrLK(b, a, refined, back, ok_back, err, window, 1, stop, cv::OPTFLOW_USE_INITIAL_FLOW);
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (!ok_to[i] || !ok_back[i]) continue;
    if (cv::norm(back[i] - from[i]) > s.max_back_px || cv::norm(refined[i] - to[i]) > s.max_shift_px) continue;
    to[i] = refined[i];
    moved[i] = true;
  }
  return moved;
}

}  // namespace cnnslam::loop
