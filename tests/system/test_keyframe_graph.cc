// The key-frame graph on rendered key-frames around a circle that comes back to its start: an odometry that
// drifts half a degree per key-frame is pulled back by the loop edge, further with the loop's key-frame in
// the new one's bundle; feature rotations and the bundle adjustment remove most of a drift without one;
// without view, loop or bundle edges the odometry stands; frames are re-placed with their key-frame; a
// key-frame reported again is not added twice; a bad report is a clear error at finish(); loops correct a
// re-initialised key-frame's guessed rotation however far off it is. A bundle window counts once.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cmath>
#include <functional>
#include <limits>

#include "cnnslam/system/keyframe_graph.h"
#include "cnnslam/util/error.h"
#include "orbit_views.h"

using namespace cnnslam;

namespace {
constexpr double kPi = 3.14159265358979323846;
double angleDeg(const geometry::SO3& r) { return r.log().norm() * 180.0 / kPi; }

// Key-frame poses as a drifting odometry has them: each true relative motion with `drift_deg` of extra yaw.
std::vector<geometry::SE3> driftedPoses(const test::Orbit& orbit, double drift_deg) {
  std::vector<geometry::SE3> out{orbit.views[0].T_w_c};
  const geometry::SE3 drift(geometry::SO3::exp(Eigen::Vector3d(0, drift_deg * kPi / 180.0, 0)), Eigen::Vector3d::Zero());
  for (std::size_t i = 1; i < orbit.views.size(); ++i)
    out.push_back(out.back() * (orbit.views[i - 1].T_w_c.inverse() * orbit.views[i].T_w_c) * drift);
  return out;
}

publish::KeyframeReport report(const test::Orbit& orbit, const std::vector<geometry::SE3>& poses, int i, bool final) {
  publish::KeyframeReport r;
  r.id = i;
  r.parent_id = i - 1;
  r.final = final;
  r.frame_index = i;
  r.timestamp_s = i;
  r.T_w_kf = poses[static_cast<std::size_t>(i)];
  r.depth_m = orbit.views[static_cast<std::size_t>(i)].depth_m;
  r.depth_var_m2 = r.depth_m.mul(r.depth_m) * 1e-4;  // 1% sigma
  r.network_depth_m = r.depth_m * 1.25;  // a network 25% off, for the depth samples against it
  r.image_bgr = orbit.views[static_cast<std::size_t>(i)].bgr;
  r.gray8_detail = orbit.views[static_cast<std::size_t>(i)].gray8_detail;
  return r;
}

// Feeds the key-frames as the odometry reports them: made, one frame tracked at its pose, final; then
// `after(i, frame)`, where given, before the next key-frame. `edit` changes each report first, where given.
void feed(system::KeyframeGraph& graph, const test::Orbit& orbit, const std::vector<geometry::SE3>& poses,
          const std::function<void(int, const publish::FrameReport&)>& after = {},
          const std::function<publish::KeyframeReport(publish::KeyframeReport)>& edit = {}) {
  const auto made = [&](int i, bool final) {
    publish::KeyframeReport r = report(orbit, poses, i, final);
    return edit ? edit(std::move(r)) : r;
  };
  for (int i = 0; i < static_cast<int>(poses.size()); ++i) {
    graph.onKeyframe(made(i, false));
    publish::FrameReport f;
    f.index = i;
    f.timestamp_s = i;
    f.T_w_c = poses[static_cast<std::size_t>(i)];
    f.tracked = true;
    f.keyframe_id = i;
    graph.onFrame(f);
    graph.onKeyframe(made(i, true));
    if (after) after(i, f);
  }
  graph.finish();
}


const test::Orbit& orbit() {
  // 12 degrees apart; the last is 12 from the first. Features on 640x480, as the odometry's key-frames give them.
  static const test::Orbit o = test::renderOrbit(30, 348.0, 320, 240, 4, 2);
  return o;
}
}  // namespace

