#include "cnnslam/tracking/reference_frame.h"

#include <algorithm>
#include <cmath>

#include "cnnslam/util/error.h"

namespace cnnslam::tracking {

LevelIntrinsics levelIntrinsics(const camera::PinholeCamera& camera, int level) {
  return {static_cast<float>(image::levelFocal(camera.fx(), level)),
          static_cast<float>(image::levelFocal(camera.fy(), level)),
          static_cast<float>(image::levelPrincipal(camera.cx(), level)),
          static_cast<float>(image::levelPrincipal(camera.cy(), level)), camera.width() >> level,
          camera.height() >> level};
}

void LevelPoints::clear() {
  p_ref.clear();
  intensity.clear();
  inv_depth_var.clear();
  uv.clear();
}

size_t ReferenceFrame::totalPoints() const {
  size_t n = 0;
  for (const auto& l : levels_) n += l.size();
  return n;
}

namespace {
// 2x2 reduction of depth and variance that refuses to average across a depth edge: a coarse pixel whose
// footprint spans more than `max_jump` relative depth is unknown rather than a blend of two surfaces.
void reduceDepth(const cv::Mat& depth, const cv::Mat& var, cv::Mat& out_depth, cv::Mat& out_var, int w, int h,
                 float max_jump) {
  out_depth.create(h, w, CV_32F);
  out_var.create(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    const float* d0 = depth.ptr<float>(2 * y);
    const float* d1 = depth.ptr<float>(2 * y + 1);
    const float* v0 = var.ptr<float>(2 * y);
    const float* v1 = var.ptr<float>(2 * y + 1);
    float* od = out_depth.ptr<float>(y);
    float* ov = out_var.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const float ds[4] = {d0[2 * x], d0[2 * x + 1], d1[2 * x], d1[2 * x + 1]};
      const float vs[4] = {v0[2 * x], v0[2 * x + 1], v1[2 * x], v1[2 * x + 1]};
      float sum = 0, vsum = 0, lo = 1e30f, hi = 0;
      int n = 0;
      for (int k = 0; k < 4; ++k)
        if (ds[k] > 0) {
          sum += ds[k];
          vsum += vs[k];
          lo = std::min(lo, ds[k]);
          hi = std::max(hi, ds[k]);
          ++n;
        }
      if (n >= 2 && hi - lo <= max_jump * lo) {
        od[x] = sum / n;
        ov[x] = vsum / n;
      } else {
        od[x] = 0;
        ov[x] = 0;
      }
    }
  }
}
}  // namespace

void ReferenceFrame::build(const image::Pyramid& pyramid, const camera::PinholeCamera& camera, const cv::Mat& depth_m,
                           const cv::Mat& depth_var_m2, const SelectionSettings& settings) {
  if (depth_m.type() != CV_32FC1 || depth_m.cols != pyramid.width() || depth_m.rows != pyramid.height() ||
      camera.width() != pyramid.width() || camera.height() != pyramid.height())
    throw Error("reference frame: depth, camera and image sizes differ");
  camera_ = camera;
  levels_.resize(static_cast<size_t>(pyramid.numLevels()));

  depth_m.copyTo(depth_level_);
  // Non-finite or negative depth means unknown.
  for (int y = 0; y < depth_level_.rows; ++y) {
    float* d = depth_level_.ptr<float>(y);
    for (int x = 0; x < depth_level_.cols; ++x)
      if (!(std::isfinite(d[x]) && d[x] > 0)) d[x] = 0;
  }
  if (depth_var_m2.empty()) {
    // Default: 5% relative depth standard deviation (RGB-D-like); callers with real uncertainty pass it.
    var_level_.create(depth_level_.size(), CV_32F);
    for (int y = 0; y < depth_level_.rows; ++y) {
      const float* d = depth_level_.ptr<float>(y);
      float* v = var_level_.ptr<float>(y);
      for (int x = 0; x < depth_level_.cols; ++x) v[x] = 0.0025f * d[x] * d[x];
    }
  } else {
    depth_var_m2.copyTo(var_level_);
  }

  double depth_sum = 0;
  size_t depth_count = 0;
  for (int lvl = 0; lvl < pyramid.numLevels(); ++lvl) {
    const image::PyramidLevel& L = pyramid.level(lvl);
    if (lvl > 0) {
      reduceDepth(depth_level_, var_level_, next_depth_, next_var_, L.width, L.height, settings.max_depth_jump);
      std::swap(depth_level_, next_depth_);
      std::swap(var_level_, next_var_);
    }
    const LevelIntrinsics K = levelIntrinsics(camera, lvl);
    LevelPoints& pts = levels_[static_cast<size_t>(lvl)];
    pts.clear();
    const int target = std::max(settings.min_points, settings.max_points_level0 >> (2 * lvl));
    // Cells sized so that one point per cell reaches the target: the points spread over the image and no
    // strongly textured region takes them all.
    const int cell = std::max(2, static_cast<int>(std::sqrt(static_cast<double>(L.width) * L.height / target)));
    const float min_grad = settings.min_gradient;
    for (int cy0 = 1; cy0 < L.height - 1; cy0 += cell) {
      for (int cx0 = 1; cx0 < L.width - 1; cx0 += cell) {
        int best_x = -1, best_y = -1;
        float best_g = min_grad;
        for (int y = cy0; y < std::min(cy0 + cell, L.height - 1); ++y) {
          const float* g = L.grad_mag.ptr<float>(y);
          const float* d = depth_level_.ptr<float>(y);
          for (int x = cx0; x < std::min(cx0 + cell, L.width - 1); ++x)
            if (g[x] > best_g && d[x] > 0) {
              best_g = g[x];
              best_x = x;
              best_y = y;
            }
        }
        if (best_x < 0) continue;
        const float z = depth_level_.at<float>(best_y, best_x);
        const float var_z = var_level_.at<float>(best_y, best_x);
        pts.p_ref.emplace_back((best_x - K.cx) / K.fx * z, (best_y - K.cy) / K.fy * z, z);
        pts.intensity.push_back(L.intensity.at<float>(best_y, best_x));
        // var(1/z) = var(z) / z^4 to first order.
        pts.inv_depth_var.push_back(std::max(var_z, 1e-8f) / (z * z * z * z));
        pts.uv.emplace_back(static_cast<float>(best_x), static_cast<float>(best_y));
        if (lvl == 0) {
          depth_sum += z;
          ++depth_count;
        }
      }
    }
  }
  mean_depth_m_ = depth_count ? depth_sum / static_cast<double>(depth_count) : 0.0;
}

}  // namespace cnnslam::tracking
