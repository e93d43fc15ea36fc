// TUM RGB-D benchmark layout: rgb.txt / depth.txt ("timestamp filename"), groundtruth.txt (TUM trajectory),
// depth PNG in units of 1/5000 m. Camera: --camera YAML, else camera.yaml in the folder, else fr1/fr2/fr3 by name.
#include <fstream>
#include <sstream>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/data/association.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/io/list_dataset.h"
#include "cnnslam/io/text_lines.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

namespace {
struct ListLine {
  double timestamp_s;
  fs::path file;
};

std::vector<ListLine> readFileList(const fs::path& list_path, const fs::path& root) {
  std::ifstream in(list_path);
  if (!in) throw Error(list_path, "cannot open file list");
  std::vector<ListLine> out;
  forEachDataLine(in, [&](std::string& line, int line_no) {
    std::istringstream fields(line);
    ListLine entry;
    std::string file;
    if (!(fields >> entry.timestamp_s >> file))
      throw Error(list_path.string() + ": line " + std::to_string(line_no) + ": expected 'timestamp filename'");
    if (!out.empty() && entry.timestamp_s <= out.back().timestamp_s)
      throw Error(list_path.string() + ": line " + std::to_string(line_no) + ": timestamp " +
                  std::to_string(entry.timestamp_s) + " is not after the previous one (" +
                  (entry.timestamp_s == out.back().timestamp_s ? "duplicate" : "unsorted") + ")");
    entry.file = root / file;
    out.push_back(entry);
  });
  return out;
}
}  // namespace

camera::PinholeCamera tumCalibrationFor(const std::string& name) {
  // Calibrations published with the benchmark (colour camera, 640x480).
  if (name.find("freiburg1") != std::string::npos || name.find("fr1") != std::string::npos)
    return camera::PinholeCamera(640, 480, 517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
  if (name.find("freiburg2") != std::string::npos || name.find("fr2") != std::string::npos)
    return camera::PinholeCamera(640, 480, 520.9, 521.0, 325.1, 249.7, {0.2312, -0.7849, -0.0033, -0.0001, 0.9172});
  if (name.find("freiburg3") != std::string::npos || name.find("fr3") != std::string::npos)
    return camera::PinholeCamera(640, 480, 535.4, 539.2, 320.1, 247.6);
  return camera::PinholeCamera(640, 480, 525.0, 525.0, 319.5, 239.5);
}

std::unique_ptr<Dataset> openTumRgbd(const fs::path& root, const DatasetOptions& options) {
  const auto rgb = readFileList(root / "rgb.txt", root);
  std::vector<ListLine> depth;
  if (fs::exists(root / "depth.txt") && options.load_depth) depth = readFileList(root / "depth.txt", root);
  data::Trajectory gt;
  if (fs::exists(root / "groundtruth.txt")) gt = readTrajectoryTum(root / "groundtruth.txt");

  // A calibration without an image size (DROID-SLAM's) takes the first frame's.
  const auto first_frame_size = [&]() -> std::optional<camera::ImageSize> {
    if (rgb.empty()) return std::nullopt;
    const cv::Mat image = readColorImage(rgb.front().file);
    return camera::ImageSize{image.cols, image.rows};
  };
  camera::PinholeCamera cam;
  if (options.camera_yaml) cam = camera::loadCameraYaml(*options.camera_yaml, first_frame_size);
  else if (fs::exists(root / "camera.yaml")) cam = camera::loadCameraYaml(root / "camera.yaml", first_frame_size);
  else cam = tumCalibrationFor(fs::absolute(root).lexically_normal().string());

  std::vector<double> t_rgb, t_depth;
  for (const auto& l : rgb) t_rgb.push_back(l.timestamp_s);
  for (const auto& l : depth) t_depth.push_back(l.timestamp_s);
  std::vector<long> depth_of(rgb.size(), -1);
  for (const auto& [i, j] : data::associateTimestamps(t_rgb, t_depth, options.max_time_difference_s))
    depth_of[i] = static_cast<long>(j);

  std::vector<FrameEntry> entries;
  for (size_t i = 0; i < rgb.size(); ++i) {
    if (options.max_frames >= 0 && static_cast<int>(entries.size()) >= options.max_frames) break;
    FrameEntry e;
    e.timestamp_s = rgb[i].timestamp_s;
    e.image = rgb[i].file;
    if (depth_of[i] >= 0) e.depth = depth[static_cast<size_t>(depth_of[i])].file;
    e.T_w_c_gt = data::poseAt(gt, e.timestamp_s, 0.1, options.max_time_difference_s);
    entries.push_back(std::move(e));
  }
  return std::make_unique<ListDataset>("TUM RGB-D", root, cam, std::move(entries), 5000.0, options.load_depth);
}

}  // namespace cnnslam::io
