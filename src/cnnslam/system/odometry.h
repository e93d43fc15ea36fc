#pragma once
// The frame-rate part of cnnslam: every frame is brought to the processing camera, tracked against the
// active key-frame, and a new key-frame is started when the pose is far from it. Key-frame depth comes
// from a KeyframeDepthSource (the sensor in RGB-D mode; the CNN and stereo refinement in monocular mode).
#include <deque>
#include <map>
#include <future>
#include <memory>
#include <optional>
#include <string>

#include "cnnslam/camera/undistorter.h"
#include "cnnslam/data/frame.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/loop/loop_detector.h"
#include "cnnslam/publish/output_sink.h"
#include "cnnslam/tracking/direct_tracker.h"
#include "cnnslam/tracking/keyframe_policy.h"
#include "cnnslam/tracking/reference_frame.h"
#include "cnnslam/system/map_file.h"

namespace cnnslam::system {

// What a depth source knows when a key-frame is made: the frame, how it maps to the processing camera, its
// pose, and the nearest existing key-frame (whose depth a new one is brought to the scale of, eq. 6-9).
struct KeyframeDepthRequest {
  const data::Frame& raw;
  const camera::Undistorter& to_processing;
  const cv::Mat& image_proc;          // grey, processing resolution
  geometry::SE3 T_w_c;                // pose of the new key-frame
  const cv::Mat* previous_depth_m = nullptr;   // nearest key-frame's depth (processing resolution), if any
  const cv::Mat* previous_var_m2 = nullptr;
  geometry::SE3 T_w_previous;
  // The two key-frames' images (processing resolution), where both are at hand: where they disagree the
  // scene changed and the previous depth is not fused (depth::dropChangedPixels).
  const image::PyramidLevel* image = nullptr;
  const image::PyramidLevel* previous_image = nullptr;
};

// Gives a new key-frame its depth (and variance) at the processing resolution, in two steps: predict() is
// the slow part (a network) and may run on another thread while frames are tracked, given only the frame;
// complete() is fast and needs the nearest key-frame as it is when the prediction is ready.
class KeyframeDepthSource {
 public:
  struct Prediction {
    cv::Mat depth_m;      // processing resolution, 0 = unknown
    bool metric = false;  // metres (metric network, eq. 5 applied), else relative units
    std::string error;    // why there is none
  };
  virtual ~KeyframeDepthSource() = default;
  // May run on another thread than complete() and the rest of the source, and reads none of the source's
  // state but its network; not reentrant: the odometry has at most one call in flight.
  virtual Prediction predict(const data::Frame& raw, const camera::Undistorter& to_processing) = 0;
  // Returns false when no usable depth results.
  virtual bool complete(const KeyframeDepthRequest& request, Prediction prediction, cv::Mat& depth_m,
                        cv::Mat& depth_var_m2) = 0;
  // Whether predict() is slow enough to be worth running in the background.
  virtual bool slow() const { return false; }
  virtual std::string name() const = 0;
  // The network's own depth for the last key-frame (at the map's scale, before fusion); empty if none.
  virtual cv::Mat networkDepth() const { return {}; }
};

// RGB-D mode: the dataset's depth image, with the Kinect axial noise model for its variance.
class SensorDepthSource : public KeyframeDepthSource {
 public:
  Prediction predict(const data::Frame& raw, const camera::Undistorter& to_processing) override;
  bool complete(const KeyframeDepthRequest& request, Prediction prediction, cv::Mat& depth_m,
                cv::Mat& depth_var_m2) override;
  std::string name() const override { return "sensor"; }
  // sigma_z(z) of a Kinect-like sensor (Nguyen et al. 2012): 0.0012 + 0.0019 (z - 0.4)^2 metres.
  static float sigma(float z_m) { return 0.0012f + 0.0019f * (z_m - 0.4f) * (z_m - 0.4f); }
};

// Frame-wise refinement of the active key-frame's depth (paper Sec. 3.4, eq. 10-11), for monocular mode.
struct RefinementSettings {
  bool enabled = false;
  int stride = 1;              // stereo on every stride-th key-frame pixel in x and y (1 = dense, the paper)
  int rebuild_every = 3;       // refresh the tracker's reference points after this many refined frames
};

// What the odometry does when the constant-velocity guess fails, in order (issue 15): other motion
// hypotheses against the active key-frame; the recent key-frames; relocalisation among all key-frames;
// and, lost for longer than reinit_after_s, a new key-frame at the best pose estimate. No state is final.
struct RecoverySettings {
  // DSO's hypotheses (Engel et al., PAMI 2018): the velocity at half, once and twice its length, zero
  // motion, and small rotations about each camera axis on top of the velocity guess; each pre-aligned
  // in rotation alone, then in 6 DoF, at the coarsest pyramid level, and the best two tracked in full.
  bool motion_hypotheses = true;
  double hypothesis_rotation_deg = 3.0;
  int hypotheses_tracked = 2;
  // A frame none of whose pixels differs from the previous frame's by more than this share of the image
  // noise (TrackerSettings::image_noise_sigma) is the same capture again: its residual is not taken as a
  // sample of the typical one. Any motion moves an edge by more than the noise somewhere (a mean difference
  // would not see it in a texture-poor view), and two real captures of a still scene differ by more than
  // their noise at some of their many pixels.
  double duplicate_max_difference = 1.0;
  // Relocalisation: each key-frame's ORB features at the processing resolution, with their depth, in a
  // database of every key-frame; a lost frame is matched against all of them (loop/loop_detector.h: the
  // essential matrix's inliers, the translation's length from the key-frame's depth), then aligned
  // directly from that pose, and believed only when the two agree (translation relative to the key-frame's
  // mean depth, rotation).
  bool relocalisation = true;
  loop::LoopDetectorSettings features{.features = 500, .search_features = 200};
  double relocalise_max_translation = 0.15;
  double relocalise_max_rotation_deg = 5.0;
  // Lost for this long (or this many frames, whichever comes first: timestamps may not advance): a new
  // key-frame from the current frame at the best pose estimate, its depth the network's at the map's last
  // scale; the pose graph ties it to the rest with a loose edge until a loop or relocalisation measures it.
  double reinit_after_s = 0.5;
  int reinit_after_frames = 15;
};

struct OdometrySettings {
  int width = 320, height = 240;   // processing resolution (the paper's)
  int pyramid_levels = 4;
  tracking::SelectionSettings selection;
  tracking::TrackerSettings tracker;
  tracking::KeyframePolicy keyframes;
  int recovery_keyframes = 5;      // older key-frames kept at full resolution for re-tracking after a failure
  // A tracked pose (and a recovery) is believed only if the camera moved at most this far from its last
  // tracked pose, per frame since then: translation relative to the key-frame's mean depth, and rotation.
  // A hand-held camera at 30 Hz moves a few centimetres per frame (7-Scenes: 0.005 mean depths, 0.015 at
  // stride 3); a recovery 2.5 mean depths away in one frame, or a frame that converged 0.9 mean depths from
  // the last after a bad recovery (reversed 7-Scenes), sent the rest of the run off by metres.
  double max_translation_per_frame = 0.1;
  double max_rotation_deg_per_frame = 10.0;
  RecoverySettings recovery;
  RefinementSettings refinement;
  // Run a slow depth source (a network) in the background while frames are tracked against the active
  // key-frame (the paper's threads); the new key-frame becomes active once its depth is there. Results then
  // depend on timing; false (sequential) is deterministic.
  bool async_keyframes = false;
  // A pending key-frame is waited for once this many frames were tracked past it (about a third of a
  // second of video): a dataset read faster than real time would otherwise outrun the old key-frame.
  int max_pending_frames = 4;
  // ... or once the camera is this share of the key-frame spacing (translation, rotation) past it (0: off).
  double max_pending_spacing = 0.5;
  // Each frame's own depth image (an RGB-D sensor's) in its pyramid, for the tracker's depth residual
  // (TrackerSettings::depth_residual). Off where frame depth is not a measurement (the simulated network's
  // input, a dataset's depth read only for the evaluation).
  bool track_frame_depth = false;
};

struct OdometryStats {
  int frames = 0, keyframes = 0, lost_frames = 0, recoveries = 0;
  int duplicate_frames = 0;        // the previous image again
  int hypothesis_recoveries = 0;   // tracked from another motion hypothesis than the velocity's
  int occluded_frames = 0;         // tracked with some of the key-frame's points left out as occluded
  int relocalisations = 0, reinitialisations = 0;
  int keyframe_reuses = 0;         // a key-frame was due, and an existing one near the pose became active again
  int keyframe_depth_failures = 0;
  int refined_frames = 0;          // frames whose stereo was fused into the key-frame
  long refined_pixels = 0;
};

class Odometry {
 public:
  Odometry(const camera::PinholeCamera& input_camera, OdometrySettings settings, KeyframeDepthSource& depth_source,
           publish::OutputSink& sink);
  ~Odometry();
  Odometry(const Odometry&) = delete;
  Odometry& operator=(const Odometry&) = delete;

