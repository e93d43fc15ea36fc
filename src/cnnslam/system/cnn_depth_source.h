#pragma once
// Monocular key-frame depth from a depth network (paper Sec. 3.2-3.3; the stereo refinement of 3.4 is the
// odometry's, on the key-frame this gives): the prediction for the key-frame (eq. 5 applied by the predictor for metric
// networks), brought to the map's scale for relative networks, with the uncertainty of eq. 6, then fused
// with the nearest key-frame's depth propagated into it (eq. 7-9).
#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/cnn/simulated_depth.h"
#include "cnnslam/system/odometry.h"

namespace cnnslam::system {

struct CnnDepthSettings {
  // Uncertainty of the first key-frame, which has no neighbour for eq. 6: a relative standard deviation of
  // the prediction. 0.2 from the PyDNet card: with the best per-frame scale, 28% of its pixels are within
  // 10% of the Kinect depth on 7-Scenes, i.e. errors of roughly 20% are typical.
  double first_relative_sigma = 0.2;
  // Floor of eq. 6's squared difference, as a relative standard deviation (two maps agreeing by chance at a
  // pixel do not make it exact).
  double min_relative_sigma = 0.02;
  // Eq. 6; false (the --no-uncertainty ablation): every pixel gets the first key-frame's prior instead, as
  // LSD-SLAM initialises its uncertainty to one large constant.
  bool consistency_uncertainty = true;
  // Eq. 7-9: fuse the new key-frame's depth with the nearest key-frame's, propagated into it.
  bool propagate = true;
  double sigma_p2 = 1e-4;  // white-noise variance added on propagation (m^2), as LSD-SLAM's
  // Eq. 7-9 fuse the previous key-frame's depth only where the two key-frames' images agree
  // (depth::dropChangedPixels): a moving object or a changed scene is no evidence of the surface (the scale
  // fit and eq. 6 use every propagated pixel). Off: on the robustness table it improves every mean and worst
  // but the real variants' worst in the default mode (stride 3, 0.078 -> 0.102 m; docs/robustness.md, tenth
  // session).
  bool image_check = false;
};

class CnnDepthSource : public KeyframeDepthSource {
 public:
  CnnDepthSource(cnn::DepthPredictor& predictor, std::string name, CnnDepthSettings settings = {})
      : predictor_(&predictor), name_(std::move(name)), settings_(settings) {}
  // Synthetic sequences: the simulated network degrades each key-frame's exact depth (its Frame::depth_m).
  CnnDepthSource(const cnn::SimulatedDepthNetwork& simulated, CnnDepthSettings settings = {})
      : simulated_(&simulated), name_("simulated"), settings_(settings) {}
  Prediction predict(const data::Frame& raw, const camera::Undistorter& to_processing) override;
  bool complete(const KeyframeDepthRequest& request, Prediction prediction, cv::Mat& depth_m,
                cv::Mat& depth_var_m2) override;
  bool slow() const override { return simulated_ == nullptr; }
  std::string name() const override { return name_; }
  cv::Mat networkDepth() const override { return network_depth_m_; }
  // Scale applied to the last relative prediction (1 for metric networks).
  double lastScale() const { return last_scale_; }

 private:
  cnn::DepthPredictor* predictor_ = nullptr;
  const cnn::SimulatedDepthNetwork* simulated_ = nullptr;
  std::string name_;
  CnnDepthSettings settings_;
  double last_scale_ = 1.0;
  double map_scale_ = 1.0;   // the last fitted scale (map units per network unit)
  cv::Mat network_depth_m_;  // the last prediction at the map's scale
};

}  // namespace cnnslam::system
