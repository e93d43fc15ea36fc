#include "cnnslam/camera/camera_yaml.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <iomanip>
#include <sstream>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::camera {
namespace fs = std::filesystem;

namespace {
double number(const YAML::Node root, const fs::path& path, const std::string& key, const std::string& alt) {
  // yaml-cpp's Node assignment writes through to the referenced node, so pick the key before binding.
  const std::string& name = (!root[key] && !alt.empty() && root[alt]) ? alt : key;
  const YAML::Node n = root[name];
  if (!n) throw Error(path, "missing field '" + key + "'");
  try {
    const double v = n.as<double>();
    if (!std::isfinite(v)) throw Error(path, "field '" + key + "' is not a finite number");
    return v;
  } catch (const YAML::Exception&) {
    throw Error(path, "field '" + key + "' is not a number");
  }
}
double optionalNumber(const YAML::Node& root, const std::string& key, double fallback) {
  const YAML::Node n = root[key];
  return n ? n.as<double>() : fallback;
}
}  // namespace

PinholeCamera loadCameraYaml(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path, "camera file does not exist");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw Error(path, std::string("not valid YAML: ") + e.msg);
  }
  if (!root.IsMap()) throw Error(path, "expected a YAML map of camera fields");
  if (root["camera"] && root["camera"].IsMap()) root.reset(root["camera"]);
  try {
    if (root["model"] && root["model"].as<std::string>() != "pinhole")
      throw Error(path, "unsupported camera model '" + root["model"].as<std::string>() + "' (only 'pinhole')");
    const int width = static_cast<int>(number(root, path, "width", "Camera.width"));
    const int height = static_cast<int>(number(root, path, "height", "Camera.height"));
    const double fx = number(root, path, "fx", "Camera.fx");
    const double fy = number(root, path, "fy", "Camera.fy");
    const double cx = number(root, path, "cx", "Camera.cx");
    const double cy = number(root, path, "cy", "Camera.cy");
    Distortion d;
    if (const YAML::Node dn = root["distortion"]) {
      if (!dn.IsSequence() || (dn.size() != 4 && dn.size() != 5))
        throw Error(path, "'distortion' must be a list [k1, k2, p1, p2] or [k1, k2, p1, p2, k3]");
      try {
        d.k1 = dn[0].as<double>();
        d.k2 = dn[1].as<double>();
        d.p1 = dn[2].as<double>();
        d.p2 = dn[3].as<double>();
        if (dn.size() == 5) d.k3 = dn[4].as<double>();
      } catch (const YAML::Exception&) {
        throw Error(path, "'distortion' must hold numbers [k1, k2, p1, p2, k3]");
      }
    } else {
      d.k1 = optionalNumber(root, "Camera.k1", 0);
      d.k2 = optionalNumber(root, "Camera.k2", 0);
      d.p1 = optionalNumber(root, "Camera.p1", 0);
      d.p2 = optionalNumber(root, "Camera.p2", 0);
      d.k3 = optionalNumber(root, "Camera.k3", 0);
    }
    try {
      return PinholeCamera(width, height, fx, fy, cx, cy, d);
    } catch (const Error& e) {
      throw Error(path, e.what());
    }
  } catch (const YAML::Exception& e) {
    throw Error(path, std::string("bad camera field: ") + e.msg);
  }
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
