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

// The camera "jumps" back: frames [from, to) appended again after the last, 30 Hz on.
void appendRepeat(std::vector<data::Frame>& frames, size_t from, size_t to) {
  for (size_t k = from; k < to; ++k) {
    data::Frame f = frames[k];
    f.index = static_cast<int>(frames.size());
    f.timestamp_s = frames.back().timestamp_s + 1.0 / 30;
    frames.push_back(f);
  }
}

// Frames n.. repeat frames 2.. (appendRepeat(frames, 2, ...)): where tracked, each is placed within 5 mm of
// the frame it repeats. Returns how many were checked.
int expectRepeatsWhereTheyWere(const Run& run, size_t n, size_t count) {
  int checked = 0;
  for (size_t k = 2; k < 2 + count; ++k) {
    if (!run.rec.frames[n + k - 2].tracked) continue;
    const geometry::SE3 d = run.rec.trajectory[k].T_w_c.inverse() * run.rec.trajectory[n + k - 2].T_w_c;
    EXPECT_LT(d.translation().norm(), 0.005) << "repeat of frame " << k;
    ++checked;
  }
  return checked;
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
  appendRepeat(frames, 2, 20);
  // The recent key-frames' re-tracking alone (the motion hypotheses find the jump against the active
  // key-frame too, relocalisation against any).
  system::OdometrySettings settings;
  settings.recovery.motion_hypotheses = false;
  settings.recovery.relocalisation = false;
  const auto run = runOdometry(frames, synth::synthCamera(o), settings);
  ASSERT_GE(run->stats.keyframes, 2);
  EXPECT_GE(run->stats.recoveries, 1);
  EXPECT_LE(run->stats.lost_frames, 1);
  // After the jump the poses are right again, i.e. equal to those of the frames they repeat.
  expectRepeatsWhereTheyWere(*run, n, 18);
}

TEST(Odometry, ARecoveryFurtherThanTheCameraCanHaveMovedIsRefused) {
  // The jump back of the test above, with a camera that may move only 3% of the scene depth per frame
  // (several times what this one does): re-tracking against the first key-frame converges, but on a place
  // too far from the last pose to be believed.
  auto o = smallSequence(synth::MotionKind::Handheld, 40, 11);
  auto frames = renderSequence(o);
  const size_t n = frames.size();
  appendRepeat(frames, 2, 20);
  system::OdometrySettings settings;
  settings.max_translation_per_frame = 0.005;
  // The gate of re-tracking against recent key-frames alone: relocalisation (which has its own, geometric
  // check) and re-initialisation off.
  settings.recovery.relocalisation = false;
  settings.recovery.reinit_after_s = 1e9;
  settings.recovery.reinit_after_frames = 1 << 30;
  const auto run = runOdometry(frames, synth::synthCamera(o), settings);
  for (size_t i = 0; i < n; ++i) EXPECT_TRUE(run->rec.frames[i].tracked) << "the camera's own motion is believed: " << i;
  // The first frames after the jump are refused (the same test without the bound recovers at once, above);
  // lost for longer, the camera can have gone further, and a recovery is believed again.
  for (size_t i = n; i < n + 8; ++i) EXPECT_FALSE(run->rec.frames[i].tracked) << i;
  EXPECT_GE(run->stats.lost_frames, 8);
  EXPECT_LE(run->stats.recoveries, 1);
}

TEST(Odometry, APoseFurtherThanTheCameraCanHaveMovedIsNotTracked) {
  // Every frame is checked against the last tracked pose, not only recoveries: with a camera allowed to
  // move less than it does, frames are refused as implausible (and the run goes on, re-initialising).
  auto o = smallSequence(synth::MotionKind::Handheld, 40, 11);
  const auto frames = renderSequence(o);
  system::OdometrySettings settings;
  settings.max_translation_per_frame = 1e-5;
  settings.max_rotation_deg_per_frame = 1e-3;
  settings.recovery.relocalisation = false;
  const auto run = runOdometry(frames, synth::synthCamera(o), settings);
  EXPECT_GE(run->stats.lost_frames, 20);
  int implausible = 0;
  for (const auto& f : run->rec.frames) implausible += f.failure == "implausible motion";
  EXPECT_GE(implausible, 10);
  EXPECT_GE(run->stats.reinitialisations, 1);
}

