#include "cnnslam/cnn/simulated_depth.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::cnn {

SimulatedDepthNetwork::SimulatedDepthNetwork(const SimulatedDepthSettings& settings) : settings_(settings) {
  if (settings.blur_sigma_px < 0 || !(settings.global_scale > 0) || settings.bias_amplitude < 0 ||
      settings.bias_amplitude >= 1 || settings.bias_components < 0 || settings.noise_relative < 0 ||
      !(settings.scene_bias_amplitude >= 0) || settings.scene_bias_amplitude + settings.bias_amplitude >= 1 ||
      !(settings.scene_bias_wavelength_m > 0))
    throw Error("SimulatedDepthNetwork: invalid settings");
}

DepthPrediction SimulatedDepthNetwork::predict(const cv::Mat& exact_depth_m, int frame_id,
                                               const camera::PinholeCamera* camera, const geometry::SE3* T_w_c) const {
  if (exact_depth_m.empty() || exact_depth_m.type() != CV_32FC1)
    throw Error("SimulatedDepthNetwork: expected a CV_32FC1 depth map");
  if (settings_.scene_bias_amplitude > 0 &&
      (!camera || !T_w_c || camera->width() != exact_depth_m.cols || camera->height() != exact_depth_m.rows))
    throw Error("SimulatedDepthNetwork: an error fixed to the scene needs the depth map's camera and the frame's "
                "ground-truth pose");
  const SimulatedDepthSettings& s = settings_;
  const int W = exact_depth_m.cols, H = exact_depth_m.rows;
  cv::Mat valid;
  cv::compare(exact_depth_m, 0, valid, cv::CMP_GT);

  // Blur over valid pixels only (normalised convolution), so holes do not pull the depth towards 0.
  cv::Mat depth = exact_depth_m.clone();
  depth.setTo(0, ~valid);
  if (s.blur_sigma_px > 0) {
    cv::Mat w, dw, wb;
    valid.convertTo(w, CV_32F, 1.0 / 255);
    cv::GaussianBlur(depth, dw, cv::Size(), s.blur_sigma_px, s.blur_sigma_px, cv::BORDER_REPLICATE);
    cv::GaussianBlur(w, wb, cv::Size(), s.blur_sigma_px, s.blur_sigma_px, cv::BORDER_REPLICATE);
    cv::divide(dw, cv::max(wb, 1e-6), depth);
  }

  std::seed_seq seq{static_cast<std::uint32_t>(s.seed), static_cast<std::uint32_t>(s.seed >> 32),
                    static_cast<std::uint32_t>(frame_id), 0x5eedu};
  std::mt19937_64 rng(seq);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  struct Wave { double kx, ky, phase, weight; };
  std::vector<Wave> waves(static_cast<size_t>(s.bias_components));
  double weight_sum = 0;
  for (auto& w : waves) {
    const double cycles = s.bias_max_cycles * (0.25 + 0.75 * uni(rng));
    const double angle = 2 * std::numbers::pi * uni(rng);
    w.kx = 2 * std::numbers::pi * cycles * std::cos(angle) / W;
    w.ky = 2 * std::numbers::pi * cycles * std::sin(angle) / W;
    w.phase = 2 * std::numbers::pi * uni(rng);
    w.weight = 0.5 + uni(rng);
    weight_sum += w.weight;
  }
  // Bias field with peak amplitude <= bias_amplitude, then centred to zero median so global_scale alone sets the
  // overall scale error.
  cv::Mat bias(H, W, CV_32FC1, cv::Scalar(0));
  if (!waves.empty() && s.bias_amplitude > 0) {
    for (int y = 0; y < H; ++y) {
      float* b = bias.ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        double v = 0;
        for (const auto& w : waves) v += w.weight * std::sin(w.kx * x + w.ky * y + w.phase);
        b[x] = static_cast<float>(s.bias_amplitude * v / weight_sum);
      }
    }
    std::vector<float> vals(bias.begin<float>(), bias.end<float>());
    std::nth_element(vals.begin(), vals.begin() + vals.size() / 2, vals.end());
    bias -= vals[vals.size() / 2];
  }

  // The scene's error: the same waves for every frame (seeded by the seed alone), over world coordinates of
  // the exact surface.
  if (s.scene_bias_amplitude > 0) {
    std::seed_seq scene_seq{static_cast<std::uint32_t>(s.seed), static_cast<std::uint32_t>(s.seed >> 32), 0x5ce7eu};
    std::mt19937_64 scene_rng(scene_seq);
    struct Wave3 { Eigen::Vector3d k; double phase, weight; };
    std::vector<Wave3> scene(3);
    double scene_weight = 0;
    for (auto& w : scene) {
      Eigen::Vector3d dir(uni(scene_rng) - 0.5, uni(scene_rng) - 0.5, uni(scene_rng) - 0.5);
      if (dir.norm() < 1e-6) dir = Eigen::Vector3d::UnitX();
      const double wavelength = s.scene_bias_wavelength_m * (0.67 + 0.83 * uni(scene_rng));
      w.k = dir.normalized() * (2 * std::numbers::pi / wavelength);
      w.phase = 2 * std::numbers::pi * uni(scene_rng);
      w.weight = 0.5 + uni(scene_rng);
      scene_weight += w.weight;
    }
    for (int y = 0; y < H; ++y) {
      const float* z = exact_depth_m.ptr<float>(y);
      float* b = bias.ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        if (!(z[x] > 0)) continue;
        const Eigen::Vector3d X_w = *T_w_c * camera->unproject(Eigen::Vector2d(x, y), z[x]);
        double v = 0;
        for (const auto& w : scene) v += w.weight * std::sin(w.k.dot(X_w) + w.phase);
        // The two errors compound: (1 + frame's)(1 + scene's) - 1.
        b[x] = static_cast<float>((1.0 + b[x]) * (1.0 + s.scene_bias_amplitude * v / scene_weight) - 1.0);
      }
    }
  }

  std::normal_distribution<double> noise(0.0, s.noise_relative);
  DepthPrediction p;
  p.metric = !s.relative;
  p.depth_m = cv::Mat(H, W, CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < H; ++y) {
    const uchar* m = valid.ptr<uchar>(y);
    const float* d = depth.ptr<float>(y);
    const float* b = bias.ptr<float>(y);
    float* o = p.depth_m.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const double n = s.noise_relative > 0 ? noise(rng) : 0.0;  // drawn for every pixel: same stream per frame
      if (!m[x]) continue;
      o[x] = static_cast<float>(std::max(0.0, d[x] * s.global_scale * (1.0 + b[x]) * (1.0 + n)));
    }
  }
  p.raw = p.depth_m.clone();
  return p;
}

}  // namespace cnnslam::cnn