TEST(KeyframeGraph, LoopClosureRemovesDrift) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.5);
  const geometry::SE3& truth_last = orbit().views.back().T_w_c;
  const double rotation_before = angleDeg(odometry.back().so3() * truth_last.so3().inverse());
  const double position_before = (odometry.back().translation() - truth_last.translation()).norm();
  ASSERT_GT(rotation_before, 10.0);

  system::KeyframeGraphSettings settings;
  settings.view_candidates = 0;  // the loop alone
  // Rendered views and exact depth: the loop is measured far better than on CNN depth (the defaults' sigmas).
  settings.loop_sigma_rotation = 0.01;
  settings.loop_sigma_translation = 0.02;
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  feed(graph, orbit(), odometry);
  const system::KeyframeGraphStats stats = graph.stats();
  EXPECT_EQ(stats.keyframes, 30);
  EXPECT_EQ(stats.tracking_edges, 29);
  EXPECT_GE(stats.loop_edges, 1);
  bool first_found = false;
  for (const auto& [older, newer] : stats.loops) {
    EXPECT_GE(newer - older, 20) << "a loop across the circle's ends";
    first_found = first_found || older == 0;
  }
  EXPECT_TRUE(first_found) << "the first key-frame is a loop candidate too";
  const std::map<int, geometry::Sim3> poses = graph.keyframePoses();
  const geometry::Sim3& last = poses.at(29);
  const double rotation_after = angleDeg(last.so3() * truth_last.so3().inverse());
  const double position_after = (last.translation() - truth_last.translation()).norm();
  EXPECT_LT(rotation_after, 0.3 * rotation_before) << "before " << rotation_before << " deg";
  EXPECT_LT(position_after, 0.3 * position_before) << "before " << position_before << " m";
  // Exact depth everywhere: no scale drift to find.
  for (const auto& [id, S] : poses) EXPECT_NEAR(S.scale(), 1.0, 0.05) << "key-frame " << id;

  // Every frame goes with its key-frame.
  const data::Trajectory trajectory = graph.trajectory();
  ASSERT_EQ(trajectory.size(), 30u);
  EXPECT_LT((trajectory.back().T_w_c.translation() - last.translation()).norm(), 1e-9);
  EXPECT_LT(angleDeg(trajectory.back().T_w_c.so3() * last.so3().inverse()), 1e-6);
}

// A re-initialisation places its key-frame at a guess, here 40 degrees off, and the key-frames after it
// follow it. Their loops to the circle's start are 40 degrees from what the graph has, beyond the check
// that refuses loops far from the graph's rotation: between two pieces of the map that nothing measured
// the rotation between, that check must not apply, or nothing could ever correct the guess.
TEST(KeyframeGraph, LoopsCorrectAReinitialisedKeyframesGuessedRotation) {
  const test::Orbit& o = orbit();
  constexpr int kReinit = 24;
  const geometry::SE3 guess_error(geometry::SO3::exp(Eigen::Vector3d(0, 40.0 * kPi / 180.0, 0)), Eigen::Vector3d::Zero());
  std::vector<geometry::SE3> poses;
  for (std::size_t i = 0; i < o.views.size(); ++i)
    poses.push_back(i < kReinit ? o.views[i].T_w_c : o.views[i].T_w_c * guess_error);
  // The pieces after the guess as tracking gives them: exact relative motion from the guessed pose.
  for (std::size_t i = kReinit + 1; i < o.views.size(); ++i)
    poses[i] = poses[i - 1] * (o.views[i - 1].T_w_c.inverse() * o.views[i].T_w_c);

  system::KeyframeGraphSettings settings;
  // The loops alone: the bundle's window would bridge a guess made one key-frame after the last tracked
  // one (after a real loss the camera has moved on, and the window's key-frames share few features with it).
  settings.view_candidates = 0;
  settings.bundle_window = 0;
  settings.loop_sigma_rotation = 0.01;
  settings.loop_sigma_translation = 0.02;
  ASSERT_LT(settings.loop_max_rotation_from_graph_deg, 40.0);
  system::KeyframeGraph graph(o.camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  for (int i = 0; i < static_cast<int>(poses.size()); ++i)
    for (const bool final : {false, true}) {
      publish::KeyframeReport r = report(o, poses, i, final);
      if (i == kReinit) r.parent_link = publish::ParentLink::Reinitialised;
      graph.onKeyframe(r);
    }
  graph.finish();
  const system::KeyframeGraphStats stats = graph.stats();
  EXPECT_GE(stats.loop_edges, 1);
  const std::map<int, geometry::Sim3> S_w = graph.keyframePoses();
  // The guessed piece is turned back to the first one's frame: every key-frame within a few degrees.
  for (int i = kReinit; i < static_cast<int>(poses.size()); ++i)
    EXPECT_LT(angleDeg(S_w.at(i).so3() * o.views[static_cast<std::size_t>(i)].T_w_c.so3().inverse()), 4.0)
        << "key-frame " << i << " (the guess was 40 degrees off)";
}

TEST(KeyframeGraph, ALoopKeyframeJoinsTheNewKeyframesBundle) {
  // The loop's older key-frame in the new one's bundle window gives a second loop edge, from the points
  // the two share; at the defaults' loop sigmas it pulls the drift back further than the loop edge alone.
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.5);
  const geometry::SE3& truth_last = orbit().views.back().T_w_c;
  auto last_error = [&](bool bundle_loops, system::KeyframeGraphStats& stats) {
    system::KeyframeGraphSettings settings;
    settings.view_candidates = 0;
    settings.feature_rotations = false;
    settings.bundle_loops = bundle_loops;
    system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
    feed(graph, orbit(), odometry);
    stats = graph.stats();
    const geometry::Sim3 last = graph.keyframePoses().at(29);
    return std::pair<double, double>{angleDeg(last.so3() * truth_last.so3().inverse()),
                                     (last.translation() - truth_last.translation()).norm()};
  };
  system::KeyframeGraphStats with_stats, without_stats;
  const auto [rotation_with, position_with] = last_error(true, with_stats);
  const auto [rotation_without, position_without] = last_error(false, without_stats);
  std::printf("last key-frame: loop edges alone %.2f deg %.3f m, with the loop key-frames in the bundle %.2f deg %.3f m "
              "(%d loop edges, %d from the bundle)\n", rotation_without, position_without, rotation_with, position_with,
              with_stats.loop_edges, with_stats.bundle_loop_edges);
  EXPECT_GE(without_stats.loop_edges, 1);
  EXPECT_EQ(without_stats.bundle_loop_edges, 0);
  EXPECT_GE(with_stats.bundle_loop_edges, 1);
  EXPECT_LE(with_stats.bundle_loop_edges, with_stats.loop_edges);
  EXPECT_LT(rotation_with, rotation_without);
  EXPECT_LT(position_with, 0.7 * position_without);
}

