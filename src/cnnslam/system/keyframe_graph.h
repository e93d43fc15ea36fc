#pragma once
// The key-frame side of cnnslam (paper end of Sec. 3.3, with loop closure as LSD-SLAM and ORB-SLAM have it):
// every key-frame, once final, becomes a node of a Sim(3) pose graph (optimize/pose_graph.h) with
//  - an edge to the key-frame it was tracked from: the odometry's relative pose, its scale measured by
//    comparing the two key-frames' depth maps, its rotation from the two key-frames' features where they
//    give one; and rotation-only edges from features to the two key-frames before that;
//  - edges to older key-frames with a similar view (a small relative pose in the graph), each measured by
//    direct alignment of the two key-frames both ways, kept only when the two directions agree;
//  - loop edges to older key-frames found by appearance (loop/loop_detector.h), verified the same way;
//  - edges to the other key-frames of a window of the newest ones, from a bundle adjustment of their
//    features (optimize/bundle_adjustment.h), whose points also give each key-frame's depth at them
//    (bundleDepthSamples(), for depth/depth_correction.h);
// and the graph is optimised after each key-frame that brought a view or loop edge.
// The odometry is not disturbed: each frame keeps its pose relative to the key-frame it was tracked against
// and is re-placed with it (trajectory()). The key-frame work runs on a thread of its own, fed through a
// bounded queue in the order the key-frames come, so its results do not depend on timing.
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/data/trajectory.h"
#include "cnnslam/depth/depth_correction.h"
#include "cnnslam/geometry/sim3.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/loop/loop_detector.h"
#include "cnnslam/loop/refine_matches.h"
#include "cnnslam/optimize/bundle_adjustment.h"
#include "cnnslam/optimize/depth_alignment.h"
#include "cnnslam/optimize/pose_graph.h"
#include "cnnslam/publish/output_sink.h"
#include "cnnslam/system/map_file.h"
#include "cnnslam/tracking/direct_tracker.h"
#include "cnnslam/tracking/reference_frame.h"
#include "cnnslam/util/worker.h"

