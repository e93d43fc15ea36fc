#pragma once
// Reading the images of a sequence with clear errors: a missing, truncated or undecodable file, or a depth
// image of the wrong size or type, is a cnnslam::Error naming the file.
#include <filesystem>

#include <opencv2/core/mat.hpp>

namespace cnnslam::io {

// Colour image as CV_8UC3 BGR (grey images are expanded). Throws cnnslam::Error on a missing, truncated
// (PNG without IEND, JPEG without its end marker) or undecodable file.
cv::Mat readColorImage(const std::filesystem::path& path);

// 16-bit depth PNG divided by `depth_factor` (5000 for TUM / ICL-NUIM, 1000 for 7-Scenes) as CV_32FC1 metres,
// 0 where invalid; float TIFF/EXR files are taken as metres already. `expected` (if non-empty) must match.
cv::Mat readDepthImage(const std::filesystem::path& path, double depth_factor, cv::Size expected = {});

// Writes CV_32FC1 metres as a 16-bit PNG scaled by `depth_factor` (0 = invalid; clamped to 65535).
void writeDepthPng(const std::filesystem::path& path, const cv::Mat& depth_m, double depth_factor = 5000.0);

}  // namespace cnnslam::io