// The jump back above with no recent key-frames kept: the frame is found again among all key-frames by its
// features, aligned from there, and a key-frame is started at the found pose.
TEST(Odometry, RelocalisesAgainstAnyKeyframeAfterAJumpBack) {
  auto o = smallSequence(synth::MotionKind::Handheld, 40, 11);
  auto frames = renderSequence(o);
  const size_t n = frames.size();
  appendRepeat(frames, 2, 20);
  system::OdometrySettings settings;
  settings.recovery_keyframes = 0;
  const auto run = runOdometry(frames, synth::synthCamera(o), settings);
  ASSERT_GE(run->stats.keyframes, 2);
  EXPECT_EQ(run->stats.recoveries, 0);
  EXPECT_GE(run->stats.relocalisations, 1);
  EXPECT_EQ(run->stats.reinitialisations, 0);
  EXPECT_LE(run->stats.lost_frames, 1);
  EXPECT_GE(expectRepeatsWhereTheyWere(*run, n, 18), 15);
}

// A relocalisation believed only where the features' pose and the direct alignment agree: with a tolerance
// no two measurements meet, none is made, and the run re-initialises instead of stopping.
TEST(Odometry, ARelocalisationTheAlignmentDoesNotConfirmIsRefused) {
  auto o = smallSequence(synth::MotionKind::Handheld, 40, 11);
  auto frames = renderSequence(o);
  appendRepeat(frames, 2, 40);
  system::OdometrySettings settings;
  settings.recovery_keyframes = 0;
  settings.recovery.relocalise_max_translation = 0;
  settings.recovery.relocalise_max_rotation_deg = 0;
  const auto run = runOdometry(frames, synth::synthCamera(o), settings);
  EXPECT_EQ(run->stats.relocalisations, 0);
  EXPECT_GE(run->stats.reinitialisations, 1);
  EXPECT_TRUE(run->rec.frames.back().tracked) << "a re-initialised run maps on";
}

// Repeated captures (a duplicated first frame, as some recordings have, and a frozen stream mid-way) are
// zero motion, and no residual of an image against itself becomes the reference that later frames fail.
TEST(Odometry, RepeatedFramesAreZeroMotionAndLockNothingOut) {
  const auto o = smallSequence(synth::MotionKind::Handheld, 90, 11);
  const auto rendered = renderSequence(o);
  std::vector<data::Frame> frames;
  for (size_t i = 0; i < rendered.size(); ++i) {
    const int copies = i == 0 ? 2 : (i == 45 ? 4 : 1);
    for (int c = 0; c < copies; ++c) {
      data::Frame f = rendered[i];
      f.index = static_cast<int>(frames.size());
      frames.push_back(f);
    }
  }
  const auto run = runOdometry(frames, synth::synthCamera(o));
  EXPECT_EQ(run->stats.duplicate_frames, 4);
  EXPECT_EQ(run->stats.lost_frames, 0);
  EXPECT_EQ(run->stats.relocalisations + run->stats.reinitialisations + run->stats.hypothesis_recoveries, 0)
      << "tracked throughout, not found again";
  EXPECT_TRUE(run->rec.frames[1].duplicate);
  for (int i : {1, 47, 48, 49})
    EXPECT_LT((run->rec.trajectory[i].T_w_c.inverse() * run->rec.trajectory[i - 1].T_w_c).log().norm(), 1e-4) << i;
  EXPECT_LT(ateSe3(frames, run->rec.trajectory), 0.005);
}

