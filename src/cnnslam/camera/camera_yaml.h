#pragma once
// Camera files in YAML. cnnslam writes:
//   model: pinhole
//   width: 640
//   height: 480
//   fx: 585.0
//   fy: 585.0
//   cx: 320.0
//   cy: 240.0
//   distortion: [k1, k2, p1, p2, k3]   # OpenCV radial-tangential; optional
// and also reads the flat "Camera.fx / Camera.width / Camera.k1 ..." keys of ORB-SLAM-style settings files.
#include <filesystem>

#include "cnnslam/camera/pinhole_camera.h"

namespace cnnslam::camera {

// Throws cnnslam::Error naming the file for a missing file, bad YAML, or missing/invalid fields.
PinholeCamera loadCameraYaml(const std::filesystem::path& path);
void saveCameraYaml(const std::filesystem::path& path, const PinholeCamera& camera);

}  // namespace cnnslam::camera
