#include "cnnslam/io/list_dataset.h"

#include "cnnslam/io/image_io.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {

ListDataset::ListDataset(std::string format, std::filesystem::path root, camera::PinholeCamera camera,
                         std::vector<FrameEntry> entries, double depth_factor, bool load_depth)
    : format_(std::move(format)),
      root_(std::move(root)),
      camera_(camera),
      entries_(std::move(entries)),
      depth_factor_(depth_factor),
      load_depth_(load_depth) {
  if (entries_.empty()) throw Error(root_, "empty sequence: no frames found (" + format_ + " layout)");
  for (size_t i = 1; i < entries_.size(); ++i)
    if (!(entries_[i].timestamp_s > entries_[i - 1].timestamp_s))
      throw Error(root_, "frame timestamps are not strictly increasing at frame " + std::to_string(i) + " (" +
                             entries_[i].image.filename().string() + ")");
  for (const auto& e : entries_) {
    has_depth_ = has_depth_ || !e.depth.empty();
    has_gt_ = has_gt_ || e.T_w_c_gt.has_value();
  }
}

data::Frame ListDataset::load(size_t i, bool with_depth) const {
  if (i >= entries_.size()) throw Error(root_, "frame index " + std::to_string(i) + " out of range");
  const FrameEntry& e = entries_[i];
  data::Frame f;
  f.index = static_cast<int>(i);
  f.timestamp_s = e.timestamp_s;
  f.image_path = e.image.string();
  f.image_bgr = readColorImage(e.image);
  if (f.image_bgr.cols != camera_.width() || f.image_bgr.rows != camera_.height())
    throw Error(e.image, "image is " + std::to_string(f.image_bgr.cols) + "x" + std::to_string(f.image_bgr.rows) +
                             ", the camera is " + std::to_string(camera_.width()) + "x" +
                             std::to_string(camera_.height()));
  if (with_depth && load_depth_ && !e.depth.empty())
    f.depth_m = readDepthImage(e.depth, depth_factor_, f.image_bgr.size());
  f.T_w_c_gt = e.T_w_c_gt;
  return f;
}

data::Trajectory ListDataset::groundTruth() const {
  data::Trajectory trajectory;
  for (const auto& e : entries_)
    if (e.T_w_c_gt) trajectory.push_back({e.timestamp_s, *e.T_w_c_gt});
  return trajectory;
}

std::string ListDataset::describe() const {
  return format_ + " sequence " + root_.string() + ": " + std::to_string(entries_.size()) + " frames, " +
         std::to_string(camera_.width()) + "x" + std::to_string(camera_.height()) +
         (has_depth_ ? ", depth" : "") + (has_gt_ ? ", ground truth" : "");
}

}  // namespace cnnslam::io
