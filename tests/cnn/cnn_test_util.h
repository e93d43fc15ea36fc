#pragma once
// Shared by the cnn tests: the project's cards and the ../shared weights they point at.
#include <filesystem>
#include <optional>
#include <string>

#include "test_support.h"

namespace cnnslam::cnn::testing {

inline std::filesystem::path cardPath(const std::string& file) {
  return std::filesystem::path(CNNSLAM_MODELS_DIR) / file;
}

}  // namespace cnnslam::cnn::testing