// Lost for good in the old sense: the camera is covered for a second, then looks at a place no key-frame
// has seen (another scene). Nothing relocalises it; after reinit_after_s a key-frame starts at the best
// estimate and the run tracks on to its end.
TEST(Odometry, ReinitialisesWhenLostAndTracksOn) {
  const auto o = smallSequence(synth::MotionKind::Handheld, 40, 11);
  auto frames = renderSequence(o);
  auto other_options = smallSequence(synth::MotionKind::Handheld, 60, 4);
  other_options.seed = 4;
  const auto other = renderSequence(other_options);
  for (int k = 0; k < 30; ++k) {  // covered: black
    data::Frame f = frames.back();
    f.image_bgr = cv::Mat(f.image_bgr.size(), f.image_bgr.type(), cv::Scalar::all(0));
    frames.push_back(f);
  }
  for (const auto& g : other) frames.push_back(g);
  for (size_t i = 0; i < frames.size(); ++i) {
    frames[i].index = static_cast<int>(i);
    frames[i].timestamp_s = static_cast<double>(i) / 30;
  }
  const auto run = runOdometry(frames, synth::synthCamera(o));
  EXPECT_GE(run->stats.reinitialisations, 1);
  EXPECT_LE(run->stats.reinitialisations, 3);
  // Black frames are lost, then at most reinit_after_s of the new scene before a key-frame starts there.
  EXPECT_LE(run->stats.lost_frames, 30 + 16);
  int tracked_at_end = 0;
  for (size_t i = frames.size() - 40; i < frames.size(); ++i) tracked_at_end += run->rec.frames[i].tracked;
  EXPECT_GE(tracked_at_end, 38) << "the run goes on mapping after the re-initialisation";
  // The new piece is tracked well in itself: its frames' motion relative to its first tracked frame.
  const size_t first = frames.size() - 40;
  const geometry::SE3 T_gt0 = *frames[first].T_w_c_gt, T_est0 = run->rec.trajectory[first].T_w_c;
  for (size_t i = first; i < frames.size(); ++i) {
    const geometry::SE3 rel_gt = T_gt0.inverse() * *frames[i].T_w_c_gt;
    const geometry::SE3 rel_est = T_est0.inverse() * run->rec.trajectory[i].T_w_c;
    EXPECT_LT((rel_gt.inverse() * rel_est).translation().norm(), 0.01) << i;
  }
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

// The camera goes along a path and back along it (the frames again in reverse): on the way back key-frames
// fall due where old ones lie, and those become active again instead of new ones, with each frame placed
// where it was on the way out.
TEST(Odometry, AKeyframeNearThePoseIsReusedInsteadOfANewOne) {
  const auto o = smallSequence(synth::MotionKind::Handheld, 120, 11);
  auto frames = renderSequence(o);
  const size_t n = frames.size();
  for (size_t k = n - 1; k-- > 0;) {
    data::Frame f = frames[k];
    f.index = static_cast<int>(frames.size());
    f.timestamp_s = frames.back().timestamp_s + 1.0 / 30;
    frames.push_back(f);
  }
  system::OdometrySettings fresh;
  fresh.keyframes.reuse_within = 0;
  const auto without = runOdometry(frames, synth::synthCamera(o), fresh);
  const auto with = runOdometry(frames, synth::synthCamera(o));
  EXPECT_EQ(without->stats.keyframe_reuses, 0);
  EXPECT_GE(with->stats.keyframe_reuses, 1);
  EXPECT_LT(with->stats.keyframes, without->stats.keyframes);
  EXPECT_EQ(with->stats.lost_frames, 0);
  // Frames tracked against an old key-frame name it, and are where they were on the way out.
  int against_old = 0;
  for (size_t i = n; i < frames.size(); ++i) {
    const size_t twin = 2 * n - 2 - i;
    const geometry::SE3 d = with->rec.trajectory[twin].T_w_c.inverse() * with->rec.trajectory[i].T_w_c;
    EXPECT_LT(d.translation().norm(), 0.005) << "frame " << i << ", the twin of " << twin;
    if (with->rec.frames[i].keyframe_id >= 0 && with->rec.frames[i].keyframe_id < with->rec.frames[n - 1].keyframe_id)
      ++against_old;
  }
  EXPECT_GT(against_old, 0);
  EXPECT_LT(ateSe3(frames, with->rec.trajectory), 0.005);
}