  // Processes one frame and reports it to the sink. Bad frames (another size, all black) are reported as
  // not tracked; the state is not touched by them.
  publish::FrameReport process(const data::Frame& frame);
  // Completes a key-frame whose depth is still being predicted, and reports the active key-frame's final
  // state (its refined depth); call once the input has ended.
  void finish();

  // Where the first frame is placed in the world (default: the identity). Evaluation on datasets may anchor
  // it at the first ground-truth pose, so that ATE without alignment measures drift alone.
  void setInitialPose(const geometry::SE3& T_w_c0) { T_w_initial_ = T_w_c0; }

  // Before the first frame: the key-frames of a saved map (map_file.h; at the processing camera, depth in
  // world units). The run then starts by relocalising in them instead of starting a map of its own; lost
  // until it does, and after RecoverySettings' re-initialisation time it maps on (a loose edge to the map).
  // Throws cnnslam::Error for maps of another size.
  void loadMap(const std::vector<MapKeyframe>& keyframes);

  const OdometryStats& stats() const { return stats_; }
  const camera::PinholeCamera& processingCamera() const { return undistorter_.output(); }
  const camera::Undistorter& undistorter() const { return undistorter_; }

 private:
  struct Keyframe {
    int id = 0;
    int parent_id = -1;
    publish::ParentLink link = publish::ParentLink::Tracked;
    int frame_index = 0;
    geometry::SE3 T_w_kf;
    cv::Mat depth_m, depth_var_m2;  // processing resolution; a retired key-frame's variance is in depth_sigma_f16
    // depth_m and depth_var_m2 are the buffers of the last final report, which the sinks keep: copied before
    // they are refined again, shared (not copied) until then.
    bool maps_shared = false;
    cv::Mat depth_sigma_f16;  // retired: the depth's sigma in half floats (a quarter of the variance's bytes)
    std::unique_ptr<image::Pyramid> pyramid;
    tracking::ReferenceFrame reference;
    tracking::OcclusionMask occlusion;  // its points that stayed outliers (TrackerSettings::occlusion_frames)
    int refinements_since_rebuild = 0;
    double timestamp_s = 0;
    cv::Mat image_bgr;  // processing resolution, colour (for the outputs)
    cv::Mat gray8_detail;  // input resolution, undistorted (for features)
    cv::Mat network_depth_m;
  };
  struct PendingKeyframe {
    data::Frame raw;
    cv::Mat image_proc;
    geometry::SE3 T_w_c;
    std::unique_ptr<image::Pyramid> pyramid;
    std::future<KeyframeDepthSource::Prediction> prediction;
    int frames_since = 0;
  };
  // Makes a key-frame of the current frame (its pyramid is current_); with async_keyframes and
  // `background` it may only start one (pending_) and return false. `depth_reference`: the key-frame whose
  // depth the new one is brought to (eq. 6-9; nullptr: none in view).
  struct NewKeyframe {
    const Keyframe* depth_reference = nullptr;
    int parent_id = -1;
    publish::ParentLink link = publish::ParentLink::Tracked;
    bool background = true;  // may be completed later (async_keyframes)
  };
  bool makeKeyframe(const data::Frame& frame, const cv::Mat& image_proc, const geometry::SE3& T_w_c,
                    const NewKeyframe& how);
  bool completeKeyframe(const data::Frame& frame, const cv::Mat& image_proc, const geometry::SE3& T_w_c,
                        std::unique_ptr<image::Pyramid> pyramid, KeyframeDepthSource::Prediction prediction,
                        const NewKeyframe& how);
  // Clears r.ok where the pose is further from the last tracked one than the camera can have moved
  // (frame_index >= 0: says so in the debug log).
  void believe(const Keyframe& kf, tracking::TrackingResult& r, int frame_index) const;
  // The active key-frame from the motion hypotheses (RecoverySettings); the best failed result if none holds.
  tracking::TrackingResult trackHypotheses(const Keyframe& kf);
  // The first frames in a loaded map: relocalised, lost, or (after the re-initialisation time) a new start.
  [[gnu::noinline]] void startInMap(const data::Frame& frame, const geometry::SE3& T_w_pred, publish::FrameReport& report);
  // Looks the frame up among all key-frames; on success a key-frame is started at the found pose.
  bool relocalise(const data::Frame& frame, publish::FrameReport& report);
  // A key-frame leaves the recent ones: only what tracking and relocalisation need of it stays.
  static void retire(Keyframe& kf);
  // Where a key-frame is due: an existing key-frame near T_w_c that the frame tracks against as well as the
  // policy asks of any becomes the active one again (KeyframePolicy::reuse_within); true when one did.
  bool reuseKeyframe(const geometry::SE3& T_w_c, double typical_rms, int frame_index, publish::FrameReport& report);
  // The active key-frame makes way for `next`: reported with its final depth (where it has changed) and
  // kept among the recent ones; the oldest of those retires.
  void demoteActive();
  // Makes the pending key-frame active if its depth is ready (or waits for it); true when one was made.
  bool completePending(bool wait);
  void refineKeyframe(const geometry::SE3& T_cur_kf);
  void reportKeyframe(Keyframe& kf, bool final);
  // The final report of a key-frame that stops being active (or of the active one at the end), where its
  // depth can have changed since its last one.
  void reportLeft(Keyframe& kf);
  // The key-frame's depth variance (from its half-float sigma where it was retired).
  static cv::Mat depthVariance(const Keyframe& kf);