TEST(KeyframeGraph, FeatureRotationsRemoveMostOfARotationDrift) {
  // No loop: the rotations the key-frames' features give (tracking edges, and edges to the two key-frames
  // before) against an odometry whose yaw drifts 2 degrees per key-frame.
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 2.0);
  system::KeyframeGraphSettings settings;
  settings.view_candidates = 0;
  settings.loop_closure = false;
  // The renders give fewer and less exact matches than a real kitchen (40-130 inliers between successive
  // key-frames, 35-50 two apart; rotations 0.2-2 degrees off): a lower bar, and a drift well above that.
  settings.feature_min_inliers = 35;
  settings.bundle_window = 0;  // the rotations alone
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  feed(graph, orbit(), odometry);
  const system::KeyframeGraphStats stats = graph.stats();
  EXPECT_GE(stats.feature_rotations, 25);
  EXPECT_GE(stats.rotation_edges, 5) << "feature rotations " << stats.feature_rotations;
  double worst_before = 0, worst_after = 0;
  for (const auto& [id, S] : graph.keyframePoses()) {
    const geometry::SO3& truth = orbit().views[static_cast<std::size_t>(id)].T_w_c.so3();
    worst_before = std::max(worst_before, angleDeg(odometry[static_cast<std::size_t>(id)].so3() * truth.inverse()));
    worst_after = std::max(worst_after, angleDeg(S.so3() * truth.inverse()));
  }
  EXPECT_GT(worst_before, 40.0);
  EXPECT_LT(worst_after, 0.3 * worst_before) << "before " << worst_before << " deg";
  std::printf("rotation error: odometry %.1f deg, with feature rotations %.1f deg\n", worst_before, worst_after);
  // And without them the drift stays.
  settings.feature_rotations = false;
  system::KeyframeGraph plain(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  feed(plain, orbit(), odometry);
  EXPECT_EQ(plain.stats().feature_rotations, 0);
  EXPECT_NEAR(angleDeg(plain.keyframePoses().at(29).so3() * orbit().views[29].T_w_c.so3().inverse()), worst_before, 1.0);
}

