// Monocular key-frame depth as the paper's Fig. 3 measures it, on rendered sequences where the truth is
// exact: the simulated network's depth (raw), the key-frame's depth as made (eq. 6-9: fused with the
// propagated neighbour), and after the frame-wise stereo refinement (eq. 10-11).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <map>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "cnnslam/eval/ate.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/publish/recorder.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/system/cnn_depth_source.h"
#include "cnnslam/system/odometry.h"

using namespace cnnslam;

namespace {

// A rendered sequence at the processing resolution.
synth::SynthOptions rendered(synth::MotionKind motion, uint64_t seed, int frames, int supersample) {
  synth::SynthOptions o;
  o.seed = seed;
  o.num_frames = frames;
  o.width = 320;
  o.height = 240;
  o.supersample = supersample;
  o.motion = motion;
  return o;
}

// ATE without alignment (the odometry starts at the first ground-truth pose; the simulated network is metric).
double unalignedAte(const std::vector<data::Frame>& seq, const data::Trajectory& estimate) {
  data::Trajectory gt;
  for (const auto& f : seq) gt.push_back({f.timestamp_s, *f.T_w_c_gt});
  eval::AteOptions ao;
  ao.alignment = eval::Alignment::None;
  return eval::computeAte(gt, estimate, ao).error_m.rmse;
}

// Keeps the three stages of every key-frame.
struct Stages : publish::Recorder {
  struct Maps {
    int frame_index = 0;
    geometry::SE3 T_w_kf;
    cv::Mat network, made, final;
  };
  std::map<int, Maps> maps;
  void onKeyframe(const publish::KeyframeReport& r) override {
    publish::Recorder::onKeyframe(r);
    Maps& m = maps[r.id];
    m.frame_index = r.frame_index;
    if (r.final) {
      m.final = r.depth_m;
    } else {
      m.made = r.depth_m;
      m.network = r.network_depth_m;
      m.T_w_kf = r.T_w_kf;
    }
  }
};

struct Ladder {
  double network = 0, made = 0, final = 0;                 // share within 10%, mean over key-frames
  double network_edge = 0, made_edge = 0, final_edge = 0;  // mean abs-rel near depth edges
  double ate_m = 0;
  int keyframes = 0, lost = 0;
  long refined_pixels = 0;
};

double edgeAbsRel(const cv::Mat& est, const cv::Mat& gt, const cv::Mat& edges) {
  double sum = 0;
  long n = 0;
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x)
      if (edges.at<uchar>(y, x) && gt.at<float>(y, x) > 0 && est.at<float>(y, x) > 0) {
        sum += std::abs(est.at<float>(y, x) - gt.at<float>(y, x)) / gt.at<float>(y, x);
        ++n;
      }
  return n ? sum / n : 0;
}

Ladder runLadder(synth::MotionKind motion, uint64_t seed, bool refine, bool propagate = true, int frames = 120) {
  const synth::SynthOptions o = rendered(motion, seed, frames, 2);
  const auto seq = synth::renderFrames(o);
  cnn::SimulatedDepthSettings ns = cnn::SimulatedDepthSettings::realistic();
  ns.seed = seed;
  cnn::SimulatedDepthNetwork network(ns);
  system::CnnDepthSettings cs;
  cs.propagate = propagate;
  system::CnnDepthSource source(network, cs);
  system::OdometrySettings settings;
  settings.refinement.enabled = refine;
  Stages stages;
  system::Odometry odo(synth::synthCamera(o), settings, source, stages);
  odo.setInitialPose(*seq[0].T_w_c_gt);
  for (const auto& f : seq) odo.process(f);
  odo.finish();

  Ladder l;
  l.keyframes = odo.stats().keyframes;
  l.lost = odo.stats().lost_frames;
  l.refined_pixels = odo.stats().refined_pixels;
  l.ate_m = unalignedAte(seq, stages.trajectory);
  int n = 0;
  for (const auto& [id, m] : stages.maps) {
    if (m.network.empty() || m.final.empty()) continue;
    cv::Mat gt_depth;
    odo.undistorter().apply(seq[static_cast<size_t>(m.frame_index)].depth_m, gt_depth, cv::INTER_NEAREST);
    // Depth edges: where the exact depth jumps by more than 5% between neighbours, widened by the blur.
    cv::Mat log_d, gx, gy, mag, edges;
    cv::log(cv::max(gt_depth, 0.01f), log_d);
    cv::Sobel(log_d, gx, CV_32F, 1, 0, 1);
    cv::Sobel(log_d, gy, CV_32F, 0, 1, 1);
    cv::magnitude(gx, gy, mag);
    cv::dilate(mag > 0.05, edges, cv::Mat(), {-1, -1}, 4);
    l.network += eval::computeDepthMetrics(m.network, gt_depth).correctShare();
    l.made += eval::computeDepthMetrics(m.made, gt_depth).correctShare();
    l.final += eval::computeDepthMetrics(m.final, gt_depth).correctShare();
    l.network_edge += edgeAbsRel(m.network, gt_depth, edges);
    l.made_edge += edgeAbsRel(m.made, gt_depth, edges);
    l.final_edge += edgeAbsRel(m.final, gt_depth, edges);
    ++n;
  }
  if (n) {
    for (double* v : {&l.network, &l.made, &l.final, &l.network_edge, &l.made_edge, &l.final_edge}) *v /= n;
  }
  std::printf("seed %llu refine %d: kf %d lost %d ate %.4f | within 10%%: network %.1f made %.1f final %.1f | "
              "edge abs-rel %.3f %.3f %.3f\n",
              static_cast<unsigned long long>(seed), refine, l.keyframes, l.lost, l.ate_m, 100 * l.network,
              100 * l.made, 100 * l.final, l.network_edge, l.made_edge, l.final_edge);
  return l;
}

}  // namespace