  OdometrySettings settings_;
  camera::Undistorter undistorter_;
  camera::Undistorter detail_undistorter_;  // to the processing camera's view at the input's resolution
  KeyframeDepthSource& depth_source_;
  publish::OutputSink& sink_;
  tracking::DirectTracker tracker_;

  std::unique_ptr<image::Pyramid> current_;  // reused each frame; swapped into a key-frame when one is made
  cv::Mat gray_, image_proc_, depth_proc_;  // reused each frame
  cv::Mat stereo_depth_, stereo_var_;
  std::shared_ptr<Keyframe> active_;
  std::unique_ptr<PendingKeyframe> pending_;
  std::deque<std::shared_ptr<Keyframe>> recent_;  // for recovery, at full resolution
  std::map<int, std::shared_ptr<Keyframe>> keyframes_;  // every key-frame, for relocalisation
  loop::LoopDetector relocaliser_;
  cv::Mat previous_image_;                         // the last frame's processing image (repeated frames)
  cv::Mat no_depth_;                               // a 1x1 zero depth for features of a frame
  geometry::SE3 T_w_best_lost_;                    // best pose estimate while lost (for re-initialisation)
  double last_tracked_timestamp_s_ = 0;
  geometry::SE3 T_w_initial_;
  geometry::SE3 T_w_last_, T_last_prev_;          // last pose and the last inter-frame motion (velocity)
  float a_last_ = 0, b_last_ = 0;
  float typical_rms_ = 0;                         // running mean of the residual rms of good frames
  bool have_last_ = false;
  int frames_since_tracked_ = 0;                  // frames not tracked since the last tracked one
  int next_keyframe_id_ = 0;
  int map_newest_id_ = -1;  // the newest key-frame of a loaded map (-1: none loaded)
  OdometryStats stats_;
};

}  // namespace cnnslam::system