TEST(KeyframeGraph, BundleAdjustmentRemovesMostOfADriftInRotationAndDirectionOfTravel) {
  // No loop, no feature rotations: the bundle adjustment over the newest key-frames' features against an
  // odometry that adds 2 degrees of yaw per key-frame and gets the direction of travel 15 degrees and its
  // length 30% wrong, as direct tracking on CNN depth does.
  const std::vector<geometry::SE3> truth = [] {
    std::vector<geometry::SE3> t;
    for (const auto& v : orbit().views) t.push_back(v.T_w_c);
    return t;
  }();
  std::vector<geometry::SE3> odometry{truth[0]};
  const geometry::SO3 drift = geometry::SO3::exp(Eigen::Vector3d(0, 2.0 * kPi / 180.0, 0));
  const geometry::SO3 bend = geometry::SO3::exp(Eigen::Vector3d(15.0 * kPi / 180.0, 0, 0));
  for (std::size_t i = 1; i < truth.size(); ++i) {
    const geometry::SE3 step = truth[i - 1].inverse() * truth[i];
    odometry.push_back(odometry.back() * geometry::SE3(step.so3() * drift, 1.3 * (bend * step.translation())));
  }
  system::KeyframeGraphSettings settings;
  settings.view_candidates = 0;
  settings.loop_closure = false;
  settings.feature_rotations = false;
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  feed(graph, orbit(), odometry);
  const system::KeyframeGraphStats stats = graph.stats();
  EXPECT_GE(stats.bundle_adjustments, 25);
  // The renders' features match two key-frames back, rarely more; some edges disagree with the pairs'
  // essential matrices (whose rotations are 0.2-2 degrees off here) and are left out.
  EXPECT_GE(stats.bundle_edges, 40);
  double rotation_before = 0, rotation_after = 0, position_before = 0, position_after = 0;
  for (const auto& [id, S] : graph.keyframePoses()) {
    const geometry::SE3& t = truth[static_cast<std::size_t>(id)];
    const geometry::SE3& o = odometry[static_cast<std::size_t>(id)];
    rotation_before = std::max(rotation_before, angleDeg(o.so3() * t.so3().inverse()));
    rotation_after = std::max(rotation_after, angleDeg(S.so3() * t.so3().inverse()));
    position_before = std::max(position_before, (o.translation() - t.translation()).norm());
    position_after = std::max(position_after, (S.translation() - t.translation()).norm());
  }
  std::printf("worst error: odometry %.1f deg %.3f m, with the bundle adjustment %.1f deg %.3f m\n", rotation_before,
              position_before, rotation_after, position_after);
  EXPECT_GT(rotation_before, 40.0);
  EXPECT_LT(rotation_after, 0.2 * rotation_before);
  EXPECT_LT(position_after, 0.3 * position_before);
  // Its depths in the key-frames it saw: exact depth here, so the samples agree with the maps.
  const auto samples = graph.bundleDepthSamples();
  EXPECT_GE(samples.size(), 25u);
  std::vector<double> log_ratios, against_network;
  for (const auto& [id, v] : samples) {
    EXPECT_EQ(v.on_network.size(), v.on_refined.size()) << "key-frame " << id;
    for (const depth::DepthSample& s : v.on_refined) log_ratios.push_back(std::abs(std::log(s.depth / s.base_depth)));
    for (const depth::DepthSample& s : v.on_network) against_network.push_back(std::log(s.depth / s.base_depth));
  }
  ASSERT_GT(log_ratios.size(), 1000u);
  std::nth_element(log_ratios.begin(), log_ratios.begin() + static_cast<long>(log_ratios.size() / 2), log_ratios.end());
  EXPECT_LT(log_ratios[log_ratios.size() / 2], 0.02);
  ASSERT_EQ(against_network.size(), log_ratios.size());
  std::nth_element(against_network.begin(), against_network.begin() + static_cast<long>(against_network.size() / 2),
                   against_network.end());
  EXPECT_NEAR(against_network[against_network.size() / 2], std::log(1 / 1.25), 0.02) << "the network's 25%";
}

TEST(KeyframeGraph, TheBundleSigmasFollowTheFeatureImagesFocalLength) {
  // An exact odometry, which the bundle's edges (ORB on renders) pull off. Their sigmas hold at
  // bundle_sigma_focal_px: at the feature images' own focal length they are the configured ones (the same
  // graph as with the scaling off, to the bit); with a reference four times that focal length they are four
  // times as loose, and the bundle pulls the exact poses less far (measured: 0.58 -> 0.31 degrees on average).
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  const double feature_fx =
      orbit().camera.fx() * orbit().views[0].gray8_detail.cols / static_cast<double>(orbit().camera.width());
  const auto run = [&](double focal_px) {
    system::KeyframeGraphSettings settings;
    settings.bundle_sigma_focal_px = focal_px;
    settings.view_candidates = 0;  // the exact tracking edges and the bundle's alone
    settings.loop_closure = false;
    settings.feature_rotations = false;
    system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
    feed(graph, orbit(), odometry);
    EXPECT_GT(graph.stats().bundle_edges, 20) << "the test needs bundle edges";
    return graph.keyframePoses();
  };
  const auto pull_deg = [&](const std::map<int, geometry::Sim3>& poses) {
    double sum = 0;
    for (const auto& [id, S] : poses)
      sum += angleDeg(S.so3() * orbit().views[static_cast<std::size_t>(id)].T_w_c.so3().inverse());
    return sum / static_cast<double>(poses.size());
  };
  const auto off = run(0), same = run(feature_fx), looser = run(4 * feature_fx);
  ASSERT_EQ(off.size(), same.size());
  for (const auto& [id, S] : off) {
    EXPECT_EQ(S.translation(), same.at(id).translation()) << "key-frame " << id;
    EXPECT_EQ(S.so3().matrix(), same.at(id).so3().matrix()) << "key-frame " << id;
  }
  std::printf("the bundle pulls the exact odometry %.3f deg off on average at its sigmas, %.3f deg at four times them\n",
              pull_deg(off), pull_deg(looser));
  EXPECT_LT(pull_deg(looser), 0.8 * pull_deg(off));
  // Features finer than the reference leave the sigmas as set.
  const auto finer = run(feature_fx / 4);
  for (const auto& [id, S] : off) EXPECT_EQ(S.so3().matrix(), finer.at(id).so3().matrix()) << "key-frame " << id;
}

TEST(KeyframeGraph, ABundleReferenceFocalLengthThatIsNoneIsRefused) {
  for (const double bad : {-1.0, 0.5, std::numeric_limits<double>::infinity(), std::nan("")}) {
    system::KeyframeGraphSettings settings;
    settings.bundle_sigma_focal_px = bad;
    EXPECT_THROW(system::KeyframeGraph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{},
                                       settings),
                 Error)
        << bad;
  }
}

