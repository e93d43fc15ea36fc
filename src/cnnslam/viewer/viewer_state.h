#pragma once
// What the browser viewer shows, gathered as a sink while a run goes on (or loaded from a finished run's
// folder): the trajectory of every frame re-placed with its key-frame's latest pose (so a loop closure shows
// at once), the key-frames' poses (drawn as frustums), points from each key-frame's final depth (subsampled,
// in colour, moved with their key-frame), the current frame and its tracking state, counts and fps; and the
// global model where the run reports one (publish::ModelReport: live, after each optimisation, and final)
// or a finished run's folder holds it, by class with the classes' legend where it has labels. The key-frames
// fused into the model are shown by the model's points, the newer ones by their own.
// Thread-safe: the run reports from its threads, the web server reads from its own.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/publish/output_sink.h"

namespace cnnslam::viewer {

struct ViewerSettings {
  int point_stride_px = 6;         // every n-th pixel of a key-frame's depth becomes a point
  double image_interval_s = 0.2;   // the current frame's JPEG is made at most this often
  int image_width = 320;           // ... at this width
};

class ViewerState : public publish::OutputSink {
 public:
  // `camera`: the processing camera (key-frame depth maps are at its resolution), for the frustums and the points.
  explicit ViewerState(camera::PinholeCamera camera, ViewerSettings settings = {});

  void onFrame(const publish::FrameReport& r) override;
  void onKeyframe(const publish::KeyframeReport& r) override;
  void onKeyframePoses(const publish::KeyframePosesReport& r) override;
  void onModel(const publish::ModelReport& r) override;
  // The input image of the frame being tracked (any size, BGR); kept as a small JPEG now and then.
  void setCurrentImage(const cv::Mat& bgr);
  void setStatus(const std::string& status);  // "running", "completed", ...

  // A finished run: DIR/trajectory.txt, keyframes.txt (frustums), map.ply (points), run.json (counts).
  // Throws cnnslam::Error naming a file that is there but unreadable; trajectory.txt must be there.
  static std::unique_ptr<ViewerState> fromRunFolder(const std::filesystem::path& dir);

  // GET /api/state: {"status", "frames", "keyframes", "lost", "fps", "current": {index, tracked, failure},
  // "trajectory": [[x, y, z], ...], "keyframe_poses": [{"id", "T_w_c": 16 numbers row-major}],
  // "camera": {width, height, fx, fy, cx, cy}, "points": count, "version": changes so far,
  // "points_version": changes of what /api/points gives,
  // "classes": [{"id", "name", "colour": [r, g, b] 0..1, "points"}] (the legend; empty without semantics),
  // "model": {"points", "keyframes", "final", "optimisation"} (null before the first model)}
  nlohmann::json state() const;
  // GET /api/points: little-endian float32, 6 per point (x y z r g b, colours 0..1), world frame.
  // `by_class`: the model's points in their class's colour where it has classes (a run with semantic
  // labels; points without a class grey); the image's colours otherwise.
  std::string pointsBinary(bool by_class = false) const;
  // GET /api/frame.jpg: the latest frame (empty before the first).
  std::string frameJpeg() const;

 private:
  struct FrameRecord {
    int keyframe_id = -1;
    Eigen::Matrix4d T_kf_c = Eigen::Matrix4d::Identity();  // its pose relative to the key-frame (key-frame units)
    Eigen::Vector3d position_w = Eigen::Vector3d::Zero();  // as reported (the odometry's)
    bool tracked = false;
  };
  struct Keyframe {
    Eigen::Matrix4d T_w_kf = Eigen::Matrix4d::Identity();  // rigid part
    double scale = 1.0;                                    // world units per key-frame depth unit
    std::vector<Eigen::Vector3f> points_kf;                // key-frame frame, its depth units
    std::vector<Eigen::Vector3f> colours;                  // RGB 0..1
  };
  ViewerState() = default;
  Eigen::Vector3d framePosition(const FrameRecord& f) const;

  camera::PinholeCamera camera_;
  ViewerSettings settings_;
  mutable std::mutex mutex_;
  std::vector<FrameRecord> frames_;
  std::map<int, Keyframe> keyframes_;
  std::map<int, geometry::SE3> odometry_poses_;  // key-frame id -> its pose when made (frames' offsets)
  // The model (world frame; a finished run's, or the latest the run reported), the same points by class
  // (empty without semantics), and the key-frames it holds (their own points are not shown).
  std::vector<Eigen::Vector3f> model_points_, model_colours_, model_class_colours_;
  std::vector<int> model_keyframes_;  // ascending
  bool inModel(int keyframe_id) const {
    return std::binary_search(model_keyframes_.begin(), model_keyframes_.end(), keyframe_id);
  }
  nlohmann::json model_ = nullptr;
  nlohmann::json classes_ = nlohmann::json::array();  // the legend
  // The legend of points with these labels and class colours (RGB 0..1), named by `names` where it can.
  static nlohmann::json legend(const std::vector<int>& labels, const std::vector<Eigen::Vector3f>& class_colours,
                               const std::vector<std::string>& names);
  int lost_ = 0, last_index_ = -1;
  bool last_tracked_ = false;
  std::string last_failure_, status_ = "waiting for frames", jpeg_;
  long version_ = 0;
  long points_version_ = 0;  // changes only when /api/points would
  std::chrono::steady_clock::time_point first_frame_, last_frame_, last_image_;
  bool any_frame_ = false;
  double fixed_fps_ = -1;  // a finished run's (from run.json)
};

}  // namespace cnnslam::viewer
