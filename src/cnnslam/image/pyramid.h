#pragma once
// Float intensity pyramid with central-difference gradients, for the direct tracker.
// Every buffer is allocated in the constructor; build() only writes into them, so a pyramid
// reused frame after frame never allocates.
#include <vector>

#include <opencv2/core.hpp>

namespace cnnslam::image {

struct PyramidLevel {
  cv::Mat intensity;  // CV_32F, 0..255
  cv::Mat grad_x;     // CV_32F, (I(x+1) - I(x-1)) / 2; 0 on the one-pixel border
  cv::Mat grad_y;     // CV_32F, (I(y+1) - I(y-1)) / 2; 0 on the one-pixel border
  cv::Mat grad_mag;   // CV_32F, sqrt(gx^2 + gy^2)
  int width = 0;
  int height = 0;
  double scale = 1.0;  // 1 / 2^level: level pixel = scale * level-0 pixel (before the 0.5 shift)
  // A depth sensor's image of the same frame (Pyramid::buildDepth), empty otherwise. depth_m: CV_32F metres,
  // 0 unknown; depth_gx / depth_gy: its central differences (m per pixel), NaN where either neighbour is
  // unknown or on another surface, so that no residual is taken across a depth edge.
  cv::Mat depth_m, depth_gx, depth_gy;
};

class Pyramid {
 public:
  // Throws cnnslam::Error if width or height <= 0, num_levels < 1, or a level would be
  // smaller than kMinLevelSize in either dimension.
  Pyramid(int width, int height, int num_levels);

  // image: CV_8UC1, CV_8UC3 (BGR, converted like cv::imread's grayscale) or CV_32FC1, exactly
  // width x height (else throws cnnslam::Error). Level 0 is the image as float 0..255;
  // level i+1 is the 2x2 box average of level i (odd sizes drop the last row/column).
  void build(const cv::Mat& image);
  // depth_m: CV_32FC1 metres (0 or non-finite: unknown), width x height (else throws cnnslam::Error). Level
  // i+1 is the 2x2 mean where all four depths are known and lie on one surface (within max_depth_jump of
  // each other, relative), else unknown: averaging across an edge would invent a surface between the two.
  // clearDepth() drops it (a frame without depth).
  void buildDepth(const cv::Mat& depth_m, float max_depth_jump = 0.05f);
  void clearDepth();
  bool hasDepth() const { return !levels_.front().depth_m.empty(); }

  int numLevels() const { return static_cast<int>(levels_.size()); }
  const PyramidLevel& level(int i) const { return levels_.at(static_cast<size_t>(i)); }
  int width() const { return levels_.front().width; }
  int height() const { return levels_.front().height; }

  static constexpr int kMinLevelSize = 8;

 private:
  std::vector<PyramidLevel> levels_;
  cv::Mat gray8_;  // scratch for BGR input
};

// Intrinsics at pyramid level i for 2x2 averaging (pixel centres at integer coordinates):
// fx_i = fx / 2^i, cx_i = (cx + 0.5) / 2^i - 0.5.
inline double levelFocal(double f, int level) { return f / static_cast<double>(1 << level); }
inline double levelPrincipal(double c, int level) {
  return (c + 0.5) / static_cast<double>(1 << level) - 0.5;
}

}  // namespace cnnslam::image