TEST(KeyframeGraph, WithMeasuredInformationAnExactOdometryStaysWhereItIs) {
  // Every edge weighted by its measurement's own information: the odometry is exact here and the tracker
  // knows it (exact depth), so the bundle's and the views' edges must not pull it away.
  // The fixed sigmas let the bundle pull it 0.77 degrees and 4 cm off; measured weights 0.20 and 1.7 cm.
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  double fixed_deg = 0, fixed_m = 0;
  for (const bool measured : {false, true}) {
    system::KeyframeGraphSettings settings;
    settings.measured_information = measured;
    system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
    feed(graph, orbit(), odometry);
    const system::KeyframeGraphStats stats = graph.stats();
    EXPECT_GT(stats.bundle_edges + stats.view_edges, 20) << "the test needs edges besides the odometry's";
    double worst_deg = 0, worst_m = 0;
    for (const auto& [id, S] : graph.keyframePoses()) {
      const geometry::SE3& truth = orbit().views[static_cast<std::size_t>(id)].T_w_c;
      worst_deg = std::max(worst_deg, angleDeg(S.so3() * truth.so3().inverse()));
      worst_m = std::max(worst_m, (S.translation() - truth.translation()).norm());
    }
    std::printf("measured information %d: worst key-frame %.3f deg, %.4f m\n", measured, worst_deg, worst_m);
    if (!measured) {
      fixed_deg = worst_deg;
      fixed_m = worst_m;
      continue;
    }
    EXPECT_LT(worst_deg, 0.3);
    EXPECT_LT(worst_m, 0.025);
    EXPECT_LT(worst_deg, 0.5 * fixed_deg);
    EXPECT_LT(worst_m, 0.5 * fixed_m);
  }
}

// graph.measured_depth_error: each key-frame's depth error measured (its network depth against its parent's
// depth) sets its edges' sigmas. An exact odometry on a depth 2% off is held where it is; on a depth 30% off
// the edges are loose enough for the bundle to remove most of a drift.
TEST(KeyframeGraph, WithMeasuredDepthErrorTheEdgesFollowTheDepthsAccuracy) {
  const auto with_noise = [](double sigma) {
    return [sigma](publish::KeyframeReport r) {
      cv::Mat noise(r.depth_m.size(), CV_32F);
      cv::RNG rng(static_cast<std::uint64_t>(r.id) + 1);
      rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
      cv::exp(noise, noise);
      r.network_depth_m = r.depth_m.mul(noise);
      return r;
    };
  };
  const auto run = [&](const std::vector<geometry::SE3>& odometry, double sigma, bool measured,
                       std::vector<double>* errors) {
    system::KeyframeGraphSettings settings;
    settings.loop_closure = false;
    settings.feature_rotations = false;
    settings.measured_depth_error = measured;
    system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
    feed(graph, orbit(), odometry, {}, with_noise(sigma));
    if (errors) *errors = graph.stats().depth_errors;
    double worst_deg = 0;
    for (const auto& [id, S] : graph.keyframePoses())
      worst_deg = std::max(worst_deg, angleDeg(S.so3() * orbit().views[static_cast<std::size_t>(id)].T_w_c.so3().inverse()));
    return worst_deg;
  };
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const std::vector<geometry::SE3> exact = driftedPoses(orbit(), 0.0);
  std::vector<double> errors;
  const double constants_deg = run(exact, 0.02, false, nullptr);
  const double measured_deg = run(exact, 0.02, true, &errors);
  ASSERT_GE(errors.size(), 25u);
  const double median_error = median(errors);
  std::printf("depth 2%% off: measured %.4f; exact odometry pulled %.3f deg with the constants, %.3f measured\n",
              median_error, constants_deg, measured_deg);
  EXPECT_NEAR(median_error, 0.02, 0.01);
  EXPECT_GT(constants_deg, 0.2) << "the test needs features that pull an exact odometry off";
  EXPECT_LT(measured_deg, 0.5 * constants_deg);
  // Drifting 2 degrees a key-frame on a depth 30% off: the bundle still corrects it.
  const std::vector<geometry::SE3> drifted = driftedPoses(orbit(), 2.0);
  const double drifted_deg = run(drifted, 0.3, true, &errors);
  double before_deg = 0;
  for (std::size_t i = 0; i < drifted.size(); ++i)
    before_deg = std::max(before_deg, angleDeg(drifted[i].so3() * orbit().views[i].T_w_c.so3().inverse()));
  std::printf("depth 30%% off: measured %.3f; drift %.1f deg -> %.1f deg\n", median(errors), before_deg, drifted_deg);
  EXPECT_NEAR(median(errors), 0.3, 0.1);
  EXPECT_LT(drifted_deg, 0.3 * before_deg);
}