namespace cnnslam::system {

struct KeyframeGraphSettings {
  bool optimise_scale = true;          // Sim(3) (relative depth); false for metric depth: SE(3)
  int view_candidates = 2;             // older key-frames with a similar view aligned against a new one
  double view_max_distance = 0.5;      // relative translation over the older key-frame's mean depth
  double view_max_angle_deg = 20.0;
  bool loop_closure = true;
  int loop_min_separation = 6;         // key-frames between a loop's ends (nearer ones are view candidates)
  // Edge standard deviations: translation relative to the mean depth, rotation (rad), log scale. Measured on
  // 7-Scenes with PyDNet: the odometry drifts by about a degree of rotation per key-frame (30 degrees over
  // frames 250-400) and its scale by a factor of 2 over 20 key-frames; a loop's rotation from the essential
  // matrix is 1.5-5 degrees off.
  double tracking_sigma_translation = 0.03, tracking_sigma_rotation = 0.02, tracking_sigma_log_scale = 0.03;
  double view_sigma_translation = 0.02, view_sigma_rotation = 0.01, view_sigma_log_scale = 0.03;
  double loop_sigma_translation = 0.1, loop_sigma_rotation = 0.1, loop_sigma_log_scale = 0.05;
  // Tracking, view and bundle edges weighted by what their measurement says of itself: the direct
  // alignment's Gauss-Newton information, the bundle adjustment's covariance (each scaled by its residuals'
  // measured variance, correlations between rotation and translation included). The sigmas above are then
  // used only for the scale and where a measurement gives no information (loops, re-initialisations).
  bool measured_information = false;
  // Edge sigmas from each key-frame's depth error as measured, not as a constant assumes: the spread
  // (1.4826 MAD) of log(new key-frame's network depth / the parent's depth seen from it), two predictions of
  // one surface that disagree by both their errors. A direct alignment against a depth off by a relative
  // delta over a baseline b (relative to the mean depth) is off by about delta * b in translation (relative)
  // and rotation (rad): tracking and view edges get that (a view edge at least half the disagreement of its
  // two directions), never below half a pixel over the focal length; each bundle point's depth prior gets
  // its host key-frame's delta. Without a network depth (RGB-D) the constants stay. Off: the renders come
  // within 1.3 mm of their odometry on seeds 1-4 (0.0098 -> 0.0082 m mean), but the real variants lose
  // (0.0640 -> 0.0696 m default, 0.0552 -> 0.0634 m --sequential): on real images the tracking edges'
  // delta * b is too sure, for a reason the renders do not reproduce (docs/robustness.md, twelfth session).
  bool measured_depth_error = false;
  // The edge to a re-initialised key-frame's parent (its pose was a guess): translation, rotation (rad)
  // and log scale all this loose, unless the two key-frames' features give the rotation.
  double reinit_sigma = 1.0;
  // A view alignment is kept when its two directions agree this well (translation relative to the mean depth).
  double view_max_reciprocal_translation = 0.03, view_max_reciprocal_rotation_deg = 1.5;
  double max_log_scale_inconsistency = 0.1;  // the depth ratio one way against the other way (views and loops)
  // A loop whose rotation is further than this from the graph's current estimate is not believed: drift is
  // large, but not that large.
  double loop_max_rotation_from_graph_deg = 30.0;
  // Key-frame to key-frame alignment sees larger view changes than frame tracking, so higher residuals and
  // less overlap are normal: its own quality thresholds (the reciprocal check is what rejects).
  float align_min_usable_share = 0.2f;
  float align_max_residual_rms = 45.0f;
  int align_finest_level = 0;  // pyramid level the key-frame alignments stop at (0: full resolution)
  // Rotations from the key-frames' ORB features (input resolution; the essential matrix, as for loops):
  // the tracking edge's rotation, and rotation-only edges to the feature_rotation_neighbours key-frames
  // before the parent, where the features give one with feature_min_inliers inliers within
  // feature_max_deviation_deg of what the graph has. On 7-Scenes with PyDNet, chained from key-frame to
  // key-frame over frames 200-400, the odometry's rotation drifts 36 degrees, the essential matrices' 4
  // (the RGB-D odometry's 5): direct tracking on CNN depth bends the rotation, two views' features do not.
  bool feature_rotations = true;
  int feature_rotation_neighbours = 2;
  int feature_min_inliers = 100;
  double feature_max_deviation_deg = 5.0;
  double feature_sigma_rotation = 0.005;
  double rotation_edge_sigma_loose = 1.0;  // translation (relative to the mean depth) and log scale
  // Bundle adjustment (optimize/bundle_adjustment.h) over the newest bundle_window key-frames, by their
  // features' essential-matrix inliers, each point's depth held to the network's: edges from the new
  // key-frame to the others in the window it has matches with. Direct tracking on CNN depth gets the
  // direction of travel between key-frames 14 degrees wrong (median, 7-Scenes) and its length 0.3-3 times;
  // points seen from several key-frames fix both. 0 or 1: off.
  int bundle_window = 5;
  double bundle_max_rotation_from_pair_deg = 3.0;  // an edge's rotation against the pair's essential matrix
  int bundle_fixed = 1;                // oldest key-frames of the window held where the graph has them
  // The older key-frames of the new one's loop edges join its window (placed by the loop's measurement):
  // the points they share with it give a second loop edge, from features rather than direct alignment,
  // at the loop edges' sigmas.
  bool bundle_loops = true;
  int bundle_min_inliers = 60;         // observations left after the outlier pass for the result to count
  int bundle_min_scale_samples = 20;   // points with a network depth in a key-frame to measure its scale
  // The scale is left to the tracking edges' depth ratios (a loose log-scale sigma): the bundle's scale of
  // a key-frame (a median over its points) wanders, 3% in five key-frames on the renders; on 7-Scenes ATE
  // Sim(3) over five key-frame spacings is 0.109 m with a log-scale sigma of 0.03, 0.085 m with 1.
  double bundle_sigma_translation = 0.01, bundle_sigma_rotation = 0.005, bundle_sigma_log_scale = 1.0;
  // The two sigmas above hold for features on images of this focal length (px; 7-Scenes' 640x480, where
  // they were set). A feature's position measures a direction to within sigma_px / f, and so does the pose a
  // window of them gives: on images of a shorter focal length f the sigmas are taken bundle_sigma_focal_px / f
  // times (the 320x240 renders, f = 262.5: 2.2 times looser). Never tighter than set: what they hold besides
  // the features' resolution (depth bias, calibration) does not shrink with f, and no finer camera has been
  // measured. The features' rotation edges (feature_sigma_rotation) would follow the same rule, but on the
  // renders they do not fire, so nothing measures it. 0: as they are, whatever the images.
  double bundle_sigma_focal_px = 585.0;
  bool bundleSigmaFocalValid() const {  // 0 (off), or a finite focal length of at least 1 px
    return bundle_sigma_focal_px == 0 || (bundle_sigma_focal_px >= 1 && std::isfinite(bundle_sigma_focal_px));
  }
  // A window's edges to the new key-frame all come from one solution: taken as independent, n of them weigh
  // it n times. So each gets sqrt(n) times the sigmas above, and the window counts once (the measured
  // information of graph.measured_information is left as it is). Whole table,
  // mean / worst ATE: real 0.0658 / 0.0845 -> 0.0640 / 0.0790 m (default mode), 0.0579 / 0.0927 -> 0.0552 /
  // 0.0894 m (--sequential), renders 0.0106 -> 0.0098 m (docs/robustness.md, eleventh session).
  bool bundle_share_information = true;
  // Each observation of a bundle point refined to sub-pixel from the host key-frame's image at the point
  // (loop/refine_matches.h): on the renders the bundle's edges came from ORB corners half a pixel off.
  bool bundle_refine_matches = true;
  loop::MatchRefinement bundle_refinement;
  optimize::BundleSettings bundle;
  // Geometric edges (the sensor's depth: set by the system in RGB-D mode): each new key-frame's depth
  // aligned by point-to-plane ICP (optimize/depth_alignment.h) to each of the geometric_window key-frames
  // before it that it overlaps, from where the graph has them; an edge with the alignment's information. A
  // colour tracker turns a narrow camera's sideways move and its turn into each other, and the depth tells
  // them apart (docs/robustness.md, fourteenth session on issue 15). Spacing and distances relative to the
  // older key-frame's mean depth.
  // Only within one piece of the map, and never for a re-initialised key-frame: there the graph's relative
  // pose is a guess, and ICP from a guess can lock onto the wrong part of a room of planes. The window's
  // size: 1 (the previous key-frame) gives the RGB-D model 88% of points within 5 cm of the surface at the
  // same ATE; 3 gives 90%, but the RGB-D table's trajectories lose more.
  bool geometric_edges = false;
  int geometric_window = 1;
  double geometric_voxel = 0.015;        // the clouds' point spacing
  double geometric_max_distance = 0.02;  // correspondences within this
  double geometric_min_fitness = 0.3;    // share of the new key-frame's points with a correspondence
  int queue_capacity = 8;              // key-frames waiting for the worker before the frame thread waits
  optimize::PoseGraphSettings graph;
  loop::LoopDetectorSettings loop;
};

struct KeyframeGraphStats {
  int keyframes = 0;
  int tracking_edges = 0, view_edges = 0, loop_edges = 0;
  int reuse_edges = 0;                         // between a key-frame and an older one made active again
  int feature_rotations = 0;                   // tracking edges whose rotation is the features'
  int rotation_edges = 0;                      // rotation-only edges from features
  int bundle_adjustments = 0, bundle_edges = 0;  // windows solved and usable, edges from them
  int bundle_edges_rejected = 0;               // their rotation disagreed with the pair's essential matrix
  int bundle_loop_edges = 0;                   // bundle edges from a loop key-frame in the window
  double bundle_s = 0;                         // worker time in the bundle adjustments (Ceres and set-up)
  int geometric_edges = 0, geometric_attempts = 0;  // depth alignments kept, tried
  double geometric_s = 0;                      // worker time in them (clouds and ICP)
  int view_attempts = 0, loop_candidates = 0;  // alignments tried
  int rejected_alignments = 0;                 // directions disagreed or tracking failed
  int rejected_edges = 0;                      // taken out by the optimiser as inconsistent
  int optimisations = 0;
  std::vector<double> depth_errors;            // measured_depth_error: each key-frame's, as measured
  double work_s = 0, optimise_s = 0;           // worker time in all, and in Ceres
  std::vector<std::pair<int, int>> loops;      // (older, newer) key-frame ids of the loop edges
};

class KeyframeGraph : public publish::OutputSink {
 public:
  // `camera` is the processing camera; tracker and selection settings as the odometry's. Throws
  // cnnslam::Error for settings it cannot work with.
  KeyframeGraph(const camera::PinholeCamera& camera, int pyramid_levels, tracking::TrackerSettings tracker,
                tracking::SelectionSettings selection, KeyframeGraphSettings settings = {});
  ~KeyframeGraph() override;
  KeyframeGraph(const KeyframeGraph&) = delete;
  KeyframeGraph& operator=(const KeyframeGraph&) = delete;

