#include "cnnslam/system/odometry.h"

#include "cnnslam/util/error.h"

#include "cnnslam/depth/depth_warp.h"
#include "cnnslam/depth/epipolar_stereo.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <limits>
#include <numeric>

#include <opencv2/imgproc.hpp>

namespace cnnslam::system {

KeyframeDepthSource::Prediction SensorDepthSource::predict(const data::Frame& raw,
                                                          const camera::Undistorter& to_processing) {
  Prediction p;
  p.metric = true;
  if (raw.depth_m.empty()) {
    p.error = "the frame has no depth image";
    return p;
  }
  // Nearest neighbour: interpolating depth would invent surfaces between foreground and background.
  to_processing.apply(raw.depth_m, p.depth_m, cv::INTER_NEAREST);
  return p;
}

bool SensorDepthSource::complete(const KeyframeDepthRequest&, Prediction prediction, cv::Mat& depth_m,
                                 cv::Mat& depth_var_m2) {
  if (prediction.depth_m.empty()) return false;
  depth_m = prediction.depth_m;
  depth_var_m2.create(depth_m.size(), CV_32F);
  int valid = 0;
  for (int y = 0; y < depth_m.rows; ++y) {
    float* d = depth_m.ptr<float>(y);
    float* v = depth_var_m2.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (!(std::isfinite(d[x]) && d[x] > 0.1f)) {
        d[x] = 0;
        v[x] = 0;
        continue;
      }
      const float s = sigma(d[x]);
      v[x] = s * s;
      ++valid;
    }
  }
  return valid > 100;
}

Odometry::Odometry(const camera::PinholeCamera& input_camera, OdometrySettings settings,
                   KeyframeDepthSource& depth_source, publish::OutputSink& sink)
    : settings_(settings),
      undistorter_(camera::Undistorter::toResolution(input_camera, settings.width, settings.height)),
      detail_undistorter_(input_camera,
                          undistorter_.output().scaled(input_camera.width(), input_camera.height())),
      depth_source_(depth_source),
      sink_(sink),
      tracker_(settings.tracker),
      current_(std::make_unique<image::Pyramid>(settings.width, settings.height, settings.pyramid_levels)),
      relocaliser_(settings.recovery.features),
      no_depth_(cv::Mat::zeros(1, 1, CV_32F)) {}

void Odometry::loadMap(const std::vector<MapKeyframe>& keyframes) {
  if (stats_.frames > 0) throw Error("a map is loaded before the first frame");
  const camera::PinholeCamera& cam = undistorter_.output();
  for (const MapKeyframe& m : keyframes) {
    if (m.gray8.cols != cam.width() || m.gray8.rows != cam.height() || m.depth_m.size() != m.gray8.size())
      throw Error("map key-frame " + std::to_string(m.id) + ": its images are not at the processing resolution");
    auto kf = std::make_shared<Keyframe>();
    kf->id = m.id;
    kf->link = publish::ParentLink::Tracked;
    kf->T_w_kf = m.T_w_kf;
    kf->depth_m = m.depth_m.clone();
    kf->depth_var_m2 = m.depth_var_m2.clone();
    kf->timestamp_s = m.timestamp_s;
    kf->frame_index = -1;  // not a frame of this run
    image::Pyramid pyramid(cam.width(), cam.height(), settings_.pyramid_levels);
    pyramid.build(m.gray8);
    kf->reference.build(pyramid, cam, kf->depth_m, kf->depth_var_m2, settings_.selection);
    if (settings_.recovery.relocalisation) relocaliser_.add(kf->id, relocaliser_.extract(m.gray8, kf->depth_m, cam));
    keyframes_[kf->id] = kf;
    next_keyframe_id_ = std::max(next_keyframe_id_, m.id + 1);
    map_newest_id_ = std::max(map_newest_id_, m.id);
  }
}

