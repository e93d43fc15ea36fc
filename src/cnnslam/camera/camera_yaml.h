#pragma once
// Camera calibration files. cnnslam writes:
//   model: pinhole
//   width: 640
//   height: 480
//   fx: 585.0
//   fy: 585.0
//   cx: 320.0
//   cy: 240.0
//   distortion: [k1, k2, p1, p2, k3]   # OpenCV radial-tangential; optional
// and reads, detected from the content (docs/calibration.md): ORB-SLAM3 settings (File.version "1.0",
// Camera1.fx ...), ORB-SLAM2 settings (Camera.fx ...), ROS camera_info YAML (image_width, camera_matrix ...),
// DSO's camera.txt and DROID-SLAM's calib/*.txt lines (fx fy cx cy [k1 k2 p1 p2 [k3]]).
#include <filesystem>
#include <functional>
#include <optional>

#include "cnnslam/camera/pinhole_camera.h"

namespace cnnslam::camera {

struct ImageSize {
  int width = 0, height = 0;
};
// Asked for the size of the images only where the file gives none (a DROID-SLAM line, an ORB-SLAM2 file without
// Camera.width/height); nullopt, or an empty function, where the caller cannot know it. A file that gives a size
// keeps its own: callers compare it with their images.
using ImageSizeSource = std::function<std::optional<ImageSize>()>;

// Throws cnnslam::Error naming the file for a missing file, bad YAML, a file of unknown type, a missing key, a
// non-finite number, an image size outside 1..100000, a non-positive focal length or an unsupported model.
PinholeCamera loadCameraYaml(const std::filesystem::path& path, const ImageSizeSource& image_size = {});
// The same where the caller already knows the size (a video's first frame).
PinholeCamera loadCameraYaml(const std::filesystem::path& path, ImageSize image_size);
void saveCameraYaml(const std::filesystem::path& path, const PinholeCamera& camera);

}  // namespace cnnslam::camera
