// Uses the installed library: the configuration of a System, a camera, a pose. Prints "ok" when they agree.
#include <cstdio>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"
#include "cnnslam/system/system_config.h"

int main() {
  cnnslam::system::SystemConfig config;
  const std::string yaml = cnnslam::system::configToYaml(config);
  cnnslam::system::SystemConfig read;
  cnnslam::system::applyConfigYaml(yaml, read, "dump");
  const cnnslam::camera::PinholeCamera cam(640, 480, 525, 525, 319.5, 239.5);
  const cnnslam::geometry::SE3 T = cnnslam::geometry::SE3::exp(cnnslam::geometry::SE3::Tangent::Constant(0.1));
  const bool ok = read.width == config.width && cam.width() == 640 && (T * T.inverse()).log().norm() < 1e-12;
  std::printf("%s\n", ok ? "ok" : "wrong");
  return ok ? 0 : 1;
}