bool Odometry::makeKeyframe(const data::Frame& frame, const cv::Mat& image_proc, const geometry::SE3& T_w_c,
                            const NewKeyframe& how) {
  // The frame's pyramid goes with the key-frame; the next frame gets a fresh one.
  std::unique_ptr<image::Pyramid> pyramid = std::move(current_);
  current_ = std::make_unique<image::Pyramid>(settings_.width, settings_.height, settings_.pyramid_levels);
  if (how.background && settings_.async_keyframes && active_ && depth_source_.slow()) {
    // The network runs in the background; frames go on being tracked against the active key-frame.
    auto pending = std::make_unique<PendingKeyframe>();
    pending->raw = frame;
    pending->raw.image_bgr = frame.image_bgr.clone();  // the caller may reuse its buffers
    if (!frame.depth_m.empty()) pending->raw.depth_m = frame.depth_m.clone();
    pending->image_proc = image_proc.clone();
    pending->T_w_c = T_w_c;
    pending->pyramid = std::move(pyramid);
    const data::Frame* raw = &pending->raw;  // on the heap: stays put when the pointer moves
    pending->prediction =
        std::async(std::launch::async, [this, raw] { return depth_source_.predict(*raw, undistorter_); });
    pending_ = std::move(pending);  // only once the thread runs (std::async may throw)
    return false;
  }
  return completeKeyframe(frame, image_proc, T_w_c, std::move(pyramid), depth_source_.predict(frame, undistorter_),
                          how);
}

