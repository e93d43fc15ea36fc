#pragma once
// Everything the pipeline reports goes through an OutputSink (as DSO's Output3DWrapper): the core never
// depends on a viewer or on files; headless is the default. Sinks are called from the frame thread.
#include <array>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "cnnslam/geometry/se3.h"
#include "cnnslam/geometry/sim3.h"

namespace cnnslam::publish {

struct FrameReport {
  int index = 0;
  double timestamp_s = 0.0;
  geometry::SE3 T_w_c;
  bool tracked = false;      // false: the pose is a prediction (tracking failed on this frame)
  bool new_keyframe = false;
  int keyframe_id = -1;      // the key-frame this frame was tracked against
  float usable_share = 0.0f;
  float residual_rms = 0.0f;
  double tracking_ms = 0.0;  // the whole frame: preprocess + pyramid + align + key-frame
  // Where the time went (milliseconds) and the Gauss-Newton iterations per pyramid level (finest first).
  double preprocess_ms = 0.0, pyramid_ms = 0.0, align_ms = 0.0, keyframe_ms = 0.0, refine_ms = 0.0;
  std::array<int, 6> iterations{};
  std::string failure;       // why tracking failed, when it did
  // How the pose was found when the constant-velocity guess failed (at most one is set).
  bool duplicate = false;     // the image is the previous one again (a repeated frame)
  bool relocalised = false;   // found again among all key-frames (features, then direct alignment)
  bool reinitialised = false; // lost too long: a new key-frame started here at the best pose estimate
  // An older key-frame made active again on this frame (tracking::KeyframePolicy::reuse_within): the
  // key-frame the frame was first tracked against, and its pose relative to that one by that tracking; the
  // two trackings of one frame measure the pose between the key-frames (-1: none).
  int reused_from_keyframe_id = -1;
  geometry::SE3 T_from_c;
};

// How a key-frame's pose relates to its parent's.
enum class ParentLink {
  Tracked,        // tracked from the parent: the odometry's relative pose is a measurement
  Relocalised,    // found again against the parent by features and direct alignment (the parent may be old)
  Reinitialised,  // started after tracking was lost: its pose relative to the parent is a guess
};

// A key-frame is reported twice: when it is made (final = false), and with its refined depth when it stops
// being the active key-frame or the run ends (final = true; again if it becomes active once more).
struct KeyframeReport {
  int id = 0;
  int parent_id = -1;        // the key-frame it was tracked from when it was made (-1: the first)
  ParentLink parent_link = ParentLink::Tracked;
  bool final = false;
  int frame_index = 0;
  double timestamp_s = 0.0;
  geometry::SE3 T_w_kf;
  cv::Mat depth_m;           // processing resolution, 0 = unknown
  cv::Mat depth_var_m2;      // may be empty
  cv::Mat network_depth_m;   // the depth network's own estimate at the map's scale, before any fusion (monocular)
  cv::Mat image_bgr;         // processing resolution
  // Grey, 8-bit, at the input's resolution and undistorted to the processing camera's view (that camera
  // scaled to this size): the detail that features need (loop closure); may be empty.
  cv::Mat gray8_detail;
};

// After an optimisation of the key-frame graph (a loop closed, the bundle moved key-frames): every key-frame's
// pose as it now stands (S_w_kf maps its points, in its depth units, into the world), as DSO publishes its
// key-frames after each optimisation. Frames re-place with their key-frame (FrameReport::keyframe_id).
struct KeyframePosesReport {
  int optimisation = 0;  // counts up through the run
  std::map<int, geometry::Sim3> S_w_kf;
};

// The global model (paper Sec. 3.5) as it stands. While the run goes (when the system is asked for a live
// model): fused again from the key-frames so far at their latest poses after an optimisation moved them or
// new ones came, so that it follows every loop closure (no depth corrections, no mesh). After the run: the
// final model, the points of map.ply.
struct ModelReport {
  bool final = false;
  int optimisation = 0;            // the latest KeyframePosesReport::optimisation it was fused at
  std::vector<int> keyframe_ids;   // the key-frames fused into it
  std::vector<Eigen::Vector3f> positions_w;
  std::vector<cv::Vec3b> colours_bgr;  // the images' colours
  std::vector<int> labels;         // per point, its class (-1: none); empty without semantics
  std::vector<std::string> class_names;  // by class id, with semantics
  std::vector<cv::Vec3b> palette_bgr;    // by class id, with semantics
};

class OutputSink {
 public:
  virtual ~OutputSink() = default;
  virtual void onFrame(const FrameReport&) {}
  virtual void onKeyframe(const KeyframeReport&) {}
  virtual void onKeyframePoses(const KeyframePosesReport&) {}
  virtual void onModel(const ModelReport&) {}
};

// Fans reports out to several sinks.
class SinkList : public OutputSink {
 public:
  void add(OutputSink* sink) { sinks_.push_back(sink); }
  void onFrame(const FrameReport& r) override {
    for (auto* s : sinks_) s->onFrame(r);
  }
  void onKeyframe(const KeyframeReport& r) override {
    for (auto* s : sinks_) s->onKeyframe(r);
  }
  void onKeyframePoses(const KeyframePosesReport& r) override {
    for (auto* s : sinks_) s->onKeyframePoses(r);
  }
  void onModel(const ModelReport& r) override {
    for (auto* s : sinks_) s->onModel(r);
  }

 private:
  std::vector<OutputSink*> sinks_;
};

}  // namespace cnnslam::publish
