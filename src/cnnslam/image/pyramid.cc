#include "cnnslam/image/pyramid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/core/hal/hal.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::image {
namespace {

std::string sizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// dst = 2x2 box average of src; dst is floor(src / 2) in each dimension.
void downsample(const cv::Mat& src, cv::Mat& dst) {
  for (int y = 0; y < dst.rows; ++y) {
    const float* r0 = src.ptr<float>(2 * y);
    const float* r1 = src.ptr<float>(2 * y + 1);
    float* out = dst.ptr<float>(y);
    for (int x = 0; x < dst.cols; ++x) {
      out[x] = 0.25f * ((r0[2 * x] + r0[2 * x + 1]) + (r1[2 * x] + r1[2 * x + 1]));
    }
  }
}

void gradients(PyramidLevel& lv) {
  const int w = lv.width;
  const int h = lv.height;
  for (int y = 0; y < h; ++y) {
    float* gx = lv.grad_x.ptr<float>(y);
    float* gy = lv.grad_y.ptr<float>(y);
    float* gm = lv.grad_mag.ptr<float>(y);
    if (y == 0 || y == h - 1) {
      for (int x = 0; x < w; ++x) gx[x] = gy[x] = gm[x] = 0.0f;
      continue;
    }
    const float* up = lv.intensity.ptr<float>(y - 1);
    const float* mid = lv.intensity.ptr<float>(y);
    const float* down = lv.intensity.ptr<float>(y + 1);
    gx[0] = gy[0] = gm[0] = 0.0f;
    gx[w - 1] = gy[w - 1] = gm[w - 1] = 0.0f;
    for (int x = 1; x < w - 1; ++x) {
      gx[x] = 0.5f * (mid[x + 1] - mid[x - 1]);
      gy[x] = 0.5f * (down[x] - up[x]);
    }
    // OpenCV's SIMD sqrt: a plain std::sqrt loop does not vectorise under -fmath-errno.
    cv::hal::magnitude32f(gx + 1, gy + 1, gm + 1, w - 2);
  }
}

bool sameSurface(float a, float b, float max_jump) {
  return a > 0 && b > 0 && std::abs(a - b) <= max_jump * std::min(a, b);
}

void downsampleDepth(const cv::Mat& src, cv::Mat& dst, float max_jump) {
  for (int y = 0; y < dst.rows; ++y) {
    const float* r0 = src.ptr<float>(2 * y);
    const float* r1 = src.ptr<float>(2 * y + 1);
    float* out = dst.ptr<float>(y);
    for (int x = 0; x < dst.cols; ++x) {
      const float a = r0[2 * x], b = r0[2 * x + 1], c = r1[2 * x], d = r1[2 * x + 1];
      const float lo = std::min(std::min(a, b), std::min(c, d)), hi = std::max(std::max(a, b), std::max(c, d));
      out[x] = lo > 0 && hi - lo <= max_jump * lo ? 0.25f * ((a + b) + (c + d)) : 0.0f;
    }
  }
}

void depthGradients(PyramidLevel& lv, float max_jump) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  lv.depth_gx.setTo(nan);
  lv.depth_gy.setTo(nan);
  for (int y = 1; y < lv.height - 1; ++y) {
    const float* up = lv.depth_m.ptr<float>(y - 1);
    const float* mid = lv.depth_m.ptr<float>(y);
    const float* down = lv.depth_m.ptr<float>(y + 1);
    float* gx = lv.depth_gx.ptr<float>(y);
    float* gy = lv.depth_gy.ptr<float>(y);
    for (int x = 1; x < lv.width - 1; ++x) {
      const float z = mid[x];
      if (!sameSurface(z, mid[x - 1], max_jump) || !sameSurface(z, mid[x + 1], max_jump) ||
          !sameSurface(z, up[x], max_jump) || !sameSurface(z, down[x], max_jump))
        continue;
      gx[x] = 0.5f * (mid[x + 1] - mid[x - 1]);
      gy[x] = 0.5f * (down[x] - up[x]);
    }
  }
}

}  // namespace

