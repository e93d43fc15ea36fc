#pragma once
// Sub-pixel refinement of feature matches. An ORB corner found at a coarser pyramid level (scale 1.2 a level)
// is only as precise as that level: half a pixel and more, which between two key-frames a few centimetres apart
// is a degree of rotation. Lucas-Kanade, started at the matched corner, aligns the other image's patch on the
// first one's pixel to a twentieth of a pixel where the patch has texture (docs/robustness.md).
#include <vector>

#include <opencv2/core.hpp>

namespace cnnslam::loop {

struct MatchRefinement {
  int window_px = 11;         // the patch's side
  double max_back_px = 0.5;   // the alignment back from the refined point must land this near `from`
  double max_shift_px = 3.0;  // a refined point further than this from its corner is not trusted
};

// For matches from[i] in `a` -> to[i] in `b` (8-bit grey images of one size): moves each to[i] to where `a`'s
// patch at from[i] aligns in `b`. A match whose alignment does not converge, does not come back, or moves too
// far keeps its corner. Returns per match whether it moved.
std::vector<bool> refineMatches(const cv::Mat& a, const cv::Mat& b, const std::vector<cv::Point2f>& from,
                                std::vector<cv::Point2f>& to, const MatchRefinement& settings = {});

}  // namespace cnnslam::loop
