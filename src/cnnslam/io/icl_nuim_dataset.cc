// ICL-NUIM in its TUM-compatible release: rgb/N.png, depth/N.png (1/5000 m), associations.txt
// ("N depth/N.png N rgb/N.png"), and <name>.gt.freiburg whose first column is the frame number.
// K = 481.20, 480.0, 319.5, 239.5. The dataset's documentation gives fy = -480 for its own (y-up, POV-Ray)
// convention; the TUM-compatible images and poses are y-down, so fy is +480 here (checked by reprojection on
// rendered data in tests/io). Timestamps: frame number / 30.
#include <fstream>
#include <map>
#include <sstream>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/io/list_dataset.h"
#include "cnnslam/io/text_lines.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

std::unique_ptr<Dataset> openIclNuim(const fs::path& root, const DatasetOptions& options) {
  fs::path gt_path;
  for (const auto& entry : fs::directory_iterator(root))
    if (entry.path().filename().string().ends_with(".gt.freiburg")) gt_path = entry.path();
  const fs::path assoc_path = root / "associations.txt";
  std::ifstream in(assoc_path);
  if (!in) throw Error(assoc_path, "cannot open associations file");

  struct Row {
    long number;
    fs::path rgb, depth;
  };
  std::vector<Row> rows;
  forEachDataLine(in, [&](std::string& line, int line_no) {
    std::istringstream fields(line);
    double t_depth = 0, t_rgb = 0;
    std::string depth, rgb;
    if (!(fields >> t_depth >> depth >> t_rgb >> rgb))
      throw Error(assoc_path.string() + ": line " + std::to_string(line_no) +
                  ": expected 'N depth/N.png N rgb/N.png'");
    rows.push_back({std::lround(t_rgb), root / rgb, root / depth});
  });

  // Ground truth: first column is the frame number. Some copies number from 1 while images start at 0;
  // detect that by the counts and shift.
  std::map<long, geometry::SE3> gt_by_number;
  if (!gt_path.empty()) {
    const data::Trajectory gt = readTrajectoryTum(gt_path);
    long shift = 0;
    if (!gt.empty() && !rows.empty() && std::lround(gt.front().timestamp_s) == rows.front().number + 1 &&
        gt.size() == rows.size())
      shift = -1;
    for (const auto& p : gt) gt_by_number[std::lround(p.timestamp_s) + shift] = p.T_w_c;
  }

  // A calibration without an image size (DROID-SLAM's) takes the first frame's.
  const auto first_frame_size = [&]() -> std::optional<camera::ImageSize> {
    if (rows.empty()) return std::nullopt;
    const cv::Mat image = readColorImage(rows.front().rgb);
    return camera::ImageSize{image.cols, image.rows};
  };
  camera::PinholeCamera cam(640, 480, 481.20, 480.0, 319.5, 239.5);
  if (options.camera_yaml) cam = camera::loadCameraYaml(*options.camera_yaml, first_frame_size);
  else if (fs::exists(root / "camera.yaml")) cam = camera::loadCameraYaml(root / "camera.yaml", first_frame_size);

  std::vector<FrameEntry> entries;
  for (const auto& r : rows) {
    if (options.max_frames >= 0 && static_cast<int>(entries.size()) >= options.max_frames) break;
    FrameEntry e;
    e.timestamp_s = r.number / 30.0;
    e.image = r.rgb;
    e.depth = r.depth;
    if (auto it = gt_by_number.find(r.number); it != gt_by_number.end()) e.T_w_c_gt = it->second;
    entries.push_back(std::move(e));
  }
  return std::make_unique<ListDataset>("ICL-NUIM", root, cam, std::move(entries), 5000.0, options.load_depth);
}

}  // namespace cnnslam::io