Pyramid::Pyramid(int width, int height, int num_levels) {
  if (width <= 0 || height <= 0) {
    throw Error("image pyramid: image size " + sizeText(width, height) + " must be positive");
  }
  if (num_levels < 1) {
    throw Error("image pyramid: need at least one level, got " + std::to_string(num_levels));
  }
  levels_.resize(static_cast<size_t>(num_levels));
  int w = width;
  int h = height;
  for (int i = 0; i < num_levels; ++i) {
    if (w < kMinLevelSize || h < kMinLevelSize) {
      throw Error("image pyramid: " + std::to_string(num_levels) + " levels are too many for " +
                  sizeText(width, height) + " (level " + std::to_string(i) + " would be " +
                  sizeText(w, h) + ", below " + std::to_string(kMinLevelSize) + "x" +
                  std::to_string(kMinLevelSize) + ")");
    }
    PyramidLevel& lv = levels_[static_cast<size_t>(i)];
    lv.width = w;
    lv.height = h;
    lv.scale = 1.0 / static_cast<double>(1 << i);
    lv.intensity.create(h, w, CV_32F);
    lv.grad_x.create(h, w, CV_32F);
    lv.grad_y.create(h, w, CV_32F);
    lv.grad_mag.create(h, w, CV_32F);
    w /= 2;
    h /= 2;
  }
  gray8_.create(height, width, CV_8UC1);
}

void Pyramid::build(const cv::Mat& image) {
  PyramidLevel& base = levels_.front();
  if (image.cols != base.width || image.rows != base.height) {
    throw Error("image pyramid: input is " + sizeText(image.cols, image.rows) +
                ", the pyramid was made for " + sizeText(base.width, base.height));
  }
  // Each conversion writes into a Mat of the right size and type, so create() is a no-op.
  switch (image.type()) {
    case CV_8UC1:
      image.convertTo(base.intensity, CV_32F);
      break;
    case CV_8UC3:
      cv::cvtColor(image, gray8_, cv::COLOR_BGR2GRAY);
      gray8_.convertTo(base.intensity, CV_32F);
      break;
    case CV_32FC1:
      image.copyTo(base.intensity);
      break;
    default:
      throw Error("image pyramid: unsupported image type " + cv::typeToString(image.type()) +
                  " (need CV_8UC1, CV_8UC3 or CV_32FC1)");
  }
  for (size_t i = 0; i < levels_.size(); ++i) {
    if (i > 0) downsample(levels_[i - 1].intensity, levels_[i].intensity);
    gradients(levels_[i]);
  }
}

void Pyramid::buildDepth(const cv::Mat& depth_m, float max_depth_jump) {
  const PyramidLevel& base = levels_.front();
  if (depth_m.type() != CV_32FC1 || depth_m.cols != base.width || depth_m.rows != base.height) {
    throw Error("image pyramid: depth is " + sizeText(depth_m.cols, depth_m.rows) + " " +
                cv::typeToString(depth_m.type()) + ", the pyramid was made for " + sizeText(base.width, base.height) +
                " CV_32FC1");
  }
  for (size_t i = 0; i < levels_.size(); ++i) {
    PyramidLevel& lv = levels_[i];
    // Allocated on first use only: a pyramid without depth carries none.
    lv.depth_m.create(lv.height, lv.width, CV_32F);
    lv.depth_gx.create(lv.height, lv.width, CV_32F);
    lv.depth_gy.create(lv.height, lv.width, CV_32F);
    if (i == 0) {
      for (int y = 0; y < lv.height; ++y) {
        const float* in = depth_m.ptr<float>(y);
        float* out = lv.depth_m.ptr<float>(y);
        for (int x = 0; x < lv.width; ++x) out[x] = std::isfinite(in[x]) && in[x] > 0 ? in[x] : 0.0f;
      }
    } else {
      downsampleDepth(levels_[i - 1].depth_m, lv.depth_m, max_depth_jump);
    }
    depthGradients(lv, max_depth_jump);
  }
}

void Pyramid::clearDepth() {
  for (PyramidLevel& lv : levels_) {
    lv.depth_m.release();
    lv.depth_gx.release();
    lv.depth_gy.release();
  }
}

}  // namespace cnnslam::image
