#include "cnnslam/io/image_io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Reads the last bytes to catch a truncated file that a decoder would silently pad.
void checkNotTruncated(const fs::path& path) {
  const std::string ext = lower(path.extension().string());
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(path, "cannot open image");
  const std::streamoff size = in.tellg();
  if (size == 0) throw Error(path, "image file is empty");
  if (ext == ".png") {
    // Every complete PNG ends with the IEND chunk: "IEND" + 4-byte CRC.
    if (size < 12) throw Error(path, "truncated PNG (no IEND chunk)");
    char tail[8];
    in.seekg(size - 8);
    in.read(tail, 8);
    if (std::string(tail, 4) != "IEND") throw Error(path, "truncated PNG (no IEND chunk)");
  } else if (ext == ".jpg" || ext == ".jpeg") {
    // A JPEG ends with the EOI marker FF D9 (some writers pad a few bytes after it).
    const std::streamoff n = std::min<std::streamoff>(size, 64);
    std::vector<unsigned char> tail(static_cast<size_t>(n));
    in.seekg(size - n);
    in.read(reinterpret_cast<char*>(tail.data()), n);
    bool found = false;
    for (std::streamoff i = n - 2; i >= 0 && !found; --i) found = tail[i] == 0xFF && tail[i + 1] == 0xD9;
    if (!found) throw Error(path, "truncated JPEG (no end-of-image marker)");
  }
}
}  // namespace

cv::Mat readColorImage(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path, "image file does not exist");
  checkNotTruncated(path);
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) throw Error(path, "cannot decode image (corrupt or not an image)");
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 257.0);
  if (image.depth() != CV_8U) throw Error(path, "unsupported colour image type (expected 8 or 16 bit)");
  if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  else if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  return image;
}

cv::Mat readDepthImage(const fs::path& path, double depth_factor, cv::Size expected) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path, "depth file does not exist");
  checkNotTruncated(path);
  cv::Mat raw = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (raw.empty()) throw Error(path, "cannot decode depth image (corrupt or not an image)");
  if (!expected.empty() && raw.size() != expected)
    throw Error(path, "depth image is " + std::to_string(raw.cols) + "x" + std::to_string(raw.rows) +
                          ", expected " + std::to_string(expected.width) + "x" + std::to_string(expected.height));
  cv::Mat depth_m;
  if (raw.depth() == CV_16U) {
    // 65535 is the "no reading" marker of 7-Scenes (and never a real depth in TUM's 1/5000 m units).
    cv::Mat invalid = raw == 65535;
    raw.convertTo(depth_m, CV_32F, 1.0 / depth_factor);
    depth_m.setTo(0.0f, invalid);
  } else if (raw.depth() == CV_32F) {
    depth_m = raw;
    // Non-finite and negative values mean "no depth" downstream.
    cv::patchNaNs(depth_m, 0.0);
    cv::max(depth_m, 0.0, depth_m);
    cv::Mat inf_mask = depth_m == std::numeric_limits<float>::infinity();
    depth_m.setTo(0.0f, inf_mask);
  } else {
    throw Error(path, "depth image must be 16-bit (scaled) or 32-bit float (metres)");
  }
  return depth_m;
}

void writeDepthPng(const fs::path& path, const cv::Mat& depth_m, double depth_factor) {
  CV_Assert(depth_m.type() == CV_32FC1);
  cv::Mat scaled(depth_m.size(), CV_16UC1);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* d = depth_m.ptr<float>(y);
    uint16_t* o = scaled.ptr<uint16_t>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      const double v = d[x] * depth_factor;
      o[x] = (std::isfinite(v) && v > 0) ? static_cast<uint16_t>(std::min(65535.0, std::round(v))) : 0;
    }
  }
  util::writeImageAtomic(path, scaled);
}

}  // namespace cnnslam::io
