// A plain folder of images (png/jpg, in natural name order: 2.png before 10.png) with a camera YAML (camera.yaml
// inside, or --calib). Timestamps come from times.txt when present (one per line in the images' order, or
// "name timestamp" lines, matched by name), else frame / fps (30).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/io/list_dataset.h"
#include "cnnslam/io/text_lines.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/natural_order.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

namespace {
bool isImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff";
}
}  // namespace

std::unique_ptr<Dataset> openImageFolder(const fs::path& root, const DatasetOptions& options) {
  fs::path yaml;
  if (options.camera_yaml) yaml = *options.camera_yaml;
  else if (fs::exists(root / "camera.yaml")) yaml = root / "camera.yaml";
  else throw Error(root, "image folder has no camera.yaml; pass one with --calib FILE.yaml");

  std::vector<fs::path> images;
  for (const auto& entry : fs::directory_iterator(root))
    if (entry.is_regular_file() && isImageFile(entry.path())) images.push_back(entry.path());
  std::sort(images.begin(), images.end(), [](const fs::path& a, const fs::path& b) {
    return util::naturalLess(a.filename().string(), b.filename().string());
  });
  // A calibration without an image size (DROID-SLAM's) takes the first image's.
  const camera::PinholeCamera cam = camera::loadCameraYaml(yaml, [&]() -> std::optional<camera::ImageSize> {
    if (images.empty()) return std::nullopt;
    const cv::Mat image = readColorImage(images.front());
    return camera::ImageSize{image.cols, image.rows};
  });

  std::vector<double> times;
  if (fs::exists(root / "times.txt")) {
    const fs::path file = root / "times.txt";
    std::ifstream in(file);
    std::vector<double> in_order;
    std::unordered_map<std::string, double> by_name;
    forEachDataLine(in, [&](const std::string& line, int line_no) {
      std::istringstream fields(line);
      std::string a, b;
      fields >> a >> b;
      const std::string where = file.string() + ": line " + std::to_string(line_no);
      double t = 0;
      try {
        t = std::stod(b.empty() ? a : b);
      } catch (const std::exception&) {
        t = std::nan("");
      }
      if (!std::isfinite(t)) throw Error(where + ": not a timestamp");
      if (b.empty()) {
        in_order.push_back(t);
      } else {
        if (!in_order.empty())
          throw Error(where + ": a name and a timestamp, where earlier lines have a timestamp only");
        if (!by_name.emplace(fs::path(a).filename().string(), t).second) throw Error(where + ": " + a + " twice");
      }
    });
    if (!by_name.empty()) {
      // The images' order stays the names'; each takes the timestamp its line gives.
      for (const fs::path& image : images) {
        auto it = by_name.find(image.filename().string());
        if (it == by_name.end()) it = by_name.find(image.stem().string());
        if (it == by_name.end()) throw Error(file, "has no timestamp for " + image.filename().string());
        times.push_back(it->second);
      }
    } else {
      times = std::move(in_order);
      if (times.size() != images.size())
        throw Error(file, "has " + std::to_string(times.size()) + " timestamps for " + std::to_string(images.size()) +
                              " images");
    }
  }

  std::vector<FrameEntry> entries;
  for (size_t i = 0; i < images.size(); ++i) {
    if (options.max_frames >= 0 && static_cast<int>(entries.size()) >= options.max_frames) break;
    FrameEntry e;
    e.timestamp_s = times.empty() ? i / 30.0 : times[i];
    e.image = images[i];
    entries.push_back(std::move(e));
  }
  return std::make_unique<ListDataset>("image folder", root, cam, std::move(entries), 1.0, false);
}

}  // namespace cnnslam::io