  // Before the first key-frame: a saved map's key-frames (map_file.h), fixed nodes of the graph (in the
  // map's frame; depth in world units) that relocalised key-frames link to, and candidates for loops.
  void loadMap(const std::vector<MapKeyframe>& keyframes);
  // Called from the frame thread.
  void onFrame(const publish::FrameReport& r) override;
  void onKeyframe(const publish::KeyframeReport& r) override;
  // Waits for the queued key-frames (call after the odometry's finish()). Rethrows what the worker failed on.
  void finish();

  // After finish(): the optimised key-frame poses, every frame re-placed with its key-frame (a frame that was
  // not tracked, between two that were: interpolated between them by time), the key-frames as a trajectory
  // (the rigid part; the scale of a key-frame goes with its depth).
  std::map<int, geometry::Sim3> keyframePoses() const;
  data::Trajectory trajectory() const;
  data::Trajectory keyframeTrajectory() const;
  // After finish(): per key-frame, its depth where the bundle adjustment placed points it sees (in its own
  // depth units, the median ratio to its depth map divided out), beside its depth map's there (on_refined)
  // and beside the network's (on_network; empty where the report had no network depth).
  struct DepthSamples {
    std::vector<depth::DepthSample> on_refined, on_network;
  };
  std::map<int, DepthSamples> bundleDepthSamples() const;
  // After finish(): whether a depth correction of key-frame `id`'s refined depth (depth/depth_correction.h)
  // makes it agree better with its neighbours' images than as it is. The key-frame, with either depth, is
  // aligned into the key-frames before and after it (from their optimised relative poses); the correction is
  // kept where the mean photometric residual of those alignments is not larger. The bundle's points judge a
  // fit by points of the same solution, whose pose errors bend all of them alike; the images do not share
  // them. A correction on the network's depth is not judged by the images (true).
  bool correctionAgreesWithImages(int id, const depth::ChosenCorrection& correction);
  KeyframeGraphStats stats() const;
  // Any thread, while the run goes: the key-frame poses after the latest optimisation, when there was one
  // since `report.optimisation` (then `report` is replaced and true returned).
  bool latestPoses(publish::KeyframePosesReport& report) const;

