#pragma once
// One exception type for every bad-input case: the CLI catches it and prints what() as one line.
#include <filesystem>
#include <stdexcept>
#include <string>

namespace cnnslam {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
  // "<path>: <problem>", the form every message about a file takes.
  Error(const std::filesystem::path& file, const std::string& problem)
      : std::runtime_error(file.string() + ": " + problem) {}
};

}  // namespace cnnslam
