// Depth images (io::readDepthImage): 16-bit PNG scaled by the depth factor, float TIFF in metres.
#include <cmath>

#include <opencv2/core.hpp>

#include "cnnslam/io/image_io.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cnnslam;
  const bool tiff = size >= 4 && ((data[0] == 'I' && data[1] == 'I') || (data[0] == 'M' && data[1] == 'M'));
  const auto path = fuzz::writeInput(data, size, tiff ? "depth.tiff" : "depth.png");
  fuzz::expectValueOrError([&] {
    const cv::Mat depth_m = io::readDepthImage(path, 5000.0);
    if (depth_m.empty() || depth_m.type() != CV_32FC1) std::abort();
    // Downstream code takes every depth as finite and non-negative (0 = none).
    for (int y = 0; y < depth_m.rows; ++y)
      for (int x = 0; x < depth_m.cols; ++x) {
        const float d = depth_m.at<float>(y, x);
        if (!std::isfinite(d) || d < 0.0f) std::abort();
      }
  });
  return 0;
}
