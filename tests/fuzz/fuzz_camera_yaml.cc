// Camera calibrations (camera::loadCameraYaml): cnnslam's YAML, ORB-SLAM2/3 settings, ROS camera_info, DSO and
// DROID-SLAM text, detected from the content.
#include <cmath>

#include "cnnslam/camera/camera_yaml.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cnnslam;
  const auto path = fuzz::writeInput(data, size, "camera.yaml");
  fuzz::expectValueOrError([&] {
    const camera::PinholeCamera cam = camera::loadCameraYaml(path, camera::ImageSize{640, 480});
    // What the reader promises every caller: a usable camera.
    if (cam.width() < 1 || cam.height() < 1 || !(cam.fx() > 0) || !(cam.fy() > 0) || !std::isfinite(cam.fx()) ||
        !std::isfinite(cam.fy()) || !std::isfinite(cam.cx()) || !std::isfinite(cam.cy()))
      std::abort();
    for (double k : cam.distortion().asArray())
      if (!std::isfinite(k)) std::abort();
  });
  return 0;
}
