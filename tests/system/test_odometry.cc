// The frame loop (tracking + key-frames) in RGB-D mode on rendered sequences with exact ground truth.
#include <gtest/gtest.h>

#include "cnnslam/eval/ate.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/publish/recorder.h"
#include "cnnslam/system/odometry.h"

using namespace cnnslam;

namespace {

std::vector<data::Frame> renderSequence(const synth::SynthOptions& o) { return synth::renderFrames(o); }

synth::SynthOptions smallSequence(synth::MotionKind kind, int frames, uint64_t seed) {
  synth::SynthOptions o;
  o.seed = seed;
  o.num_frames = frames;
  o.width = 320;
  o.height = 240;
  o.supersample = 1;  // fast; the tracker is the subject here
  o.motion = kind;
  return o;
}

data::Trajectory groundTruth(const std::vector<data::Frame>& frames) {
  data::Trajectory gt;
  for (const auto& f : frames) gt.push_back({f.timestamp_s, *f.T_w_c_gt});
  return gt;
}

double ateSe3(const std::vector<data::Frame>& frames, const data::Trajectory& est) {
  return eval::computeAte(groundTruth(frames), est).error_m.rmse;
}

struct Run {
  publish::Recorder rec;
  system::OdometryStats stats;
};

std::unique_ptr<Run> runOdometry(const std::vector<data::Frame>& frames, const camera::PinholeCamera& cam,
                                 const system::OdometrySettings& settings = {}) {
  auto run = std::make_unique<Run>();
  system::SensorDepthSource depth;
  system::Odometry odo(cam, settings, depth, run->rec);
  for (const auto& f : frames) odo.process(f);
  run->stats = odo.stats();
  return run;
}

}  // namespace

TEST(Odometry, TracksAHandheldSequenceToMillimetres) {
  const auto o = smallSequence(synth::MotionKind::Handheld, 90, 11);
  const auto frames = renderSequence(o);
  const auto run = runOdometry(frames, synth::synthCamera(o));
  EXPECT_EQ(run->stats.frames, 90);
  EXPECT_EQ(run->stats.lost_frames, 0);
  EXPECT_GE(run->stats.keyframes, 2) << "a 3 s hand-held sequence needs new key-frames";
  const double ate = ateSe3(frames, run->rec.trajectory);
  EXPECT_LT(ate, 0.005) << "ATE " << ate;
}

TEST(Odometry, PureRotationIsTrackedWithoutLoss) {
  const auto o = smallSequence(synth::MotionKind::Rotation, 90, 5);
  const auto frames = renderSequence(o);
  const auto run = runOdometry(frames, synth::synthCamera(o));
  EXPECT_EQ(run->stats.lost_frames, 0);
  const auto gt = groundTruth(frames);
  double max_rot_err_deg = 0;
  for (size_t i = 0; i < gt.size(); ++i) {
    // Relative to the first frame, as the estimate starts at the identity.
    const geometry::SE3 rel_gt = gt[0].T_w_c.inverse() * gt[i].T_w_c;
    const geometry::SE3 rel_est = run->rec.trajectory[0].T_w_c.inverse() * run->rec.trajectory[i].T_w_c;
    max_rot_err_deg = std::max(max_rot_err_deg, (rel_gt.inverse() * rel_est).so3().log().norm() * 180 / M_PI);
    EXPECT_LT(rel_est.translation().norm(), 0.02) << "frame " << i << ": pure rotation, yet translation";
  }
  EXPECT_LT(max_rot_err_deg, 0.5);
}

TEST(Odometry, BadFramesAreCountedAndTrackingResumes) {
  const auto o = smallSequence(synth::MotionKind::Handheld, 60, 11);
  auto frames = renderSequence(o);
  // Frames 20-22 black, 30 saturated, 40 of another size, 45 without an image.
  for (int i : {20, 21, 22}) frames[i].image_bgr.setTo(cv::Scalar(0, 0, 0));
  frames[30].image_bgr.setTo(cv::Scalar(255, 255, 255));
  frames[40].image_bgr = cv::Mat(100, 100, CV_8UC3, cv::Scalar(90, 90, 90));
  frames[45].image_bgr = cv::Mat();
  const auto run = runOdometry(frames, synth::synthCamera(o));
  EXPECT_EQ(run->stats.lost_frames, 6);
  for (int i : {20, 21, 22, 30, 40, 45}) {
    EXPECT_FALSE(run->rec.frames[i].tracked) << i;
    EXPECT_FALSE(run->rec.frames[i].failure.empty()) << i;
  }
  EXPECT_TRUE(run->rec.frames[23].tracked) << "tracking resumes after the black frames";
  EXPECT_TRUE(run->rec.frames[59].tracked);
  // The state was not poisoned: the good frames are still accurate.
  data::Trajectory good_est;
  std::vector<data::Frame> good_frames;
  for (size_t i = 0; i < frames.size(); ++i)
    if (run->rec.frames[i].tracked) {
      good_est.push_back(run->rec.trajectory[i]);
      good_frames.push_back(frames[i]);
    }
  EXPECT_LT(ateSe3(good_frames, good_est), 0.005);
}

