#pragma once
// SimulatedDepthNetwork: a SIMULATION of a depth CNN for synthetic sequences, where the exact depth is known.
// It is not a network: it degrades the exact depth the way CNN predictions are wrong, so the rest of the system
// can be tested against a known truth: blurred depth borders, a global scale error, a smooth low-frequency
// multiplicative bias, and pixel noise. Deterministic per (seed, frame id).
#include <cstdint>

#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/geometry/se3.h"

namespace cnnslam::cnn {

struct SimulatedDepthSettings {
  double blur_sigma_px = 4.0;     // Gaussian blur of the depth (blurred object borders); 0 = none
  double global_scale = 1.0;      // every depth multiplied by this (a CNN's scale error)
  double bias_amplitude = 0.03;   // peak relative amplitude of the smooth bias (0.03 = +-3%)
  int bias_components = 4;        // sinusoids summed for the bias
  double bias_max_cycles = 1.5;   // highest frequency of the bias, in cycles across the image
  double noise_relative = 0.01;   // per-pixel Gaussian noise, standard deviation relative to the depth
  std::uint64_t seed = 1;
  // A smooth multiplicative error fixed to the scene (sinusoids over world coordinates, from the seed alone),
  // the same from every view, as a real network's errors are largely the same from nearby views; the bias
  // above is drawn afresh for each frame. Needs the camera and the frame's ground-truth pose. 0: none.
  double scene_bias_amplitude = 0;
  double scene_bias_wavelength_m = 1.5;  // of its sinusoids, each 0.67 to 1.5 times this
  // Flagged relative instead of metric (its depth as it is, but the system fits a scale to every key-frame
  // and optimises the map's scale, as with a relative network like PyDNet).
  bool relative = false;

  // Errors of the size a real network makes on real images (PyDNet on 7-Scenes: about 28% of pixels within
  // 10% even at its best per-frame scale): local scale errors of +-20%, blurrier borders, 3% pixel noise.
  static SimulatedDepthSettings realistic() {
    SimulatedDepthSettings s;
    s.bias_amplitude = 0.20;
    s.blur_sigma_px = 6.0;
    s.noise_relative = 0.03;
    return s;
  }
};

class SimulatedDepthNetwork {
 public:
  explicit SimulatedDepthNetwork(const SimulatedDepthSettings& settings = {});
  // `exact_depth_m` is CV_32FC1 metres (0 = invalid, stays invalid). The result is flagged metric (it claims
  // metres, with the configured scale error) unless `relative`; raw holds the degraded depth as well.
  // With scene_bias_amplitude, `camera` (of the depth map) and `T_w_c` (the frame's true pose) are needed.
  DepthPrediction predict(const cv::Mat& exact_depth_m, int frame_id, const camera::PinholeCamera* camera = nullptr,
                          const geometry::SE3* T_w_c = nullptr) const;
  const SimulatedDepthSettings& settings() const { return settings_; }

 private:
  SimulatedDepthSettings settings_;
};

}  // namespace cnnslam::cnn