bool Odometry::completePending(bool wait) {
  if (!pending_) return false;
  if (!wait && pending_->prediction.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
  std::unique_ptr<PendingKeyframe> p = std::move(pending_);
  // Made from a tracked frame of the active key-frame (pending ones are never made while lost).
  NewKeyframe how;
  how.depth_reference = active_.get();
  how.parent_id = active_ ? active_->id : -1;
  return completeKeyframe(p->raw, p->image_proc, p->T_w_c, std::move(p->pyramid), p->prediction.get(), how);
}

bool Odometry::completeKeyframe(const data::Frame& frame, const cv::Mat& image_proc, const geometry::SE3& T_w_c,
                                std::unique_ptr<image::Pyramid> pyramid, KeyframeDepthSource::Prediction prediction,
                                const NewKeyframe& how) {
  cv::Mat depth, var;
  KeyframeDepthRequest request{frame, undistorter_, image_proc, T_w_c, nullptr, nullptr, geometry::SE3()};
  cv::Mat previous_var;
  if (how.depth_reference) {
    previous_var = depthVariance(*how.depth_reference);
    request.previous_depth_m = &how.depth_reference->depth_m;
    request.previous_var_m2 = &previous_var;
    request.T_w_previous = how.depth_reference->T_w_kf;
    if (how.depth_reference->pyramid) {
      request.image = &pyramid->level(0);
      request.previous_image = &how.depth_reference->pyramid->level(0);
    }
  }
  if (!depth_source_.complete(request, std::move(prediction), depth, var)) {
    ++stats_.keyframe_depth_failures;
    return false;
  }
  auto kf = std::make_shared<Keyframe>();
  kf->reference.build(*pyramid, undistorter_.output(), depth, var, settings_.selection);
  if (kf->reference.level(0).size() < 50) {
    ++stats_.keyframe_depth_failures;
    return false;
  }
  kf->id = next_keyframe_id_++;
  kf->parent_id = how.parent_id;
  kf->link = how.link;
  kf->frame_index = frame.index;
  kf->T_w_kf = T_w_c;
  kf->depth_m = depth;
  kf->depth_var_m2 = var;
  kf->pyramid = std::move(pyramid);
  kf->timestamp_s = frame.timestamp_s;
  undistorter_.apply(frame.image_bgr, kf->image_bgr);
  {
    cv::Mat gray;
    cv::cvtColor(frame.image_bgr, gray, cv::COLOR_BGR2GRAY);
    detail_undistorter_.apply(gray, kf->gray8_detail);
  }
  kf->network_depth_m = depth_source_.networkDepth();
  if (settings_.recovery.relocalisation)
    relocaliser_.add(kf->id, relocaliser_.extract(image_proc, depth, undistorter_.output()));
  keyframes_[kf->id] = kf;
  demoteActive();
  active_ = kf;
  ++stats_.keyframes;
  reportKeyframe(*kf, false);
  return true;
}

void Odometry::reportLeft(Keyframe& kf) {
  // One without its pyramid (a retired or loaded key-frame made active again) was not refined since its last
  // report: its depth is what the sinks have.
  if (kf.pyramid) reportKeyframe(kf, true);
}

void Odometry::demoteActive() {
  if (!active_) return;
  reportLeft(*active_);
  active_->occlusion = {};  // what covered it then is not where it is when the key-frame is used again
  recent_.push_front(active_);
  while (static_cast<int>(recent_.size()) > settings_.recovery_keyframes) {
    retire(*recent_.back());
    recent_.pop_back();
  }
}

bool Odometry::reuseKeyframe(const geometry::SE3& T_w_c, double typical_rms, int frame_index,
                             publish::FrameReport& report) {
  const tracking::KeyframePolicy& policy = settings_.keyframes;
  if (!(policy.reuse_within > 0)) return false;
  // The nearest key-frames by pose, each within reuse_within of both limits.
  std::vector<std::pair<double, Keyframe*>> near;
  for (const auto& [id, kf] : keyframes_) {
    if (kf == active_) continue;
    const auto [t, r] = policy.spacings(kf->T_w_kf.inverse() * T_w_c, kf->reference.meanDepth());
    if (t <= policy.reuse_within && r <= policy.reuse_within) near.push_back({t + r, kf.get()});
  }
  if (near.empty()) return false;
  constexpr std::size_t kTried = 2;  // each is one more alignment in this frame
  std::partial_sort(near.begin(), near.begin() + static_cast<long>(std::min(kTried, near.size())), near.end(),
                    [](const auto& a, const auto& b) { return a.first < b.first; });
  for (std::size_t i = 0; i < std::min(kTried, near.size()); ++i) {
    Keyframe& kf = *near[i].second;
    // Fresh brightness: the old key-frame's exposure is its own.
    tracking::TrackingResult r =
        tracker_.track(kf.reference, *current_, T_w_c.inverse() * kf.T_w_kf, 0, 0, static_cast<float>(typical_rms));
    believe(kf, r, -1);
    if (!r.ok ||
        policy.reason(r.T_cur_ref, kf.reference.meanDepth(), r.inside_share, r.residual_rms, typical_rms) != nullptr)
      continue;
    report.reused_from_keyframe_id = active_->id;
    report.T_from_c = active_->T_w_kf.inverse() * T_w_c;
    const std::shared_ptr<Keyframe> next = keyframes_.at(kf.id);
    const auto in_recent = std::find(recent_.begin(), recent_.end(), next);
    if (in_recent != recent_.end()) recent_.erase(in_recent);
    demoteActive();
    active_ = next;
    const geometry::SE3 T_w_c_reused = kf.T_w_kf * r.T_cur_ref.inverse();
    spdlog::debug("frame {}: key-frame {} is near ({:.2f} of the limits); tracked against it again, {:.3f} mean "
                  "depths from the active key-frame's pose", frame_index, kf.id, near[i].first,
                  (T_w_c.inverse() * T_w_c_reused).translation().norm() / std::max(1e-6, kf.reference.meanDepth()));
    ++stats_.keyframe_reuses;
    // The pose in the old key-frame's frame is this frame's pose; the velocity stays the one measured.
    report.T_w_c = T_w_c_reused;
    report.keyframe_id = kf.id;
    report.usable_share = r.usable_share;
    report.residual_rms = r.residual_rms;
    T_w_last_ = T_w_c_reused;
    a_last_ = r.brightness_a;
    b_last_ = r.brightness_b;
    return true;
  }
  return false;
}

void Odometry::retire(Keyframe& kf) {
  // Tracking needs its reference points, relocalisation and reuse its pose and depth (the variance for the
  // depth of the key-frames made from it: eq. 7-9, where half floats' 0.05% in sigma is far below its own
  // uncertainty); the rest was reported.
  kf.pyramid.reset();
  kf.image_bgr.release();
  kf.gray8_detail.release();
  kf.network_depth_m.release();
  if (!kf.depth_var_m2.empty()) {
    cv::Mat sigma;
    cv::sqrt(cv::max(kf.depth_var_m2, 0.0f), sigma);
    sigma.convertTo(kf.depth_sigma_f16, CV_16F);
    kf.depth_var_m2.release();
  }
}

cv::Mat Odometry::depthVariance(const Keyframe& kf) {
  if (!kf.depth_var_m2.empty() || kf.depth_sigma_f16.empty()) return kf.depth_var_m2;
  cv::Mat sigma;
  kf.depth_sigma_f16.convertTo(sigma, CV_32F);
  return sigma.mul(sigma);
}

void Odometry::reportKeyframe(Keyframe& kf, bool final) {
  publish::KeyframeReport report;
  report.id = kf.id;
  report.parent_id = kf.parent_id;
  report.parent_link = kf.link;
  report.final = final;
  report.frame_index = kf.frame_index;
  report.timestamp_s = kf.timestamp_s;
  report.T_w_kf = kf.T_w_kf;
  // Final: the maps themselves, which the sinks keep and refineKeyframe copies before it changes them again
  // (one buffer for the run's every stage). Else copies: the active key-frame's maps are refined at once.
  if (final) {
    report.depth_m = kf.depth_m;
    report.depth_var_m2 = kf.depth_var_m2;
    kf.maps_shared = true;
  } else {
    report.depth_m = kf.depth_m.clone();
    report.depth_var_m2 = kf.depth_var_m2.clone();
  }
  report.network_depth_m = kf.network_depth_m;
  report.image_bgr = kf.image_bgr;
  report.gray8_detail = kf.gray8_detail;
  sink_.onKeyframe(report);
}

void Odometry::finish() {
  completePending(true);
  if (active_) reportLeft(*active_);
}

Odometry::~Odometry() {
  // A prediction still running uses this object's depth source and undistorter: wait for it.
  if (pending_ && pending_->prediction.valid()) pending_->prediction.wait();
}

void Odometry::refineKeyframe(const geometry::SE3& T_cur_kf) {
  Keyframe& kf = *active_;
  // Not a retired or loaded key-frame made active again: its image is gone, its depth final.
  if (!kf.pyramid || kf.depth_m.empty() || kf.depth_var_m2.empty()) return;
  depth::StereoSettings st;
  st.stride = settings_.refinement.stride;
  st.image_noise_sigma = settings_.tracker.image_noise_sigma;
  const depth::StereoResult r =
      depth::epipolarStereo(kf.pyramid->level(0).intensity, kf.depth_m, kf.depth_var_m2, current_->level(0).intensity,
                            undistorter_.output(), T_cur_kf, st, stereo_depth_, stereo_var_);
  if (!r.baseline_ok || r.estimated == 0) return;  // pure rotation: the key-frame keeps its depth
  if (kf.maps_shared) {  // the sinks' copy of its last report stays as it was
    kf.depth_m = kf.depth_m.clone();
    kf.depth_var_m2 = kf.depth_var_m2.clone();
    kf.maps_shared = false;
  }
  // Eq. 10-11.
  depth::fuseDepth(kf.depth_m, kf.depth_var_m2, stereo_depth_, stereo_var_);
  ++stats_.refined_frames;
  stats_.refined_pixels += r.estimated;
  if (++kf.refinements_since_rebuild >= settings_.refinement.rebuild_every) {
    kf.reference.build(*kf.pyramid, undistorter_.output(), kf.depth_m, kf.depth_var_m2, settings_.selection);
    kf.refinements_since_rebuild = 0;
  }
}

void Odometry::startInMap(const data::Frame& frame, const geometry::SE3& T_w_pred, publish::FrameReport& report) {
  // A loaded map: the camera is somewhere in it. Lost until relocalised; after the re-initialisation time
  // a map of its own starts (loosely tied to the loaded one) and a later relocalisation joins them.
  const auto t0 = std::chrono::steady_clock::now();
  const auto ms = [&] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  image_proc_.copyTo(previous_image_);
  if (relocalise(frame, report)) {
    report.align_ms = ms();
    have_last_ = true;
    return;
  }
  report.align_ms = ms();
  if (frames_since_tracked_ + 1 < settings_.recovery.reinit_after_frames) {
    ++frames_since_tracked_;
    report.failure = "not yet relocalised in the loaded map";
    return;
  }
  NewKeyframe how;
  how.parent_id = map_newest_id_;
  how.link = publish::ParentLink::Reinitialised;
  how.background = false;
  if (!makeKeyframe(frame, image_proc_, T_w_pred, how)) {
    report.failure = "no usable depth for a key-frame";
    return;
  }
  spdlog::debug("frame {}: not relocalised in the loaded map; mapping on from key-frame {}", frame.index, active_->id);
  ++stats_.reinitialisations;
  report.reinitialised = true;
  report.new_keyframe = true;
  report.keyframe_id = active_->id;
  report.failure = "not relocalised in the loaded map; re-initialised here";
  T_w_last_ = T_w_pred;
  T_last_prev_ = geometry::SE3();
  have_last_ = true;
  frames_since_tracked_ = 0;
  last_tracked_timestamp_s_ = frame.timestamp_s;
}

publish::FrameReport Odometry::process(const data::Frame& frame) {
  const auto start = std::chrono::steady_clock::now();
  ++stats_.frames;
  publish::FrameReport report;
  report.index = frame.index;
  report.timestamp_s = frame.timestamp_s;
  const geometry::SE3 T_w_pred = have_last_ ? T_w_last_ * T_last_prev_ : T_w_initial_;
  report.T_w_c = T_w_pred;
  auto finish = [&](publish::FrameReport& r) -> publish::FrameReport {
    r.tracking_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!r.tracked) ++stats_.lost_frames;
    sink_.onFrame(r);
    return r;
  };

  const auto& in_cam = undistorter_.input();
  if (frame.image_bgr.empty() || frame.image_bgr.cols != in_cam.width() || frame.image_bgr.rows != in_cam.height()) {
    report.failure = "frame size differs from the camera";
    return finish(report);
  }
  using Clock = std::chrono::steady_clock;
  auto ms_since = [](Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };
  cv::cvtColor(frame.image_bgr, gray_, cv::COLOR_BGR2GRAY);
  undistorter_.apply(gray_, image_proc_);
  report.preprocess_ms = ms_since(start);
  cv::Scalar mean, stddev;
  cv::meanStdDev(image_proc_, mean, stddev);
  if (stddev[0] < 2.0) {
    report.failure = mean[0] < 128 ? "image is black (no content)" : "image is saturated (no content)";
    return finish(report);
  }
  auto t0 = Clock::now();
  current_->build(image_proc_);
  if (settings_.track_frame_depth && settings_.tracker.depth_residual && !frame.depth_m.empty()) {
    // Nearest neighbour: interpolating depth would invent surfaces between foreground and background.
    undistorter_.apply(frame.depth_m, depth_proc_, cv::INTER_NEAREST);
    current_->buildDepth(depth_proc_, settings_.selection.max_depth_jump);
  } else if (current_->hasDepth()) {
    current_->clearDepth();
  }
  report.pyramid_ms = ms_since(t0);

  if (!active_ && map_newest_id_ >= 0) {
    startInMap(frame, T_w_pred, report);
    return finish(report);
  }
  if (!active_) {
    t0 = Clock::now();
    const bool made = makeKeyframe(frame, image_proc_, T_w_pred, NewKeyframe{});
    report.keyframe_ms = ms_since(t0);
    if (!made) {
      report.failure = "no usable depth for the first key-frame";
      return finish(report);
    }
    report.tracked = true;
    report.new_keyframe = true;
    report.keyframe_id = active_->id;
    report.usable_share = 1.0f;
    T_w_last_ = T_w_pred;
    T_last_prev_ = geometry::SE3();
    have_last_ = true;
    last_tracked_timestamp_s_ = frame.timestamp_s;
    image_proc_.copyTo(previous_image_);
    return finish(report);
  }

  // The same capture again (a camera or a recording that repeats frames): tracked, it gives the last pose
  // again (zero motion), but its residual is no sample of the residuals to come: a repeat of the key-frame's
  // own image has none at all, and the relative test against it would refuse every real frame after it.
  const bool duplicate =
      previous_image_.size() == image_proc_.size() &&
      cv::norm(image_proc_, previous_image_, cv::NORM_INF) <=
          settings_.recovery.duplicate_max_difference * settings_.tracker.image_noise_sigma;
  image_proc_.copyTo(previous_image_);
  report.duplicate = duplicate;
  stats_.duplicate_frames += duplicate;

  bool keyframe_changed = false;
  if (pending_) {
    // A key-frame whose depth has arrived becomes the active one before this frame is tracked.
    t0 = Clock::now();
    // Waited for once the camera (as the velocity predicts it) has moved a share of a key-frame spacing past
    // it: however fast the camera, the new key-frame becomes active near where it was made, and the old one
    // is not tracked against from further than the spacing the key-frames are made at.
    const auto [t, r] =
        settings_.keyframes.spacings(pending_->T_w_c.inverse() * T_w_pred, active_->reference.meanDepth());
    const bool moved_on = settings_.max_pending_spacing > 0 && std::max(t, r) > settings_.max_pending_spacing;
    if (completePending(++pending_->frames_since > settings_.max_pending_frames || moved_on)) {
      keyframe_changed = true;
      a_last_ = b_last_ = 0;  // the brightness model is relative to the key-frame
    }
    report.keyframe_ms = ms_since(t0);
  }
  auto attempt = [&](const Keyframe& kf, const geometry::SE3& T_w_init) {
    tracking::TrackingResult r =
        tracker_.track(kf.reference, *current_, T_w_init.inverse() * kf.T_w_kf, a_last_, b_last_, typical_rms_, 0,
                       false, &kf.occlusion);
    believe(kf, r, frame.index);
    return r;
  };
  t0 = Clock::now();
  tracking::TrackingResult result = attempt(*active_, T_w_pred);
  if (!result.ok) result = attempt(*active_, T_w_last_);  // the constant-velocity guess may be what failed
  if (!result.ok && pending_) {
    // The key-frame being made is nearer than the active one (that is why it was started): wait for it
    // rather than lose the frame against a key-frame the camera is leaving.
    const auto t_wait = Clock::now();
    if (completePending(true)) {
      keyframe_changed = true;
      a_last_ = b_last_ = 0;
      result = attempt(*active_, T_w_pred);
      if (!result.ok) result = attempt(*active_, T_w_last_);
    }
    report.keyframe_ms += ms_since(t_wait);
  }
  if (!result.ok && settings_.recovery.motion_hypotheses) {
    tracking::TrackingResult r = trackHypotheses(*active_);
    if (r.ok) ++stats_.hypothesis_recoveries;
    if (r.ok || r.usable_share > result.usable_share) result = r;
  }
  // While lost, the best estimate of the pose: an alignment that held geometrically (enough of the key-frame
  // fits) but failed a residual test is nearer the truth than the last tracked pose. Not one refused as
  // implausible motion (a fit that jumped tens of degrees: a re-initialisation there starts a map turned by
  // as much), nor one that diverged.
  if (result.failedOnResidual() && result.usable_share >= settings_.tracker.min_usable_share)
    T_w_best_lost_ = active_->T_w_kf * result.T_cur_ref.inverse();
  else if (!result.ok && frames_since_tracked_ == 0)
    T_w_best_lost_ = T_w_last_;
  if (!result.ok) {
    // Older key-frames, from the last pose and from the key-frame's own pose (the camera came back there).
    for (auto it = recent_.begin(); it != recent_.end(); ++it) {
      const std::shared_ptr<Keyframe> kf = *it;
      tracking::TrackingResult r = attempt(*kf, T_w_last_);
      if (!r.ok) r = attempt(*kf, kf->T_w_kf);
      if (r.ok) {
        spdlog::debug("frame {}: recovered against key-frame {}", frame.index, kf->id);
        // The failed key-frame stays available for later recoveries, in the recovered one's place.
        reportLeft(*active_);
        active_->occlusion = {};
        *it = active_;
        active_ = kf;
        result = r;
        ++stats_.recoveries;
        break;
      }
    }
  }
  if (!result.ok && !pending_) {
    if (relocalise(frame, report)) {
      report.align_ms = ms_since(t0);
      return finish(report);
    }
    const double lost_s = std::abs(frame.timestamp_s - last_tracked_timestamp_s_);
    if (frames_since_tracked_ + 1 >= settings_.recovery.reinit_after_frames ||
        lost_s >= settings_.recovery.reinit_after_s) {
      // Lost too long: map on from here. The new key-frame's depth cannot be brought to the old one's (the
      // pose between them is a guess); the depth source keeps the map's last scale.
      NewKeyframe how;
      how.parent_id = active_->id;
      how.link = publish::ParentLink::Reinitialised;
      how.background = false;
      const geometry::SE3 T_w_c = T_w_best_lost_;
      if (makeKeyframe(frame, image_proc_, T_w_c, how)) {
        spdlog::debug("frame {}: lost for {:.2f} s; re-initialised with key-frame {}", frame.index, lost_s, active_->id);
        ++stats_.reinitialisations;
        report.reinitialised = true;
        report.new_keyframe = true;
        report.keyframe_id = active_->id;
        report.T_w_c = T_w_c;
        report.failure = "lost; re-initialised here";
        T_w_last_ = T_w_c;
        T_last_prev_ = geometry::SE3();
        a_last_ = b_last_ = 0;
        typical_rms_ = 0;  // the new key-frame's residuals are its own
        frames_since_tracked_ = 0;
        last_tracked_timestamp_s_ = frame.timestamp_s;
        report.align_ms = ms_since(t0);
        return finish(report);
      }
    }
  }
  report.align_ms = ms_since(t0);
  report.iterations = result.iterations;
  report.keyframe_id = active_->id;
  report.usable_share = result.usable_share;
  report.residual_rms = result.residual_rms;
  if (!result.ok) {
    ++frames_since_tracked_;
    report.failure = result.failure;
    return finish(report);
  }
  frames_since_tracked_ = 0;
  last_tracked_timestamp_s_ = frame.timestamp_s;
  const geometry::SE3 T_w_c = active_->T_w_kf * result.T_cur_ref.inverse();
  report.T_w_c = T_w_c;
  report.tracked = true;
  T_last_prev_ = T_w_last_.inverse() * T_w_c;
  T_w_last_ = T_w_c;
  a_last_ = result.brightness_a;
  b_last_ = result.brightness_b;
  // Which of the key-frame's points stay outliers; a repeated frame is no new evidence.
  if (settings_.tracker.occlusion_frames > 0) {
    stats_.occluded_frames += active_->occlusion.maskedPoints() > 0;  // the mask this frame was tracked with
    if (!duplicate) tracker_.updateOcclusion(active_->reference, *current_, result, active_->occlusion);
  }
  // Slow running mean: blur and noise change over seconds, a wrong alignment jumps at once. The floor is
  // the tracker's: right after a key-frame residuals are tiny whatever the depth quality.
  const float rms_floor = 2.0f * settings_.tracker.image_noise_sigma;
  const float typical_before = std::max(typical_rms_, rms_floor);
  if (!duplicate)
    typical_rms_ = typical_rms_ == 0 ? result.residual_rms : 0.95f * typical_rms_ + 0.05f * result.residual_rms;
  // Refinement first: this frame's pyramid is current_ until a key-frame is made of it. Not from a frame
  // whose residual has grown (its pose is suspect): its stereo would go into this key-frame and, by eq. 7-9,
  // into the next.
  if (settings_.refinement.enabled &&
      !(typical_rms_ > 0 && result.residual_rms > settings_.keyframes.max_residual_growth * typical_before)) {
    t0 = Clock::now();
    refineKeyframe(result.T_cur_ref);
    report.refine_ms = ms_since(t0);
  }
  const char* why_keyframe = pending_ || keyframe_changed
                                 ? nullptr
                                 : settings_.keyframes.reason(result.T_cur_ref, active_->reference.meanDepth(),
                                                              result.inside_share, result.residual_rms, typical_before);
  if (why_keyframe) {
    spdlog::debug("frame {}: a key-frame is due ({}; residual rms {:.1f}, typical {:.1f} with its floor, overlap "
                  "{:.2f})",
                  frame.index, why_keyframe, result.residual_rms, typical_before, result.inside_share);
    t0 = Clock::now();
    if (reuseKeyframe(T_w_c, typical_before, frame.index, report)) {
      report.keyframe_ms += ms_since(t0);
      return finish(report);
    }
    NewKeyframe how;
    how.depth_reference = active_.get();
    how.parent_id = active_->id;
    const bool made = makeKeyframe(frame, image_proc_, T_w_c, how);
    report.keyframe_ms += ms_since(t0);
    if (made) {
      report.new_keyframe = true;
      report.keyframe_id = active_->id;
      // The new key-frame is the reference of the brightness model from now on.
      a_last_ = b_last_ = 0;
    }
  }
  return finish(report);
}