// Each step must add correct depth (eq. 6-9 over the raw network, eq. 10-11 over that) and the refinement must
// sharpen the borders the network blurs. Measured (seed 3 / 8): within 10% 82.9 / 81.8% raw, 89.6 / 85.2%
// made, 90.8 / 88.8% refined; edge abs-rel 0.070 / 0.127 raw, 0.069 / 0.086 refined.
TEST(Monocular, Fig3LadderOnARenderedHandheldSequence) {
  for (uint64_t seed : {3, 8}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Ladder l = runLadder(synth::MotionKind::Handheld, seed, true);
    EXPECT_EQ(l.lost, 0);
    EXPECT_GE(l.keyframes, 2);
    EXPECT_GT(l.refined_pixels, 0);
    EXPECT_GT(l.made, l.network + 0.02) << "propagation and fusion (eq. 6-9) must add correct depth";
    EXPECT_GT(l.final, l.made + 0.005) << "refinement (eq. 10-11) must add correct depth";
    EXPECT_LT(l.final_edge, l.network_edge) << "refinement must reduce the error near depth edges";
    EXPECT_LT(l.ate_m, 0.05) << "metric monocular tracking on a 4 m-wide room";
  }
}

// The robustness argument of the paper: under pure rotation there is no stereo, so the key-frames keep their
// network depth and the tracking goes on.
TEST(Monocular, PureRotationKeepsTheNetworkDepthAndTracks) {
  const Ladder l = runLadder(synth::MotionKind::Rotation, 5, true, true, 90);
  EXPECT_EQ(l.lost, 0);
  EXPECT_EQ(l.refined_pixels, 0) << "no baseline, no stereo";
  EXPECT_NEAR(l.final, l.made, 1e-9);
}

namespace {
// The simulated network made slow (as a real one is), so the odometry runs it in the background.
class SlowSource : public system::KeyframeDepthSource {
 public:
  explicit SlowSource(system::CnnDepthSource& inner, int sleep_ms = 30) : inner_(inner), sleep_ms_(sleep_ms) {}
  Prediction predict(const data::Frame& raw, const camera::Undistorter& u) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(sleep_ms_));
    ++predictions;
    return inner_.predict(raw, u);
  }
  bool complete(const system::KeyframeDepthRequest& r, Prediction p, cv::Mat& d, cv::Mat& v) override {
    return inner_.complete(r, std::move(p), d, v);
  }
  bool slow() const override { return true; }
  std::string name() const override { return "slow simulated"; }
  cv::Mat networkDepth() const override { return inner_.networkDepth(); }
  std::atomic<int> predictions{0};

 private:
  system::CnnDepthSource& inner_;
  int sleep_ms_;
};
}  // namespace

