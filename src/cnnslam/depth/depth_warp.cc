#include "cnnslam/depth/depth_warp.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "cnnslam/image/interpolation.h"

namespace cnnslam::depth {

void warpDepth(const cv::Mat& depth_src, const cv::Mat& var_src, const camera::PinholeCamera& camera,
               const geometry::SE3& T_dst_src, cv::Mat& depth_dst, cv::Mat& var_dst, double sigma_p2) {
  CV_Assert(depth_src.type() == CV_32FC1);
  const bool with_var = !var_src.empty();
  depth_dst.create(depth_src.size(), CV_32FC1);
  depth_dst.setTo(0.0f);
  if (with_var) {
    var_dst.create(depth_src.size(), CV_32FC1);
    var_dst.setTo(0.0f);
  } else {
    var_dst.release();
  }
  const Eigen::Matrix3f R = T_dst_src.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = T_dst_src.translation().cast<float>();
  const float fx = static_cast<float>(camera.fx()), fy = static_cast<float>(camera.fy());
  const float cx = static_cast<float>(camera.cx()), cy = static_cast<float>(camera.cy());
  const int w = depth_src.cols, h = depth_src.rows;
  for (int y = 0; y < h; ++y) {
    const float* d = depth_src.ptr<float>(y);
    const float* v = with_var ? var_src.ptr<float>(y) : nullptr;
    for (int x = 0; x < w; ++x) {
      const float z = d[x];
      if (!(z > 0) || !std::isfinite(z)) continue;
      const Eigen::Vector3f p = R * Eigen::Vector3f((x - cx) / fx * z, (y - cy) / fy * z, z) + t;
      if (p.z() <= 1e-3f) continue;
      const int u = static_cast<int>(std::lround(fx * p.x() / p.z() + cx));
      const int vv = static_cast<int>(std::lround(fy * p.y() / p.z() + cy));
      if (u < 0 || vv < 0 || u >= w || vv >= h) continue;
      float& target = depth_dst.at<float>(vv, u);
      if (target > 0 && target <= p.z()) continue;  // z-buffer: the nearer surface stays
      target = p.z();
      if (with_var) var_dst.at<float>(vv, u) = static_cast<float>(z / p.z() * v[x] + sigma_p2);
    }
  }
}

namespace {

float medianOf(std::vector<float>& v) {
  auto mid = v.begin() + static_cast<long>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

int dropChangedPixels(cv::Mat& depth_dst, cv::Mat& var_dst, const camera::PinholeCamera& camera,
                      const geometry::SE3& T_src_dst, const cv::Mat& intensity_src, const cv::Mat& intensity_dst,
                      const cv::Mat& grad_mag_dst) {
  CV_Assert(depth_dst.type() == CV_32FC1 && intensity_src.type() == CV_32FC1 && intensity_dst.type() == CV_32FC1 &&
            grad_mag_dst.type() == CV_32FC1 && intensity_src.size() == depth_dst.size() &&
            intensity_dst.size() == depth_dst.size() && grad_mag_dst.size() == depth_dst.size());
  CV_Assert(var_dst.empty() || var_dst.size() == depth_dst.size());
  const Eigen::Matrix3f R = T_src_dst.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = T_src_dst.translation().cast<float>();
  const float fx = static_cast<float>(camera.fx()), fy = static_cast<float>(camera.fy());
  const float cx = static_cast<float>(camera.cx()), cy = static_cast<float>(camera.cy());
  const int w = depth_dst.cols, h = depth_dst.rows;
  // Near black or saturation a difference (or a gain) is not seen.
  const auto unclipped = [](float i) { return i > 8 && i < 247; };
  // Each warped pixel's intensity in the source (where its 3D point came from); -1: not inside.
  cv::Mat src_at(depth_dst.size(), CV_32FC1, cv::Scalar(-1.0f));
  std::vector<float> ratios;
  ratios.reserve(depth_dst.total() / 2);
  for (int y = 0; y < h; ++y) {
    const float* d = depth_dst.ptr<float>(y);
    const float* id = intensity_dst.ptr<float>(y);
    float* s = src_at.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const float z = d[x];
      if (!(z > 0)) continue;
      const Eigen::Vector3f p = R * Eigen::Vector3f((x - cx) / fx * z, (y - cy) / fy * z, z) + t;
      if (p.z() <= 1e-3f) continue;
      const float u = fx * p.x() / p.z() + cx, v = fy * p.y() / p.z() + cy;
      if (!(u >= 0 && v >= 0 && u < w - 1 && v < h - 1)) continue;
      s[x] = image::bilinearSample(intensity_src, u, v);
      if (unclipped(s[x]) && unclipped(id[x])) ratios.push_back(id[x] / s[x]);
    }
  }
  if (ratios.size() < 100) return 0;  // too little to measure the images' agreement by
  const float gain = medianOf(ratios);
  std::vector<float>& diffs = ratios;  // reused
  diffs.clear();
  for (int y = 0; y < h; ++y) {
    const float* s = src_at.ptr<float>(y);
    const float* id = intensity_dst.ptr<float>(y);
    for (int x = 0; x < w; ++x)
      if (s[x] >= 0) diffs.push_back(id[x] - gain * s[x]);
  }
  const float centre = medianOf(diffs);
  for (float& r : diffs) r = std::abs(r - centre);
  const float sigma = std::max(1.0f, 1.4826f * medianOf(diffs));
  int dropped = 0;
  for (int y = 0; y < h; ++y) {
    const float* s = src_at.ptr<float>(y);
    const float* id = intensity_dst.ptr<float>(y);
    const float* g = grad_mag_dst.ptr<float>(y);
    float* d = depth_dst.ptr<float>(y);
    float* u = var_dst.empty() ? nullptr : var_dst.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      if (s[x] < 0) continue;
      if (!(unclipped(id[x]) && unclipped(gain * s[x]))) continue;
      const float r = id[x] - gain * s[x] - centre;
      if (r * r <= 9 * sigma * sigma + 0.25f * g[x] * g[x]) continue;
      d[x] = 0;
      if (u) u[x] = 0;
      ++dropped;
    }
  }
  return dropped;
}

double medianDepthRatio(const cv::Mat& reference, const cv::Mat& estimate, int min_pixels) {
  CV_Assert(reference.size() == estimate.size() && reference.type() == CV_32FC1 && estimate.type() == CV_32FC1);
  std::vector<float> ratios;
  ratios.reserve(reference.total() / 4);
  for (int y = 0; y < reference.rows; ++y) {
    const float* r = reference.ptr<float>(y);
    const float* e = estimate.ptr<float>(y);
    for (int x = 0; x < reference.cols; ++x)
      if (r[x] > 0 && e[x] > 0 && std::isfinite(r[x]) && std::isfinite(e[x])) ratios.push_back(r[x] / e[x]);
  }
  if (static_cast<int>(ratios.size()) < min_pixels) return 0.0;
  return medianOf(ratios);
}

int fuseDepth(cv::Mat& depth_a, cv::Mat& var_a, const cv::Mat& depth_b, const cv::Mat& var_b) {
  CV_Assert(depth_a.size() == depth_b.size() && var_a.size() == depth_a.size() && var_b.size() == depth_b.size());
  int fused = 0;
  for (int y = 0; y < depth_a.rows; ++y) {
    float* da = depth_a.ptr<float>(y);
    float* ua = var_a.ptr<float>(y);
    const float* db = depth_b.ptr<float>(y);
    const float* ub = var_b.ptr<float>(y);
    for (int x = 0; x < depth_a.cols; ++x) {
      if (!(db[x] > 0 && ub[x] > 0)) continue;
      if (!(da[x] > 0 && ua[x] > 0)) {
        da[x] = db[x];
        ua[x] = ub[x];
        continue;
      }
      const float sum = ua[x] + ub[x];
      da[x] = (ub[x] * da[x] + ua[x] * db[x]) / sum;
      ua[x] = ua[x] * ub[x] / sum;
      ++fused;
    }
  }
  return fused;
}

}  // namespace cnnslam::depth