void Odometry::believe(const Keyframe& kf, tracking::TrackingResult& r, int frame_index) const {
  // Converged, but possibly on the wrong place (a wrong depth map or repeated structure can fit the image
  // elsewhere with a low residual): not further than the camera can have moved since its last tracked pose.
  if (!r.ok) return;
  const geometry::SE3 T_last_c = T_w_last_.inverse() * (kf.T_w_kf * r.T_cur_ref.inverse());
  const double frames = frames_since_tracked_ + 1.0;
  const double moved = T_last_c.translation().norm() / std::max(1e-6, kf.reference.meanDepth());
  const double turned = T_last_c.so3().log().norm() * 180.0 / 3.14159265358979323846;
  if (moved <= settings_.max_translation_per_frame * frames && turned <= settings_.max_rotation_deg_per_frame * frames)
    return;
  if (frame_index >= 0)
    spdlog::debug("frame {}: tracking against key-frame {} moved {:.2f} mean depths and {:.1f} deg from the last "
                  "pose in {} frame(s); not believed", frame_index, kf.id, moved, turned, frames);
  r.ok = false;
  r.failure = "implausible motion";
}

tracking::TrackingResult Odometry::trackHypotheses(const Keyframe& kf) {
  const tracking::ReferenceFrame& ref = kf.reference;
  const int coarsest = std::min(ref.numLevels(), current_->numLevels()) - 1;
  // Frames since the last tracked pose: the velocity's guess is that many steps of it.
  const double n = frames_since_tracked_ + 1.0;
  const geometry::SE3::Tangent xi = T_last_prev_.log();
  std::vector<geometry::SE3> guesses;  // T_w_c
  for (const double s : {1.0, 0.5, 2.0, 0.0}) guesses.push_back(T_w_last_ * geometry::SE3::exp(s * n * xi));
  const double angle = settings_.recovery.hypothesis_rotation_deg * 3.14159265358979323846 / 180.0;
  for (int axis = 0; axis < 3; ++axis)
    for (const double sign : {1.0, -1.0}) {
      Eigen::Vector3d w = Eigen::Vector3d::Zero();
      w[axis] = sign * angle;
      guesses.push_back(guesses.front() * geometry::SE3(geometry::SO3::exp(w), Eigen::Vector3d::Zero()));
    }
  // Each at the coarsest level: rotation first (a fast turn is what breaks the velocity's guess most), then
  // all six; ranked by the share of the key-frame's points that fit (what is inside and agrees).
  struct Scored {
    tracking::TrackingResult coarse;
    float score;
  };
  std::vector<Scored> scored;
  for (const geometry::SE3& T_w_c : guesses) {
    const geometry::SE3 T_c_kf = T_w_c.inverse() * kf.T_w_kf;
    const tracking::TrackingResult r1 = tracker_.track(ref, *current_, T_c_kf, a_last_, b_last_, 0, coarsest, true,
                                                       &kf.occlusion);
    const tracking::TrackingResult r2 =
        tracker_.track(ref, *current_, r1.T_cur_ref, r1.brightness_a, r1.brightness_b, 0, coarsest, false,
                       &kf.occlusion);
    scored.push_back({r2, r2.usable_share});
  }
  // Ranked through indices: libstdc++'s stable_sort moves the elements through a temporary buffer that
  // ignores over-alignment, and a TrackingResult holds Eigen types aligned to 32 bytes under AVX (a
  // misaligned vector store, SIGSEGV, on an AVX-512 machine).
  std::vector<std::size_t> order(scored.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return scored[a].score > scored[b].score; });
  tracking::TrackingResult best;
  for (int i = 0; i < std::min<int>(settings_.recovery.hypotheses_tracked, static_cast<int>(scored.size())); ++i) {
    const tracking::TrackingResult& c = scored[order[static_cast<size_t>(i)]].coarse;
    tracking::TrackingResult r =
        tracker_.track(ref, *current_, c.T_cur_ref, c.brightness_a, c.brightness_b, typical_rms_, 0, false,
                       &kf.occlusion);
    believe(kf, r, -1);
    if (r.ok) return r;
    if (i == 0 || r.usable_share > best.usable_share) best = r;
  }
  return best;
}

