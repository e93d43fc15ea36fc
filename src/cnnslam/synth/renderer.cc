#include "cnnslam/synth/renderer.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "cnnslam/util/error.h"

namespace cnnslam::synth {

namespace {

void renderImpl(const Scene& scene, const camera::PinholeCamera& cam, const geometry::SE3& T_w_c, int n,
                cv::Mat* bgr8, cv::Mat* bgr_f, cv::Mat* depth, cv::Mat* ids) {
  if (n < 1 || n > 8) throw Error("synth: supersample must be in 1..8, got " + std::to_string(n));
  const int w = cam.width(), h = cam.height();
  if (bgr8) bgr8->create(h, w, CV_8UC3);
  if (bgr_f) bgr_f->create(h, w, CV_32FC3);
  if (depth) depth->create(h, w, CV_32FC1);
  if (ids) ids->create(h, w, CV_32SC1);

  const Eigen::Matrix3d R = T_w_c.rotationMatrix();
  const Eigen::Vector3d origin = T_w_c.translation();
  // World ray direction of pixel (u, v): R * ((u - cx) / fx, (v - cy) / fy, 1), linear in u and v. Its camera z
  // is 1, so the ray parameter of a hit is its z-depth.
  const Eigen::Vector3d du = R.col(0) / cam.fx();
  const Eigen::Vector3d dv = R.col(1) / cam.fy();
  const Eigen::Vector3d d0 = R.col(2) - cam.cx() * du - cam.cy() * dv;
  const bool want_colour = bgr8 || bgr_f;
  const float inv_samples = 1.0f / static_cast<float>(n * n);

  tbb::parallel_for(tbb::blocked_range<int>(0, h, 4), [&](const tbb::blocked_range<int>& rows) {
    Hit hit;
    for (int v = rows.begin(); v != rows.end(); ++v) {
      auto* row8 = bgr8 ? bgr8->ptr<cv::Vec3b>(v) : nullptr;
      auto* rowf = bgr_f ? bgr_f->ptr<cv::Vec3f>(v) : nullptr;
      auto* rowd = depth ? depth->ptr<float>(v) : nullptr;
      auto* rowi = ids ? ids->ptr<int>(v) : nullptr;
      for (int u = 0; u < w; ++u) {
        if (rowd || rowi) {
          const Eigen::Vector3d dir = d0 + u * du + v * dv;
          const bool ok = scene.intersectGeometry(origin, dir, hit);
          if (rowd) rowd[u] = ok ? static_cast<float>(hit.t) : 0.0f;
          if (rowi) rowi[u] = ok ? hit.surface_id : -1;
        }
        if (!want_colour) continue;
        Eigen::Vector3f sum = Eigen::Vector3f::Zero();
        for (int j = 0; j < n; ++j) {
          const double sv = v + (j + 0.5) / n - 0.5;
          for (int i = 0; i < n; ++i) {
            const double su = u + (i + 0.5) / n - 0.5;
            const Eigen::Vector3d dir = d0 + su * du + sv * dv;
            if (scene.intersect(origin, dir, hit)) sum += hit.rgb;
          }
        }
        const Eigen::Vector3f rgb = sum * (255.0f * inv_samples);
        if (rowf) rowf[u] = cv::Vec3f(rgb.z(), rgb.y(), rgb.x());
        if (row8)
          row8[u] = cv::Vec3b(cv::saturate_cast<uchar>(rgb.z()), cv::saturate_cast<uchar>(rgb.y()),
                              cv::saturate_cast<uchar>(rgb.x()));
      }
    }
  });
}

}  // namespace

RenderOutput render(const Scene& scene, const camera::PinholeCamera& camera, const geometry::SE3& T_w_c,
                    const RenderOptions& options) {
  RenderOutput out;
  renderImpl(scene, camera, T_w_c, options.supersample, &out.bgr, options.float_colour ? &out.bgr_f : nullptr,
             &out.depth_m, options.surface_ids ? &out.surface_id : nullptr);
  return out;
}

cv::Mat renderColourF(const Scene& scene, const camera::PinholeCamera& camera, const geometry::SE3& T_w_c,
                      int supersample) {
  cv::Mat out;
  renderImpl(scene, camera, T_w_c, supersample, nullptr, &out, nullptr, nullptr);
  return out;
}

cv::Mat renderDepth(const Scene& scene, const camera::PinholeCamera& camera, const geometry::SE3& T_w_c,
                    cv::Mat* surface_id) {
  cv::Mat out;
  renderImpl(scene, camera, T_w_c, 1, nullptr, nullptr, &out, surface_id);
  return out;
}

}  // namespace cnnslam::synth