 private:
  struct Node {
    int id = 0, parent_id = -1;
    double timestamp_s = 0;
    geometry::SE3 T_w_kf_odometry;
    cv::Mat depth_m, gray8;
    // The image the features were found on (gray8 or the input resolution's), for refining bundle matches;
    // dropped with the pyramid for all but the newest key-frames.
    cv::Mat gray8_features;
    cv::Mat network_depth_m;  // the network's own, at the map's scale (empty without a network)
    double depth_error = 0;   // measured relative depth error (measured_depth_error; 0: not measured)
    // Built from gray8 when an alignment needs it (pyramidOf) and dropped again for all but the newest
    // key-frames: 21 bytes a pixel, the largest part of a node, and rebuilt exactly (about a millisecond).
    mutable std::unique_ptr<image::Pyramid> pyramid;
    tracking::ReferenceFrame reference;
    // Feature -> (its depth map's depth, the bundle adjustment's in the same units); the latest window's.
    std::map<int, std::pair<float, float>> bundle_depths;
    // Its depth as points with normals, for the geometric edges; dropped once it leaves their window.
    optimize::DepthCloud cloud;
  };
  // Geometric edges from k to the key-frames before it (geometric_edges); the number added.
  int geometricEdges(Node& k);
  struct FrameRecord {
    double timestamp_s = 0;
    int keyframe_id = -1;
    bool tracked = false;
    geometry::SE3 T_kf_c, T_w_c_odometry;
  };
  void work(publish::KeyframeReport& r);  // the worker's job: process() timed, its failure named by the key-frame
  void process(const publish::KeyframeReport& r);
  // Checks a node's image and depth against the processing camera, builds its pyramid and tracking
  // reference, and extracts its features (on `gray8_detail` where given, else its image). Throws
  // cnnslam::Error for sizes it cannot use.
  loop::LoopDetector::Features buildNode(Node& node, const cv::Mat& depth_var_m2, const cv::Mat& gray8_detail);
  // The node's pyramid, built again from its image if it was dropped.
  const image::Pyramid& pyramidOf(const Node& node) const;
  // Drops the pyramids of all but the kKeptPyramids newest nodes (memory stays bounded by them).
  void dropOldPyramids();
  static constexpr int kKeptPyramids = 8;
  // (b's depth there, a's point's depth seen from b) for a's reference points that land on b's depth map.
  std::vector<std::pair<float, float>> depthsSeenIn(const Node& a, const cv::Mat& depth_b,
                                                    const geometry::SE3& T_b_a) const;
  // Median of (b's depth) / (a's point depth seen from b) over a's reference points: b's depth units per a's.
  double depthRatio(const Node& a, const Node& b, const geometry::SE3& T_b_a) const;
  // 1.4826 MAD of log(depth_b / a's point depth seen from b) over a's reference points (0: too few seen).
  double depthDisagreement(const Node& a, const cv::Mat& depth_b, const geometry::SE3& T_b_a) const;
  // measured_depth_error's sigma of a direct alignment against `ref` over the relative pose T_ref_cur (0:
  // ref's depth error is not measured).
  double alignmentSigma(const Node& ref, const geometry::SE3& T_ref_cur) const;
  // Direct alignment of `cur` against `ref` from T_cur_ref_init (ref's units); T_cur_ref when it converged.
  std::optional<tracking::TrackingResult> trackKeyframe(const Node& ref, const Node& cur,
                                                       const geometry::SE3& T_cur_ref_init);
  // S_a_b from the pose T_b_a (a's units) and the depth ratios both ways (b's units per a's, a's per b's),
  // when the two ratios agree.
  std::optional<geometry::Sim3> similarity(const geometry::SE3& T_b_a, double rho_ab, double rho_ba) const;
  // An edge's measurement: S_from_to and, where the measurement gives it, its rigid part's information.
  struct Measurement {
    geometry::Sim3 S;
    std::optional<Eigen::Matrix<double, 6, 6>> information;
    double reciprocal_translation = 0, reciprocal_rotation = 0;  // the two directions' disagreement (relative, rad)
  };
  // Direct alignment of b against a both ways from T_b_a_init (a's units); S_a_b when the directions agree,
  // with the forward alignment's information.
  std::optional<Measurement> align(const Node& a, const Node& b, const geometry::SE3& T_b_a_init);
  // A loop edge from the appearance match's pose T_b_a (a's units), its scale from the depth maps: S_a_b when
  // the two depth maps agree on the ratio both ways.
  std::optional<geometry::Sim3> loopMeasurement(const Node& a, const Node& b, const geometry::SE3& T_b_a) const;
  // k's rotation from j (R_j_k) by their features, when there is one near R_j_k_expected.
  std::optional<geometry::SO3> featureRotation(const Node& k, const Node& j,
                                               const std::optional<loop::FeatureMatches>& matches,
                                               const geometry::SO3& R_j_k_expected) const;
  // k's features matched with an older key-frame's (the essential matrix's inliers), computed once per pair.
  const std::optional<loop::FeatureMatches>& featureMatches(int j, const loop::LoopDetector::Features& features);
  // The bundle adjustment over the window ending at the new key-frame k, with the older key-frames in
  // `loop_poses` (id -> its pose to start from); adds its edges, returns how many.
  int bundleEdges(const Node& k, const loop::LoopDetector::Features& features,
                  const std::map<int, geometry::Sim3>& loop_poses);
  // The edges of the key-frames reused since (FrameReport::reused_from_keyframe_id) whose nodes are both in
  // the graph; the others wait for their nodes. Returns how many were added.
  int addReuseEdges();
  // Adds the edge to the graph; a measured edge also joins its two nodes' pieces (segment_).
  void addEdge(const Node& from, const Node& to, const geometry::Sim3& S_from_to, double sigma_t, double sigma_r,
               double sigma_s, bool removable, const std::optional<Eigen::Matrix<double, 6, 6>>& information = {},
               bool measured = true);
  // The pieces of the map whose relative pose something measured: a re-initialisation starts one of its own
  // (its edge to the rest is a guess), a loaded map is one; a measured edge between two joins them.
  void joinSegments(int a, int b);

