#pragma once
// The Dataset every folder format reduces to: a list of (timestamp, image, depth, pose) entries.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cnnslam/io/frame_source.h"

namespace cnnslam::io {

struct FrameEntry {
  double timestamp_s = 0.0;
  std::filesystem::path image;
  std::filesystem::path depth;                  // empty: no depth for this frame
  std::optional<geometry::SE3> T_w_c_gt;
};

class ListDataset : public Dataset {
 public:
  // Throws cnnslam::Error naming `root` when `entries` is empty or timestamps are not strictly increasing.
  ListDataset(std::string format, std::filesystem::path root, camera::PinholeCamera camera,
              std::vector<FrameEntry> entries, double depth_factor, bool load_depth);

  size_t size() const override { return entries_.size(); }
  bool hasDepth() const override { return has_depth_; }
  bool hasGroundTruth() const override { return has_gt_; }
  data::Trajectory groundTruth() const override;
  const camera::PinholeCamera& camera() const override { return camera_; }
  std::string describe() const override;
  const std::vector<FrameEntry>& entries() const { return entries_; }

 protected:
  data::Frame load(size_t i, bool with_depth) const override;

 private:
  std::string format_;
  std::filesystem::path root_;
  camera::PinholeCamera camera_;
  std::vector<FrameEntry> entries_;
  double depth_factor_;
  bool load_depth_;
  bool has_depth_ = false, has_gt_ = false;
};

// Readers of the folder formats (each throws cnnslam::Error naming the offending file).
std::unique_ptr<Dataset> openTumRgbd(const std::filesystem::path& root, const DatasetOptions& options);
std::unique_ptr<Dataset> openIclNuim(const std::filesystem::path& root, const DatasetOptions& options);
std::unique_ptr<Dataset> openSevenScenes(const std::filesystem::path& root, const DatasetOptions& options);
std::unique_ptr<Dataset> openImageFolder(const std::filesystem::path& root, const DatasetOptions& options);

// The TUM RGB-D calibration for a sequence name containing freiburg1/2/3 (fr1/fr2/fr3), else the ROS default
// 525/525/319.5/239.5 (what the benchmark recommends for unknown sequences), at 640x480.
camera::PinholeCamera tumCalibrationFor(const std::string& sequence_name);

}  // namespace cnnslam::io
