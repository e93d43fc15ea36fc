#pragma once
// The readers behind loadCameraYaml, one per calibration format (docs/calibration.md). Each returns the camera
// or throws cnnslam::Error "<file>: <problem> (<the format>)".
#include <filesystem>
#include <string>

#include <yaml-cpp/yaml.h>

#include "cnnslam/camera/camera_yaml.h"

namespace cnnslam::camera::formats {

enum class YamlFormat { kCnnslam, kOrbSlam3, kOrbSlam2, kRosCameraInfo, kUnknown };

// Which layout a YAML map has, by its keys (the first that matches): File.version or a Camera1.* key is
// ORB-SLAM3's 1.0 settings, another Camera.* key ORB-SLAM2's, camera_matrix / image_width / distortion_model
// ROS camera_info, width / fx / ... cnnslam's own.
YamlFormat detectYaml(const YAML::Node& root);
// True where the first line that is not blank or a '#' comment is DSO / DROID-SLAM text: it starts with a
// number or with one of DSO's model names.
bool isTextCalibration(const std::string& text);
// What the error for a file of another type says.
std::string unknownFormatMessage();

PinholeCamera readCnnslamYaml(const YAML::Node& root, const std::filesystem::path& path);
PinholeCamera readOrbSlamSettings(const YAML::Node& root, const std::filesystem::path& path, bool version_1,
                                  const ImageSizeSource& image_size);
PinholeCamera readRosCameraInfo(const YAML::Node& root, const std::filesystem::path& path);
PinholeCamera readTextCalibration(const std::string& text, const std::filesystem::path& path,
                                  const ImageSizeSource& image_size);

}  // namespace cnnslam::camera::formats
