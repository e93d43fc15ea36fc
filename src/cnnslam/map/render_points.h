#pragma once
// Headless pictures of a point model (no viewer, no GPU): points splatted with a z-buffer into a virtual
// pinhole camera that orbits the model's centre. For screenshots of map.ply / map_semantic.ply.
#include <vector>

#include <opencv2/core/mat.hpp>

#include "cnnslam/map/global_model.h"

namespace cnnslam::map {

struct ViewSettings {
  int width = 960, height = 720;
  double azimuth_deg = 0;     // around the model's vertical axis (the world's -y, camera convention)
  double elevation_deg = 20;  // above the horizontal
  double distance_factor = 1.6;  // camera distance in units of the model's robust radius
  int point_px = 2;           // splat size
};

// CV_8UC3 picture; a black background. Empty models give a black image.
cv::Mat renderPoints(const std::vector<ModelPoint>& points, const ViewSettings& view);

}  // namespace cnnslam::map
