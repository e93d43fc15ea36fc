#include "cnnslam/system/cnn_depth_source.h"

#include <spdlog/spdlog.h>

#include <opencv2/imgproc.hpp>

#include "cnnslam/depth/depth_warp.h"
#include "cnnslam/util/error.h"

namespace cnnslam::system {

KeyframeDepthSource::Prediction CnnDepthSource::predict(const data::Frame& raw,
                                                       const camera::Undistorter& to_processing) {
  Prediction p;
  try {
    cnn::DepthPrediction prediction;
    if (simulated_) {
      if (raw.depth_m.empty()) throw Error(raw.image_path + ": the simulated network needs the frame's exact depth");
      cv::Mat exact;
      to_processing.apply(raw.depth_m, exact, cv::INTER_NEAREST);
      const camera::PinholeCamera& cam = to_processing.output();
      prediction = simulated_->predict(exact, raw.index, &cam, raw.T_w_c_gt ? &*raw.T_w_c_gt : nullptr);
    } else {
      cv::Mat bgr;
      to_processing.apply(raw.image_bgr, bgr);
      prediction = predictor_->predict(bgr, to_processing.output());
    }
    p.depth_m = prediction.depth_m;
    p.metric = prediction.metric;
  } catch (const Error& e) {
    p.error = e.what();
  }
  return p;
}

bool CnnDepthSource::complete(const KeyframeDepthRequest& request, Prediction prediction, cv::Mat& depth_m,
                              cv::Mat& depth_var_m2) {
  network_depth_m_.release();
  if (prediction.depth_m.empty()) {
    spdlog::warn("key-frame at frame {}: depth network failed: {}", request.raw.index, prediction.error);
    return false;
  }
  depth_m = prediction.depth_m;

  // The nearest key-frame's depth seen from the new one: the scale reference (relative networks), the
  // consistency check of eq. 6 and, where the images agree if image_check is on, what eq. 7-9 fuse.
  cv::Mat warped, warped_var, to_fuse_m, to_fuse_var_m2;
  if (request.previous_depth_m && !request.previous_depth_m->empty()) {
    const geometry::SE3 T_new_prev = request.T_w_c.inverse() * request.T_w_previous;
    depth::warpDepth(*request.previous_depth_m, request.previous_var_m2 ? *request.previous_var_m2 : cv::Mat(),
                     request.to_processing.output(), T_new_prev, warped, warped_var, settings_.sigma_p2);
    to_fuse_m = warped;
    to_fuse_var_m2 = warped_var;
    if (settings_.image_check && request.image && request.previous_image) {
      to_fuse_m = warped.clone();
      to_fuse_var_m2 = warped_var.clone();
      const int dropped = depth::dropChangedPixels(to_fuse_m, to_fuse_var_m2, request.to_processing.output(),
                                                   T_new_prev.inverse(), request.previous_image->intensity,
                                                   request.image->intensity, request.image->grad_mag);
      spdlog::debug("key-frame at frame {}: {} propagated pixels not fused where the images disagree",
                    request.raw.index, dropped);
    }
  }
  // A relative prediction is brought to the map by its median ratio to the neighbour's depth; where there is
  // no neighbour in view (the first key-frame, or one made after tracking was lost) the last fit is still the
  // best estimate of the map's units per network unit (1, the network's nominal scale, before any fit).
  last_scale_ = 1.0;
  if (!prediction.metric) {
    last_scale_ = map_scale_;
    if (!warped.empty()) {
      const double s = depth::medianDepthRatio(warped, depth_m);
      if (s > 0) {
        last_scale_ = map_scale_ = s;
        spdlog::debug("key-frame at frame {}: scale fit {:.4f}", request.raw.index, s);
      } else {
        spdlog::warn("key-frame at frame {}: too little overlap with the previous key-frame to fix the depth "
                     "scale; keeping the last key-frame's ({:.3f})", request.raw.index, map_scale_);
      }
    }
    if (last_scale_ != 1.0) depth_m *= last_scale_;
  }

  network_depth_m_ = depth_m.clone();
  // Eq. 6: U = (D_k - D_kj warped)^2 where the neighbour sees the pixel; else the first-key-frame prior.
  depth_var_m2.create(depth_m.size(), CV_32F);
  const float prior = static_cast<float>(settings_.first_relative_sigma * settings_.first_relative_sigma);
  const float floor = static_cast<float>(settings_.min_relative_sigma * settings_.min_relative_sigma);
  int valid = 0;
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* d = depth_m.ptr<float>(y);
    const float* w = warped.empty() ? nullptr : warped.ptr<float>(y);
    float* u = depth_var_m2.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (!(d[x] > 0)) {
        u[x] = 0;
        continue;
      }
      ++valid;
      if (settings_.consistency_uncertainty && w && w[x] > 0) {
        const float diff = d[x] - w[x];
        u[x] = std::max(diff * diff, floor * d[x] * d[x]);
      } else {
        u[x] = prior * d[x] * d[x];
      }
    }
  }
  // Eq. 8-9 (the variance of the propagated depth scaled with the map scale is already in metres^2).
  if (settings_.propagate && !warped.empty() && !warped_var.empty())
    depth::fuseDepth(depth_m, depth_var_m2, to_fuse_m, to_fuse_var_m2);
  return valid > 100;
}

}  // namespace cnnslam::system
