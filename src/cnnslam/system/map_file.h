#pragma once
// A saved map (run --save-map DIR, run --load-map DIR): the key-frames of a run with their poses after the
// pose graph, their depth in world units, and the images their tracking references and ORB features are
// rebuilt from, so that a later run on the same camera relocalises in it and tracks in its frame.
//   DIR/map.json                 format "cnnslam-map", version, the processing camera, one entry a key-frame
//   DIR/kf_NNNNNN_gray.png       8-bit grey, processing resolution (tracking reference, relocalisation features)
//   DIR/kf_NNNNNN_detail.png     8-bit grey, input resolution (the graph's features; may be absent)
//   DIR/kf_NNNNNN_depth.f32      float32 depth in world units, row-major (rows x cols of the processing camera)
//   DIR/kf_NNNNNN_var.f32        its variance (world units squared)
// A map of another version or another processing camera is a clear error.
#include <filesystem>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"

namespace cnnslam::system {

constexpr int kMapFormatVersion = 1;

struct MapKeyframe {
  int id = 0;
  double timestamp_s = 0;
  geometry::SE3 T_w_kf;      // the graph's pose (its scale is in the depth)
  cv::Mat depth_m, depth_var_m2;  // CV_32F, processing resolution, world units
  cv::Mat gray8;             // CV_8U, processing resolution
  cv::Mat gray8_detail;      // CV_8U, input resolution (may be empty)
};

struct SavedMap {
  camera::PinholeCamera camera;  // the processing camera
  std::vector<MapKeyframe> keyframes;
};

// Writes DIR (created; each file written whole before map.json names it). Throws cnnslam::Error.
void saveMap(const std::filesystem::path& dir, const SavedMap& map);
// Reads DIR. Throws cnnslam::Error naming the file: missing, another format version, sizes that disagree.
SavedMap loadMap(const std::filesystem::path& dir);
// Throws cnnslam::Error when `map` was made with another processing camera than `camera`.
void checkMapCamera(const std::filesystem::path& dir, const SavedMap& map, const camera::PinholeCamera& camera);

}  // namespace cnnslam::system
