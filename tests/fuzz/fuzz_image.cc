// Colour images (io::readColorImage): PNG, JPEG, TIFF and whatever else OpenCV decodes. The file is named
// by what its first bytes say it is, so the truncation checks that go by extension run as they would.
#include <opencv2/core.hpp>

#include "cnnslam/io/image_io.h"
#include "fuzz_input.h"

namespace {
const char* extensionFor(const std::uint8_t* data, std::size_t size) {
  if (size >= 2 && data[0] == 0xFF && data[1] == 0xD8) return "jpg";
  if (size >= 4 && ((data[0] == 'I' && data[1] == 'I') || (data[0] == 'M' && data[1] == 'M'))) return "tiff";
  return "png";
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cnnslam;
  const auto path = fuzz::writeInput(data, size, std::string("image.") + extensionFor(data, size));
  fuzz::expectValueOrError([&] {
    const cv::Mat image = io::readColorImage(path);
    if (image.empty() || image.type() != CV_8UC3) std::abort();  // the documented result, or an error
  });
  return 0;
}
