#include <regex>

#include "cnnslam/io/list_dataset.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

namespace {
bool hasSevenScenesFrames(const fs::path& root) {
  // Any frame number: a user's excerpt of a sequence need not start at frame-000000.
  static const std::regex color_re(R"(frame-\d{6}\.color\.(png|jpg))");
  for (const auto& entry : fs::directory_iterator(root))
    if (std::regex_match(entry.path().filename().string(), color_re)) return true;
  return false;
}
bool hasGtFreiburg(const fs::path& root) {
  for (const auto& entry : fs::directory_iterator(root))
    if (entry.path().filename().string().ends_with(".gt.freiburg")) return true;
  return false;
}
}  // namespace

std::unique_ptr<Dataset> openDataset(const fs::path& path, const DatasetOptions& options) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path, "dataset folder does not exist");
  if (!fs::is_directory(path, ec)) throw Error(path, "dataset path is not a folder (for a video file use --video)");
  try {
    if (fs::exists(path / "rgb.txt")) return openTumRgbd(path, options);
    if (fs::exists(path / "associations.txt") && hasGtFreiburg(path)) return openIclNuim(path, options);
    if (hasSevenScenesFrames(path)) return openSevenScenes(path, options);
    return openImageFolder(path, options);
  } catch (const fs::filesystem_error& e) {
    throw Error(path, std::string("cannot read the folder: ") + e.code().message());
  }
}

}  // namespace cnnslam::io
