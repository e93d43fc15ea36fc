#pragma once
// A sink that keeps every frame report and the key-frame poses: the trajectory of every frame for the
// run's outputs, benchmarks and tests.
#include <vector>

#include "cnnslam/data/trajectory.h"
#include "cnnslam/publish/output_sink.h"

namespace cnnslam::publish {

class Recorder : public OutputSink {
 public:
  void onFrame(const FrameReport& r) override {
    frames.push_back(r);
    trajectory.push_back({r.timestamp_s, r.T_w_c});
  }
  void onKeyframe(const KeyframeReport& r) override {
    if (r.final) return;
    keyframes.push_back({r.timestamp_s, r.T_w_kf});
    keyframe_frames.push_back(r.frame_index);
  }

  std::vector<FrameReport> frames;
  data::Trajectory trajectory;  // every frame, camera-to-world
  data::Trajectory keyframes;   // key-frame poses at creation
  std::vector<int> keyframe_frames;
};

}  // namespace cnnslam::publish
