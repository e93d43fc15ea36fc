#include "cnnslam/io/frame_source.h"

namespace cnnslam::io {

data::Trajectory Dataset::groundTruth() const {
  // Default: load each frame's pose. Readers that hold the trajectory override this to avoid image I/O.
  data::Trajectory trajectory;
  for (size_t i = 0; i < size(); ++i) {
    const data::Frame f = frame(i);
    if (f.T_w_c_gt) trajectory.push_back({f.timestamp_s, *f.T_w_c_gt});
  }
  return trajectory;
}

std::optional<data::Frame> Dataset::next() {
  if (cursor_ >= size()) return std::nullopt;
  return load(cursor_++, stream_depth_);
}

}  // namespace cnnslam::io