TEST(Odometry, ANoiseFrameIsLostOnceAndTrackingGoesOn) {
  auto o = smallSequence(synth::MotionKind::Handheld, 60, 3);
  auto frames = renderSequence(o);
  cv::randu(frames[35].image_bgr, cv::Scalar::all(0), cv::Scalar::all(255));  // unrelated to the scene
  const auto run = runOdometry(frames, synth::synthCamera(o));
  EXPECT_FALSE(run->rec.frames[35].tracked);
  EXPECT_EQ(run->stats.lost_frames, 1);
  EXPECT_TRUE(run->rec.frames[36].tracked);
}

TEST(Odometry, RecoversAgainstAnOlderKeyframe) {
  // The camera moves on for 40 frames (a second key-frame is made), then "jumps" back to where it started
  // (frames 2..19 again): tracking against the active key-frame fails, and the tracker re-tracks against
  // the first key-frame from that key-frame's own pose.
  auto o = smallSequence(synth::MotionKind::Handheld, 40, 11);
  auto frames = renderSequence(o);
  const size_t n = frames.size();
  for (size_t k = 2; k < 20; ++k) {
    data::Frame f = frames[k];
    f.index = static_cast<int>(frames.size());
    f.timestamp_s = frames.back().timestamp_s + 1.0 / 30;
    frames.push_back(f);
  }
  const auto run = runOdometry(frames, synth::synthCamera(o));
  ASSERT_GE(run->stats.keyframes, 2);
  EXPECT_GE(run->stats.recoveries, 1);
  EXPECT_LE(run->stats.lost_frames, 1);
  // After the jump the poses are right again, i.e. equal to those of the frames they repeat.
  const auto& traj = run->rec.trajectory;
  for (size_t k = 2; k < 20; ++k) {
    if (!run->rec.frames[n + k - 2].tracked) continue;
    const geometry::SE3 d = traj[k].T_w_c.inverse() * traj[n + k - 2].T_w_c;
    EXPECT_LT(d.translation().norm(), 0.005) << "repeat of frame " << k;
  }
}

TEST(Odometry, ARecoveryFurtherThanTheCameraCanHaveMovedIsRefused) {
  // The jump back of the test above, with a camera that may move only 0.1 mm per frame: re-tracking
  // against the first key-frame converges, but on a place too far from the last pose to be believed.
  auto o = smallSequence(synth::MotionKind::Handheld, 40, 11);
  auto frames = renderSequence(o);
  for (size_t k = 2; k < 20; ++k) {
    data::Frame f = frames[k];
    f.index = static_cast<int>(frames.size());
    f.timestamp_s = frames.back().timestamp_s + 1.0 / 30;
    frames.push_back(f);
  }
  system::OdometrySettings settings;
  settings.recovery_max_translation_per_frame = 1e-4;
  const auto run = runOdometry(frames, synth::synthCamera(o), settings);
  EXPECT_EQ(run->stats.recoveries, 0);
  EXPECT_GE(run->stats.lost_frames, 10);
}

TEST(Odometry, DeterministicRunToRun) {
  const auto o = smallSequence(synth::MotionKind::Mixed, 45, 9);
  const auto frames = renderSequence(o);
  const auto a = runOdometry(frames, synth::synthCamera(o));
  const auto b = runOdometry(frames, synth::synthCamera(o));
  ASSERT_EQ(a->rec.trajectory.size(), b->rec.trajectory.size());
  for (size_t i = 0; i < a->rec.trajectory.size(); ++i)
    EXPECT_EQ(a->rec.trajectory[i].T_w_c.matrix(), b->rec.trajectory[i].T_w_c.matrix()) << i;
}

TEST(Odometry, NoDepthForTheFirstKeyframe) {
  const auto o = smallSequence(synth::MotionKind::Handheld, 5, 2);
  auto frames = renderSequence(o);
  frames[0].depth_m.setTo(std::nanf(""));
  frames[1].depth_m = cv::Mat();
  const auto run = runOdometry(frames, synth::synthCamera(o));
  EXPECT_FALSE(run->rec.frames[0].tracked);
  EXPECT_FALSE(run->rec.frames[1].tracked);
  EXPECT_TRUE(run->rec.frames[2].tracked) << "the first frame with depth starts the map";
  EXPECT_EQ(run->stats.keyframe_depth_failures, 2);
}