// The paper's threads: key-frame depth predicted in the background while frames are tracked against the
// previous key-frame. Every key-frame started is completed and reported, and the tracking stays metric.
TEST(Monocular, KeyframeDepthInTheBackground) {
  const synth::SynthOptions o = rendered(synth::MotionKind::Handheld, 3, 90, 1);
  const auto seq = synth::renderFrames(o);
  cnn::SimulatedDepthNetwork network(cnn::SimulatedDepthSettings::realistic());
  system::CnnDepthSource inner(network);
  SlowSource slow(inner);
  system::OdometrySettings settings;
  settings.refinement.enabled = true;
  settings.async_keyframes = true;
  Stages stages;
  system::OdometryStats stats;
  {
    system::Odometry odo(synth::synthCamera(o), settings, slow, stages);
    odo.setInitialPose(*seq[0].T_w_c_gt);
    for (const auto& f : seq) odo.process(f);
    odo.finish();
    stats = odo.stats();
  }
  EXPECT_EQ(stats.lost_frames, 0);
  EXPECT_GE(stats.keyframes, 2);
  EXPECT_EQ(stats.keyframes + stats.keyframe_depth_failures, slow.predictions.load())
      << "every prediction started becomes a key-frame (or a counted failure)";
  for (const auto& [id, m] : stages.maps) EXPECT_FALSE(m.final.empty()) << "key-frame " << id << " never finished";
  EXPECT_LT(unalignedAte(seq, stages.trajectory), 0.05);
}

// A camera fast for the network: a key-frame pending in the background is waited for once the camera is
// half a key-frame spacing past it (keyframes.max_pending_spacing), however many frames that is, so that it
// becomes active near where it was made and the old key-frame is not tracked against from two spacings away.
TEST(Monocular, APendingKeyframeBecomesActiveWithinHalfASpacingOfWhereItWasMade) {
  synth::SynthOptions o = rendered(synth::MotionKind::Handheld, 3, 60, 1);
  o.motion_options.speed_mps = 0.75;  // 3x the hand-held speed
  const auto seq = synth::renderFrames(o);
  cnn::SimulatedDepthNetwork network(cnn::SimulatedDepthSettings::realistic());
  system::CnnDepthSource inner(network);
  SlowSource slow(inner, 150);  // a network far slower than a frame
  system::OdometrySettings settings;
  settings.async_keyframes = true;
  settings.max_pending_frames = 1000;  // the spacing alone (without it, none becomes active before the end)
  Stages stages;
  {
    system::Odometry odo(synth::synthCamera(o), settings, slow, stages);
    odo.setInitialPose(*seq[0].T_w_c_gt);
    for (const auto& f : seq) odo.process(f);
    odo.finish();
  }
  const auto share = [&](const geometry::SE3& T, double depth) {  // of the key-frame spacing
    const auto [t, r] = settings.keyframes.spacings(T, depth);
    return std::max(t, r);
  };
  int checked = 0;
  for (const auto& [id, made] : stages.maps) {
    if (made.frame_index == 0) continue;  // the first: active at once
    const double mean_depth = cv::mean(made.made, made.made > 0)[0];
    for (std::size_t i = static_cast<std::size_t>(made.frame_index) + 1; i < stages.frames.size(); ++i) {
      const publish::FrameReport& f = stages.frames[i];
      if (f.keyframe_id != id || !f.tracked) continue;
      // Slack: one frame's motion (the test is on the velocity's prediction, before the frame is tracked)
      // and the depth the spacing is measured in (the odometry's, the active key-frame's selected points).
      const double step = share(stages.frames[i - 1].T_w_c.inverse() * f.T_w_c, mean_depth);
      EXPECT_LE(share(made.T_w_kf.inverse() * f.T_w_c, mean_depth), 0.6 + step)
          << "key-frame " << id << " became active at frame " << i << ", made at frame " << made.frame_index;
      ++checked;
      break;
    }
  }
  EXPECT_GE(checked, 3);
}

// Destroying the odometry while a prediction runs must wait for it, not crash.
TEST(Monocular, DestroyedWithAPredictionRunning) {
  const synth::SynthOptions o = rendered(synth::MotionKind::Handheld, 3, 40, 1);
  const auto seq = synth::renderFrames(o);
  cnn::SimulatedDepthNetwork network(cnn::SimulatedDepthSettings::realistic());
  system::CnnDepthSource inner(network);
  SlowSource slow(inner);
  system::OdometrySettings settings;
  settings.async_keyframes = true;
  settings.keyframes.max_relative_translation = 0.01;  // key-frames at once
  publish::Recorder rec;
  {
    system::Odometry odo(synth::synthCamera(o), settings, slow, rec);
    for (const auto& f : seq) odo.process(f);
  }
  EXPECT_GE(slow.predictions.load(), 2);
}
