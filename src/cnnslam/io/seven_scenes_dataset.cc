// Microsoft 7-Scenes native layout: frame-NNNNNN.color.{png,jpg}, frame-NNNNNN.depth.png (uint16 millimetres,
// 0 and 65535 invalid), frame-NNNNNN.pose.txt (4x4 camera-to-world). 30 Hz, no timestamps: t = i / 30.
// K = 585/585/320/240 (the dataset's nominal values; camera-intrinsics.txt or a YAML overrides it).
#include <cstdlib>
#include <fstream>
#include <optional>
#include <regex>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/io/list_dataset.h"
#include "cnnslam/util/error.h"

#include <spdlog/spdlog.h>

namespace cnnslam::io {
namespace fs = std::filesystem;

namespace {
// A pose of +-inf or nan marks a frame where the dataset's tracking failed: that frame has no ground truth.
std::optional<geometry::SE3> readPose4x4(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path, "cannot open pose file");
  Eigen::Matrix4d M;
  std::string token;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      char* end = nullptr;
      if (!(in >> token)) throw Error(path, "expected 16 numbers (a 4x4 camera-to-world matrix)");
      M(r, c) = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0')
        throw Error(path, "expected 16 numbers (a 4x4 camera-to-world matrix), found '" + token + "'");
    }
  if (!M.allFinite()) return std::nullopt;
  const Eigen::Matrix3d R = M.block<3, 3>(0, 0);
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-3 || R.determinant() < 0)
    throw Error(path, "pose rotation is not orthonormal");
  return geometry::SE3::fromMatrix(M);
}

camera::PinholeCamera readIntrinsicsTxt(const fs::path& path, int width, int height) {
  std::ifstream in(path);
  Eigen::Matrix3d K;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (!(in >> K(r, c))) throw Error(path, "expected a 3x3 intrinsics matrix");
  return camera::PinholeCamera(width, height, K(0, 0), K(1, 1), K(0, 2), K(1, 2));
}
}  // namespace

std::unique_ptr<Dataset> openSevenScenes(const fs::path& root, const DatasetOptions& options) {
  const std::regex color_re(R"(frame-(\d{6})\.color\.(png|jpg))");
  std::vector<std::pair<int, fs::path>> colors;
  for (const auto& entry : fs::directory_iterator(root)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, m, color_re)) colors.emplace_back(std::stoi(m[1]), entry.path());
  }
  std::sort(colors.begin(), colors.end());
  for (size_t i = 1; i < colors.size(); ++i)
    if (colors[i].first == colors[i - 1].first)
      throw Error(colors[i].second, "duplicate frame number (both .png and .jpg colour images?)");

  // A calibration without an image size (DROID-SLAM's) takes the first frame's.
  const auto first_frame_size = [&]() -> std::optional<camera::ImageSize> {
    if (colors.empty()) return std::nullopt;
    const cv::Mat image = readColorImage(colors.front().second);
    return camera::ImageSize{image.cols, image.rows};
  };
  camera::PinholeCamera cam(640, 480, 585.0, 585.0, 320.0, 240.0);
  if (options.camera_yaml) cam = camera::loadCameraYaml(*options.camera_yaml, first_frame_size);
  else if (fs::exists(root / "camera.yaml")) cam = camera::loadCameraYaml(root / "camera.yaml", first_frame_size);
  else if (const auto size = first_frame_size()) {
    // camera-intrinsics.txt holds no image size: the frames' own (a folder in this layout from another camera,
    // or resized frames, is not 640x480).
    if (fs::exists(root / "camera-intrinsics.txt"))
      cam = readIntrinsicsTxt(root / "camera-intrinsics.txt", size->width, size->height);
    else if (size->width != 640 || size->height != 480) {
      // The nominal values are the 640x480 Kinect's: scaled to the frames' size, which is a guess.
      const double sx = size->width / 640.0, sy = size->height / 480.0;
      cam = camera::PinholeCamera(size->width, size->height, 585.0 * sx, 585.0 * sy, (320.0 + 0.5) * sx - 0.5,
                                  (240.0 + 0.5) * sy - 0.5);
      spdlog::warn("{}: no camera-intrinsics.txt or camera.yaml and {}x{} frames: 7-Scenes' 640x480 intrinsics scaled "
                   "to them (fx {:.1f}); give --calib for this camera's own",
                   root.string(), size->width, size->height, cam.fx());
    }
  }

  std::vector<FrameEntry> entries;
  for (const auto& [number, color] : colors) {
    if (options.max_frames >= 0 && static_cast<int>(entries.size()) >= options.max_frames) break;
    char stem[32];
    std::snprintf(stem, sizeof(stem), "frame-%06d", number);
    FrameEntry e;
    e.timestamp_s = number / 30.0;
    e.image = color;
    const fs::path depth = root / (std::string(stem) + ".depth.png");
    if (fs::exists(depth)) e.depth = depth;
    const fs::path pose = root / (std::string(stem) + ".pose.txt");
    if (fs::exists(pose)) e.T_w_c_gt = readPose4x4(pose);
    entries.push_back(std::move(e));
  }
  auto dataset = std::make_unique<ListDataset>("7-Scenes", root, cam, std::move(entries), 1000.0, options.load_depth);
  return dataset;
}

}  // namespace cnnslam::io