// A bundle window gives an edge from each of its key-frames to the new one, all from one solution: counted
// once (bundle_share_information), an exact odometry is pulled less far by the features' errors than when
// each edge counts as a measurement of its own. (That a drift is still mostly removed is the test above,
// which runs with the default, shared.)
TEST(KeyframeGraph, ABundleWindowCountsOnce) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  double worst_deg[2] = {0, 0}, worst_m[2] = {0, 0};
  for (const bool shared : {false, true}) {
    system::KeyframeGraphSettings settings;
    settings.view_candidates = 0;
    settings.loop_closure = false;
    settings.feature_rotations = false;
    settings.bundle_share_information = shared;
    // The tracking edges as sure as the bundle's, so that the balance between the two is what moves.
    settings.tracking_sigma_translation = settings.bundle_sigma_translation;
    settings.tracking_sigma_rotation = settings.bundle_sigma_rotation;
    system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
    feed(graph, orbit(), odometry);
    EXPECT_GT(graph.stats().bundle_edges, 40) << "the test needs windows of several edges";
    for (const auto& [id, S] : graph.keyframePoses()) {
      const geometry::SE3& truth = orbit().views[static_cast<std::size_t>(id)].T_w_c;
      worst_deg[shared] = std::max(worst_deg[shared], angleDeg(S.so3() * truth.so3().inverse()));
      worst_m[shared] = std::max(worst_m[shared], (S.translation() - truth.translation()).norm());
    }
    std::printf("window counted once %d: worst key-frame %.3f deg, %.4f m\n", shared, worst_deg[shared],
                worst_m[shared]);
  }
  // Measured: 0.694 deg / 3.72 cm each edge on its own, 0.654 deg / 3.42 cm counted once. Deterministic
  // renders: a share turned off or inverted (tighter sigmas) fails.
  EXPECT_GT(worst_deg[0], 0.05) << "the test needs features that pull an exact odometry off";
  EXPECT_LT(worst_deg[1], 0.97 * worst_deg[0]);
  EXPECT_LT(worst_m[1], 0.95 * worst_m[0]);
}

TEST(KeyframeGraph, WithoutViewLoopOrBundleEdgesTheOdometryStands) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  system::KeyframeGraphSettings settings;
  settings.view_candidates = 0;
  settings.loop_closure = false;
  settings.feature_rotations = false;
  settings.bundle_window = 0;
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  feed(graph, orbit(), odometry);
  // The rotations are the odometry's; positions and scales up to the depth ratios of the tracking edges,
  // which exact depth keeps within a fraction of a percent of 1.
  double path_m = 0;
  for (const auto& [id, S] : graph.keyframePoses()) {
    const geometry::SE3& T = odometry[static_cast<std::size_t>(id)];
    if (id > 0) path_m += (T.translation() - odometry[static_cast<std::size_t>(id - 1)].translation()).norm();
    EXPECT_LT(angleDeg(S.so3() * T.so3().inverse()), 1e-6);
    EXPECT_LT((S.translation() - T.translation()).norm(), 0.01 * path_m + 1e-9);
    EXPECT_NEAR(S.scale(), 1.0, 0.01);
  }
}

