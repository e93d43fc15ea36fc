#pragma once
// SHA-256 of a file (OpenSSL's libcrypto), as `sha256sum` prints it: 64 lower-case hex digits.
#include <filesystem>
#include <string>

namespace cnnslam::util {

// Throws cnnslam::Error naming the file if it cannot be read.
std::string sha256File(const std::filesystem::path& path);

}  // namespace cnnslam::util
