#include "cnnslam/camera/camera_yaml.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <iomanip>
#include <sstream>

#include "cnnslam/camera/calibration_formats.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::camera {
namespace fs = std::filesystem;

PinholeCamera loadCameraYaml(const fs::path& path, const ImageSizeSource& image_size) {
  std::string text = util::readTextFile(path, "camera file");
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);  // a UTF-8 byte-order mark, as some editors write
  if (formats::isTextCalibration(text)) return formats::readTextCalibration(text, path, image_size);
  // OpenCV's FileStorage (ORB-SLAM's settings, OpenCV's calibration output) starts with "%YAML:1.0", a directive
  // yaml-cpp rejects: blank that line, keeping the line numbers of YAML errors.
  if (text.starts_with("%YAML:")) text.erase(0, std::min(text.find('\n'), text.size()));
  YAML::Node loaded;
  try {
    loaded = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(path, "not valid YAML: line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  try {
    // Our own files may nest the fields under "camera:". Read through a const node: yaml-cpp's non-const
    // operator[] adds the key it looks up.
    const YAML::Node& top = loaded;
    const YAML::Node nested = top.IsMap() ? top["camera"] : YAML::Node();
    const YAML::Node root = nested && nested.IsMap() ? nested : top;
    switch (formats::detectYaml(root)) {
      case formats::YamlFormat::kCnnslam: return formats::readCnnslamYaml(root, path);
      case formats::YamlFormat::kOrbSlam3: return formats::readOrbSlamSettings(root, path, true, image_size);
      case formats::YamlFormat::kOrbSlam2: return formats::readOrbSlamSettings(root, path, false, image_size);
      case formats::YamlFormat::kRosCameraInfo: return formats::readRosCameraInfo(root, path);
      case formats::YamlFormat::kUnknown: break;
    }
    throw Error(path, formats::unknownFormatMessage());
  } catch (const YAML::Exception& e) {
    throw Error(path, std::string("bad camera field: ") + e.msg);
  }
}

PinholeCamera loadCameraYaml(const fs::path& path, ImageSize image_size) {
  return loadCameraYaml(path, [image_size] { return std::optional<ImageSize>(image_size); });
}

void saveCameraYaml(const fs::path& path, const PinholeCamera& camera) {
  std::ostringstream out;
  out << std::setprecision(12);
  out << "# cnnslam camera file: pinhole, OpenCV radial-tangential distortion [k1, k2, p1, p2, k3]\n"
      << "model: pinhole\n"
      << "width: " << camera.width() << "\nheight: " << camera.height() << "\n"
      << "fx: " << camera.fx() << "\nfy: " << camera.fy() << "\ncx: " << camera.cx() << "\ncy: " << camera.cy() << "\n";
  const auto d = camera.distortion().asArray();
  out << "distortion: [" << d[0] << ", " << d[1] << ", " << d[2] << ", " << d[3] << ", " << d[4] << "]\n";
  util::writeTextAtomic(path, out.str());
}

}  // namespace cnnslam::camera