  camera::PinholeCamera camera_;
  std::optional<camera::PinholeCamera> feature_camera_;  // of the loop features (worker only; from the first key-frame)
  int levels_;
  tracking::DirectTracker tracker_;
  tracking::SelectionSettings selection_;
  KeyframeGraphSettings settings_;

  // Frame thread only.
  std::map<int, geometry::SE3> odometry_poses_;  // key-frame id -> pose when made
  std::vector<FrameRecord> frames_;

  // Worker only (read by the accessors after finish()).
  std::map<int, std::unique_ptr<Node>> nodes_;
  std::map<int, int> segment_;  // key-frame id -> its piece of the map (joinSegments)
  optimize::PoseGraph graph_;
  loop::LoopDetector loops_;
  // Inlier matches (newer's feature, older's feature) by (older id, newer id), for the bundle windows.
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> pair_inliers_;
  std::map<int, std::optional<loop::FeatureMatches>> matches_;  // the key-frame in process()'s, by older id

  mutable std::mutex mutex_;  // guards stats_, latest_poses_, reuse_edges_
  KeyframeGraphStats stats_;
  publish::KeyframePosesReport latest_poses_;  // after the latest optimisation (guarded by mutex_)
  struct ReuseEdge {
    int from = -1, to = -1;
    geometry::SE3 T_from_to;
  };
  std::vector<ReuseEdge> reuse_edges_;  // from the frame thread to the worker (guarded by mutex_)
  // The key-frames' queue and thread. Last: started once everything it uses exists, and stopped (after what
  // is queued) before any of it goes.
  std::optional<util::Worker<publish::KeyframeReport>> worker_;
};

}  // namespace cnnslam::system
