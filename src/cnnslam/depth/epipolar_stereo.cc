#include "cnnslam/depth/epipolar_stereo.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "cnnslam/image/interpolation.h"

namespace cnnslam::depth {
namespace {

inline bool inside(const cv::Mat& img, float x, float y, float margin) {
  return x >= margin && y >= margin && x < img.cols - 1 - margin && y < img.rows - 1 - margin;
}

}  // namespace

StereoResult epipolarStereo(const cv::Mat& kf_gray, const cv::Mat& prior_depth_m, const cv::Mat& prior_var_m2,
                            const cv::Mat& cur_gray, const camera::PinholeCamera& camera, const geometry::SE3& T_cur_kf,
                            const StereoSettings& st, cv::Mat& depth_m, cv::Mat& var_m2) {
  CV_Assert(kf_gray.type() == CV_32FC1 && cur_gray.type() == CV_32FC1 && prior_depth_m.type() == CV_32FC1);
  StereoResult result;
  depth_m.create(kf_gray.size(), CV_32FC1);
  var_m2.create(kf_gray.size(), CV_32FC1);
  depth_m.setTo(0.0f);
  var_m2.setTo(0.0f);

  const Eigen::Matrix3d R = T_cur_kf.rotationMatrix();
  const Eigen::Vector3d t = T_cur_kf.translation();
  // The current camera's centre in the key-frame: its projection is the key-frame's epipole.
  const Eigen::Vector3d c_kf = -(R.transpose() * t);
  const double fx = camera.fx(), fy = camera.fy(), cx = camera.cx(), cy = camera.cy();
  const double mean_depth = cv::mean(prior_depth_m, prior_depth_m > 0)[0];
  if (!(mean_depth > 0) || t.norm() / mean_depth < st.min_baseline_ratio) return result;
  result.baseline_ok = true;

  const float sigma_i2 = st.image_noise_sigma * st.image_noise_sigma;
  const float* cur = cur_gray.ptr<float>();
  const int cur_stride = static_cast<int>(cur_gray.step1());
  // Rows are independent: split them over the cores (each stripe has its own scratch and counters).
  const int first_row = 3, rows = (kf_gray.rows - 6 + st.stride - 1) / st.stride;
  std::atomic<int> searched{0}, estimated{0};
  cv::parallel_for_(cv::Range(0, std::max(0, rows)), [&](const cv::Range& range) {
    int stripe_searched = 0, stripe_estimated = 0;
    std::vector<float> ssds;  // reused for every pixel of the stripe
    ssds.reserve(static_cast<size_t>(st.max_search_px) + 2);
    for (int row = range.start; row < range.end; ++row) {
      const int y = first_row + row * st.stride;
      for (int x = 3; x < kf_gray.cols - 3; x += st.stride) {
        const float d0 = prior_depth_m.at<float>(y, x);
        if (!(d0 > 0)) continue;
        const float u0 = prior_var_m2.at<float>(y, x);
        const double sigma = std::sqrt(std::max(u0, 1e-8f));

        // Epipolar direction in the key-frame through (x, y): away from the epipole (translation along it).
        Eigen::Vector2d l_kf(fx * c_kf.x() - c_kf.z() * (x - cx), fy * c_kf.y() - c_kf.z() * (y - cy));
        if (l_kf.norm() < 1e-9) continue;
        l_kf.normalize();
        // Gradient along that line: no estimate where the texture does not vary along it.
        const float gx = 0.5f * (kf_gray.at<float>(y, x + 1) - kf_gray.at<float>(y, x - 1));
        const float gy = 0.5f * (kf_gray.at<float>(y + 1, x) - kf_gray.at<float>(y - 1, x));
        const float g_along = static_cast<float>(std::abs(gx * l_kf.x() + gy * l_kf.y()));
        if (g_along < st.min_gradient_along_line) continue;

        // The 5 reference samples along the key-frame's line, and where they land in the current frame at a
        // depth d: their spacing and direction there follow the warp (scale change included).
        const Eigen::Vector3d ray((x - cx) / fx, (y - cy) / fy, 1.0);
        auto project = [&](const Eigen::Vector2d& uv_kf, double d, Eigen::Vector2d& out) {
          const Eigen::Vector3d p = R * (Eigen::Vector3d((uv_kf.x() - cx) / fx, (uv_kf.y() - cy) / fy, 1.0) * d) + t;
          if (p.z() <= 1e-3) return false;
          out = {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
          return true;
        };
        float ref[5];
        bool ok = true;
        for (int k = -2; k <= 2 && ok; ++k) {
          const double sx = x + k * l_kf.x(), sy = y + k * l_kf.y();
          ok = inside(kf_gray, static_cast<float>(sx), static_cast<float>(sy), 0);
          if (ok) ref[k + 2] = image::bilinearSample(kf_gray, static_cast<float>(sx), static_cast<float>(sy));
        }
        if (!ok) continue;

        // The search segment: the centre sample's projections at the ends of the prior's interval.
        const double d_near = std::max(0.05, d0 - 2 * sigma), d_far = d0 + 2 * sigma;
        Eigen::Vector2d p_near, p_far;
        if (!project({x, y}, d_near, p_near) || !project({x, y}, d_far, p_far)) continue;
        Eigen::Vector2d seg = p_far - p_near;
        double length = seg.norm();
        if (length < 1e-6) continue;
        const Eigen::Vector2d e = seg / length;
        if (length > st.max_search_px) {
          // Keep the part around the prior's own projection.
          Eigen::Vector2d p0;
          if (!project({x, y}, d0, p0)) continue;
          const double s0 = (p0 - p_near).dot(e);
          const double start = std::clamp(s0 - st.max_search_px / 2, 0.0, length - st.max_search_px);
          p_near += start * e;
          length = st.max_search_px;
        }
        // Offsets of the 5 samples around the centre in the current frame, from the warp at the prior depth.
        Eigen::Vector2d offsets[5];
        Eigen::Vector2d centre;
        if (!project({x, y}, d0, centre)) continue;
        for (int k = -2; k <= 2 && ok; ++k) {
          Eigen::Vector2d q = Eigen::Vector2d::Zero();
          ok = project({x + k * l_kf.x(), y + k * l_kf.y()}, d0, q);
          offsets[k + 2] = q - centre;
        }
        if (!ok) continue;
        ++stripe_searched;

        // SSD along the segment, one-pixel steps.
        const int steps = static_cast<int>(std::floor(length)) + 1;
        float best = 1e30f, second = 1e30f;
        int best_i = -1;
        ssds.assign(static_cast<size_t>(steps), 1e30f);
        // The samples move along straight lines with i: inside the image at both ends of the segment, they
        // are inside all along it (the usual case), and the per-sample checks are skipped.
        auto samplesInside = [&](int i) {
          const Eigen::Vector2d c = p_near + static_cast<double>(i) * e;
          for (int k = 0; k < 5; ++k)
            if (!inside(cur_gray, static_cast<float>(c.x() + offsets[k].x()), static_cast<float>(c.y() + offsets[k].y()), 1))
              return false;
          return true;
        };
        const bool all_inside = samplesInside(0) && samplesInside(steps - 1);
        for (int i = 0; i < steps; ++i) {
          const Eigen::Vector2d c = p_near + static_cast<double>(i) * e;
          float ssd = 0;
          bool in = true;
          for (int k = 0; k < 5 && in; ++k) {
            const float qx = static_cast<float>(c.x() + offsets[k].x()),
                        qy = static_cast<float>(c.y() + offsets[k].y());
            in = all_inside || inside(cur_gray, qx, qy, 1);
            if (in) {
              const float r = image::bilinearSample(cur, cur_stride, qx, qy) - ref[k];
              ssd += r * r;
            }
          }
          if (!in) continue;
          ssds[static_cast<size_t>(i)] = ssd;
        }
        for (int i = 0; i < steps; ++i)
          if (ssds[static_cast<size_t>(i)] < best) {
            best = ssds[static_cast<size_t>(i)];
            best_i = i;
          }
        if (best_i < 0) continue;
        // The minimum must be bracketed: at an end of the segment, or next to a sample outside the image,
        // the true match may lie beyond it.
        if (best_i == 0 || best_i == steps - 1 || ssds[static_cast<size_t>(best_i - 1)] >= 1e29f ||
            ssds[static_cast<size_t>(best_i + 1)] >= 1e29f)
          continue;
        for (int i = 0; i < steps; ++i)
          if (std::abs(i - best_i) > 1) second = std::min(second, ssds[static_cast<size_t>(i)]);
        if (best / 5.0f > st.max_ssd_per_sample) continue;
        if (second < 1e29f && second < st.min_second_best_ratio * best) continue;  // ambiguous (repetitive texture)
        // Sub-pixel: a parabola through the best and its neighbours.
        const float best_prev = best_i > 0 ? ssds[static_cast<size_t>(best_i - 1)] : 1e30f;
        const float best_next = best_i + 1 < steps ? ssds[static_cast<size_t>(best_i + 1)] : 1e30f;
        double sub = 0;
        if (best_prev < 1e29f && best_next < 1e29f) {
          const double denom = best_prev - 2.0 * best + best_next;
          if (denom > 1e-9) sub = std::clamp(0.5 * (best_prev - best_next) / denom, -0.5, 0.5);
        }
        const Eigen::Vector2d match = p_near + (best_i + sub) * e;

        // Triangulate along the key-frame ray from the coordinate that moves most along the line.
        const Eigen::Vector3d a = R * ray;
        auto depthAt = [&](const Eigen::Vector2d& m) {
          if (std::abs(e.x()) >= std::abs(e.y())) {
            const double w = (m.x() - cx) / fx;
            return (t.x() - w * t.z()) / (w * a.z() - a.x());
          }
          const double w = (m.y() - cy) / fy;
          return (t.y() - w * t.z()) / (w * a.z() - a.y());
        };
        const double d = depthAt(match);
        if (!(d > 0.05) || !std::isfinite(d)) continue;
        // Depth change per pixel of disparity, and the disparity variance: photometric + geometric.
        const double dd_ds = std::abs(depthAt(match + 0.5 * e) - depthAt(match - 0.5 * e));
        const double cos2 = std::max(1e-4, static_cast<double>(g_along * g_along) / std::max(1e-6f, gx * gx + gy * gy));
        const double var_photo = 2.0 * sigma_i2 / (g_along * g_along);
        const double var_geo = st.line_sigma_px * st.line_sigma_px / cos2;
        const double var_d = dd_ds * dd_ds * (var_photo + var_geo);
        depth_m.at<float>(y, x) = static_cast<float>(d);
        var_m2.at<float>(y, x) = static_cast<float>(var_d);
        ++stripe_estimated;
      }
    }
    searched += stripe_searched;
    estimated += stripe_estimated;
  });
  result.searched = searched;
  result.estimated = estimated;
  return result;
}

}  // namespace cnnslam::depth