bool Odometry::relocalise(const data::Frame& frame, publish::FrameReport& report) {
  if (!settings_.recovery.relocalisation || relocaliser_.size() == 0) return false;
  const camera::PinholeCamera& cam = undistorter_.output();
  const loop::LoopDetector::Features features = relocaliser_.extract(image_proc_, no_depth_, cam);
  for (const loop::FeatureMatches& m : relocaliser_.query(features, cam, std::numeric_limits<int>::max())) {
    const auto found = keyframes_.find(m.pose.id);
    if (found == keyframes_.end()) continue;
    const std::shared_ptr<Keyframe> kf = found->second;
    // Direct alignment from the features' pose, fresh (no residual history: this is another place).
    const tracking::TrackingResult r = tracker_.track(kf->reference, *current_, m.pose.T_query_candidate);
    if (!r.ok) continue;
    // Two measurements of one pose, from different evidence: believed where they agree.
    const geometry::SE3 D = m.pose.T_query_candidate.inverse() * r.T_cur_ref;
    const double moved = D.translation().norm() / std::max(1e-6, kf->reference.meanDepth());
    const double turned = D.so3().log().norm() * 180.0 / 3.14159265358979323846;
    if (moved > settings_.recovery.relocalise_max_translation || turned > settings_.recovery.relocalise_max_rotation_deg) {
      spdlog::debug("frame {}: relocalisation against key-frame {}: features and alignment disagree by {:.2f} mean "
                    "depths, {:.1f} deg", frame.index, kf->id, moved, turned);
      continue;
    }
    const geometry::SE3 T_w_c = kf->T_w_kf * r.T_cur_ref.inverse();
    NewKeyframe how;
    how.depth_reference = kf.get();
    how.parent_id = kf->id;
    how.link = publish::ParentLink::Relocalised;
    how.background = false;
    if (!makeKeyframe(frame, image_proc_, T_w_c, how)) return false;
    spdlog::debug("frame {}: relocalised against key-frame {} ({} inliers)", frame.index, kf->id, m.pose.inliers);
    ++stats_.relocalisations;
    report.relocalised = true;
    report.tracked = true;
    report.new_keyframe = true;
    report.keyframe_id = active_->id;
    report.T_w_c = T_w_c;
    report.usable_share = r.usable_share;
    report.residual_rms = r.residual_rms;
    T_w_last_ = T_w_c;
    T_last_prev_ = geometry::SE3();
    a_last_ = b_last_ = 0;
    typical_rms_ = 0;
    frames_since_tracked_ = 0;
    last_tracked_timestamp_s_ = frame.timestamp_s;
    return true;
  }
  return false;
}

}  // namespace cnnslam::system