TEST(KeyframeGraph, AScaleJumpIsMeasuredAndUndone) {
  // From key-frame 15 on, the map is 1.5 times too large, as a relative network's can become: its depth maps,
  // and the odometry's translations measured against them (from key-frame 15 to 16 on).
  constexpr double kJump = 1.5;
  const test::Orbit& truth = orbit();
  test::Orbit scaled = truth;
  std::vector<geometry::SE3> odometry{truth.views[0].T_w_c};
  for (std::size_t i = 1; i < truth.views.size(); ++i) {
    geometry::SE3 rel = truth.views[i - 1].T_w_c.inverse() * truth.views[i].T_w_c;
    if (i > 15) rel.translation() *= kJump;
    odometry.push_back(odometry.back() * rel);
    if (i >= 15) scaled.views[i].depth_m = truth.views[i].depth_m * kJump;
  }
  system::KeyframeGraphSettings settings;
  settings.view_candidates = 0;
  settings.loop_closure = false;  // the tracking edges' depth ratios alone
  settings.feature_rotations = false;  // (the odometry's rotations are exact here)
  // The depth ratios alone: the bundle adjustment's features on these renders are a few centimetres off.
  settings.bundle_window = 0;
  system::KeyframeGraph graph(truth.camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  // A frame at key-frame 20, 5 cm (true) in front of it: 7.5 cm in that key-frame's units.
  const geometry::SE3 offset_true(geometry::SO3(), Eigen::Vector3d(0, 0, 0.05));
  geometry::SE3 offset_kf = offset_true;
  offset_kf.translation() *= kJump;
  for (int i = 0; i < static_cast<int>(odometry.size()); ++i) {
    graph.onKeyframe(report(scaled, odometry, i, false));
    publish::FrameReport f;
    f.index = i;
    f.timestamp_s = i;
    f.T_w_c = odometry[static_cast<std::size_t>(i)] * (i == 20 ? offset_kf : geometry::SE3());
    f.keyframe_id = i;
    graph.onFrame(f);
    graph.onKeyframe(report(scaled, odometry, i, true));
  }
  graph.finish();
  const auto poses = graph.keyframePoses();
  for (const auto& [id, S] : poses) {
    EXPECT_NEAR(S.scale(), id >= 15 ? 1.0 / kJump : 1.0, 0.02) << "key-frame " << id;
    // Back at the true positions (the odometry is up to half the path off).
    EXPECT_LT((S.translation() - truth.views[static_cast<std::size_t>(id)].T_w_c.translation()).norm(), 0.03)
        << "key-frame " << id;
  }
  const double odometry_error = (odometry[29].translation() - truth.views[29].T_w_c.translation()).norm();
  EXPECT_GT(odometry_error, 0.3);
  // The frame comes back to its true place: its offset is scaled with its key-frame.
  const geometry::SE3 frame_truth = truth.views[20].T_w_c * offset_true;
  EXPECT_LT((graph.trajectory()[20].T_w_c.translation() - frame_truth.translation()).norm(), 0.03);
}

TEST(KeyframeGraph, FramesAreReplacedWithTheirKeyframe) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.5);
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, {});
  const geometry::SE3 offset(geometry::SO3::exp(Eigen::Vector3d(0.02, -0.01, 0.03)), Eigen::Vector3d(0.05, 0.01, -0.02));
  for (int i = 0; i < 30; ++i) {
    graph.onKeyframe(report(orbit(), odometry, i, false));
    publish::FrameReport f;
    f.index = i;
    f.timestamp_s = i + 0.5;
    f.T_w_c = odometry[static_cast<std::size_t>(i)] * offset;
    f.keyframe_id = i;
    graph.onFrame(f);
    graph.onKeyframe(report(orbit(), odometry, i, true));
  }
  graph.finish();
  const auto poses = graph.keyframePoses();
  const data::Trajectory trajectory = graph.trajectory();
  ASSERT_EQ(trajectory.size(), 30u);
  for (int i = 0; i < 30; ++i) {
    const geometry::Sim3& S = poses.at(i);
    const Eigen::Vector3d expected = S * offset.translation();
    EXPECT_LT((trajectory[static_cast<std::size_t>(i)].T_w_c.translation() - expected).norm(), 1e-9);
    EXPECT_DOUBLE_EQ(trajectory[static_cast<std::size_t>(i)].timestamp_s, i + 0.5);
  }
}

// A frame that was not tracked holds the odometry's prediction; where tracked frames come on both sides of
// the gap, trajectory() puts it between them by time (the covered-lens row of the robustness table: ATE
// 0.134 -> 0.100 m); after the last tracked frame it stays where the odometry had it.
TEST(KeyframeGraph, AFrameNotTrackedBetweenTrackedOnesIsInterpolated) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, {});
  const geometry::SE3 far(geometry::SO3::exp(Eigen::Vector3d(0.5, 0, 0)), Eigen::Vector3d(1, 2, 3));
  const auto lost = [](int i) { return (i >= 10 && i < 15) || i >= 28; };
  std::vector<geometry::SE3> given;
  for (int i = 0; i < 30; ++i) {
    graph.onKeyframe(report(orbit(), odometry, i, false));
    publish::FrameReport f;
    f.index = i;
    f.timestamp_s = 0.1 * i * i;  // uneven: the interpolation is by time, not by frame count
    f.tracked = !lost(i);
    f.T_w_c = lost(i) ? odometry[static_cast<std::size_t>(i)] * far : odometry[static_cast<std::size_t>(i)];
    f.keyframe_id = i;
    given.push_back(f.T_w_c);
    graph.onFrame(f);
    graph.onKeyframe(report(orbit(), odometry, i, true));
  }
  graph.finish();
  const data::Trajectory t = graph.trajectory();
  ASSERT_EQ(t.size(), 30u);
  const data::StampedPose &a = t[9], &b = t[15];
  for (int k = 10; k < 15; ++k) {
    const data::StampedPose& p = t[static_cast<std::size_t>(k)];
    const double s = (p.timestamp_s - a.timestamp_s) / (b.timestamp_s - a.timestamp_s);
    EXPECT_LT((p.T_w_c.translation() - ((1 - s) * a.T_w_c.translation() + s * b.T_w_c.translation())).norm(), 1e-9)
        << "frame " << k;
    const Eigen::Quaterniond q = a.T_w_c.quaternion().slerp(s, b.T_w_c.quaternion());
    EXPECT_LT(angleDeg(p.T_w_c.so3() * geometry::SO3(q).inverse()), 1e-6) << "frame " << k;
  }
  // Lost to the end: the odometry's pose, re-placed with its key-frame as any other.
  const auto poses = graph.keyframePoses();
  for (int k = 28; k < 30; ++k) {
    const geometry::SE3 T_kf_c = odometry[static_cast<std::size_t>(k)].inverse() * given[static_cast<std::size_t>(k)];
    EXPECT_LT((t[static_cast<std::size_t>(k)].T_w_c.translation() - poses.at(k) * T_kf_c.translation()).norm(), 1e-9);
  }
}

TEST(KeyframeGraph, AKeyframeReportedAgainIsNotAddedTwice) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, {});
  graph.onKeyframe(report(orbit(), odometry, 0, true));
  graph.onKeyframe(report(orbit(), odometry, 1, true));
  graph.onKeyframe(report(orbit(), odometry, 0, true));  // active again after a recovery, refined further
  graph.finish();
  EXPECT_EQ(graph.stats().keyframes, 2);
  EXPECT_EQ(graph.stats().tracking_edges, 1);
  EXPECT_EQ(graph.keyframePoses().size(), 2u);
}

TEST(KeyframeGraph, AReportOfTheWrongSizeIsAnErrorAtFinish) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, {});
  publish::KeyframeReport r = report(orbit(), odometry, 0, true);
  r.depth_m = cv::Mat(10, 10, CV_32F, cv::Scalar(1.0f));
  graph.onKeyframe(r);
  try {
    graph.finish();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("key-frame 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("its depth 10x10"), std::string::npos) << e.what();
  }
}

// The odometry made key-frame 0 active again from key-frame 28 (FrameReport::reused_from_keyframe_id): the
// frame tracked against both measures the pose between them, and that edge alone (no loop, view or bundle
// edges) pulls a drift back, as a loop would.
TEST(KeyframeGraph, AReusedKeyframeIsAnEdgeThatRemovesDrift) {
  const std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.5);
  const geometry::SE3& truth_last = orbit().views.back().T_w_c;
  const double rotation_before = angleDeg(odometry.back().so3() * truth_last.so3().inverse());
  ASSERT_GT(rotation_before, 10.0);
  system::KeyframeGraphSettings settings;
  settings.view_candidates = 0;
  settings.loop_closure = false;
  settings.feature_rotations = false;
  settings.bundle_window = 0;
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  const int n = static_cast<int>(odometry.size());
  feed(graph, orbit(), odometry, [&](int i, const publish::FrameReport& f) {
    if (i != n - 2) return;
    // A frame at key-frame n-2's pose, tracked against key-frame 0 as well (exactly, here).
    publish::FrameReport reuse = f;
    reuse.timestamp_s = i + 0.5;
    reuse.keyframe_id = 0;
    reuse.reused_from_keyframe_id = i;
    reuse.T_from_c = geometry::SE3();
    reuse.T_w_c = odometry[0] * (orbit().views[0].T_w_c.inverse() * orbit().views[static_cast<std::size_t>(i)].T_w_c);
    graph.onFrame(reuse);
  });
  EXPECT_EQ(graph.stats().reuse_edges, 1);
  const geometry::Sim3 last = graph.keyframePoses().at(n - 1);
  EXPECT_LT(angleDeg(last.so3() * truth_last.so3().inverse()), 0.3 * rotation_before) << "before " << rotation_before;
}

TEST(KeyframeGraph, TheImagesRefuseADepthCorrectionThatBendsTheRefinedDepth) {
  // Exact depth and poses: a correction that does nothing agrees with the images as well as the depth as it
  // is; one that tilts the depth by up to 35% across the image makes the key-frame's image disagree with its
  // neighbours' and is refused; one on the network's depth is not the images' to judge.
  std::vector<geometry::SE3> odometry = driftedPoses(orbit(), 0.0);
  odometry.resize(5);
  system::KeyframeGraphSettings settings;
  settings.view_candidates = 0;
  settings.loop_closure = false;
  settings.bundle_window = 0;
  system::KeyframeGraph graph(orbit().camera, 4, tracking::TrackerSettings{}, tracking::SelectionSettings{}, settings);
  feed(graph, orbit(), odometry);
  const int gx = 4, gy = 3;
  Eigen::VectorXd ramp((gx + 1) * (gy + 1));
  for (int y = 0; y <= gy; ++y)
    for (int x = 0; x <= gx; ++x) ramp[y * (gx + 1) + x] = 0.3 * (x - gx / 2.0) / (gx / 2.0);
  const depth::ChosenCorrection identity{depth::DepthCorrection(gx, gy, Eigen::VectorXd::Zero(ramp.size())),
                                         depth::CorrectionBase::Refined, 0, 0};
  const depth::ChosenCorrection tilt{depth::DepthCorrection(gx, gy, ramp), depth::CorrectionBase::Refined, 0, 0};
  const depth::ChosenCorrection tilt_on_network{depth::DepthCorrection(gx, gy, ramp), depth::CorrectionBase::Network,
                                                0, 0};
  EXPECT_TRUE(graph.correctionAgreesWithImages(2, identity));
  EXPECT_FALSE(graph.correctionAgreesWithImages(2, tilt));
  EXPECT_FALSE(graph.correctionAgreesWithImages(0, tilt));  // one neighbour is enough to judge
  EXPECT_TRUE(graph.correctionAgreesWithImages(2, tilt_on_network));
  EXPECT_FALSE(graph.correctionAgreesWithImages(99, identity));  // no such key-frame
}
