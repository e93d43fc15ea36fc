#include <gtest/gtest.h>

#include <fstream>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam::camera;

static void writeText(const std::filesystem::path& p, const std::string& s) { std::ofstream(p) << s; }

TEST(CameraYaml, RoundTrip) {
  cnnslam::test::TempDir dir;
  const PinholeCamera cam(640, 480, 517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
  saveCameraYaml(dir / "cam.yaml", cam);
  const PinholeCamera back = loadCameraYaml(dir / "cam.yaml");
  EXPECT_EQ(back.width(), 640);
  EXPECT_EQ(back.height(), 480);
  EXPECT_DOUBLE_EQ(back.fx(), 517.3);
  EXPECT_DOUBLE_EQ(back.cy(), 255.3);
  EXPECT_DOUBLE_EQ(back.distortion().k3, 1.1633);
}

TEST(CameraYaml, ReadsOrbSlamStyleKeys) {
  cnnslam::test::TempDir dir;
  // With and without OpenCV's "%YAML:1.0" first line (which yaml-cpp alone rejects).
  for (const std::string head : {"%YAML:1.0\n", ""}) {
    writeText(dir / "c.yaml", head + "Camera.fx: 535.4\nCamera.fy: 539.2\nCamera.cx: 320.1\nCamera.cy: 247.6\n"
                                     "Camera.width: 640\nCamera.height: 480\nCamera.k1: 0.1\n");
    const PinholeCamera cam = loadCameraYaml(dir / "c.yaml");
    EXPECT_EQ(cam.width(), 640);
    EXPECT_DOUBLE_EQ(cam.fy(), 539.2);
    EXPECT_DOUBLE_EQ(cam.distortion().k1, 0.1);
  }
}

TEST(CameraYaml, FieldsMayBeNestedUnderCamera) {
  cnnslam::test::TempDir dir;
  writeText(dir / "n.yaml", "camera:\n  width: 64\n  height: 48\n  fx: 50\n  fy: 51\n  cx: 31.5\n  cy: 23.5\n"
                            "  distortion: [0.1, 0, 0, 0]\n");
  const PinholeCamera cam = loadCameraYaml(dir / "n.yaml");
  EXPECT_EQ(cam.height(), 48);
  EXPECT_DOUBLE_EQ(cam.fy(), 51.0);
  EXPECT_DOUBLE_EQ(cam.distortion().k1, 0.1);
  EXPECT_DOUBLE_EQ(cam.distortion().k3, 0.0);
}

TEST(CameraYaml, BadFilesNameTheFileAndTheProblem) {
  cnnslam::test::TempDir dir;
  auto expectError = [&](const std::string& name, const std::string& text, const std::string& needle) {
    const auto path = dir / name;
    if (!text.empty()) writeText(path, text);
    try {
      loadCameraYaml(path);
      FAIL() << "expected an error for " << name;
    } catch (const cnnslam::Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(name), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    }
  };
  expectError("missing.yaml", "", "does not exist");
  expectError("nofx.yaml", "width: 640\nheight: 480\nfy: 1\ncx: 1\ncy: 1\n", "'fx'");
  expectError("text.yaml", "width: 640\nheight: 480\nfx: abc\nfy: 1\ncx: 1\ncy: 1\n", "not a number");
  expectError("broken.yaml", "width: [640\n", "YAML");
  expectError("neg.yaml", "width: 640\nheight: 480\nfx: -5\nfy: 1\ncx: 1\ncy: 1\n", "positive");
  expectError("dist.yaml", "width: 640\nheight: 480\nfx: 5\nfy: 5\ncx: 1\ncy: 1\ndistortion: [1, 2]\n", "distortion");
}

// The camera files under examples/ load as their comments say.
TEST(CameraYaml, TheExampleSevenScenesColourCameraLoads) {
  const PinholeCamera cam = loadCameraYaml(std::string(CNNSLAM_EXAMPLES_DIR) + "/7scenes_colour_camera.yaml");
  EXPECT_EQ(cam.width(), 640);
  EXPECT_EQ(cam.height(), 480);
  EXPECT_DOUBLE_EQ(cam.fx(), 525.0);
  EXPECT_DOUBLE_EQ(cam.fy(), 525.0);
  EXPECT_DOUBLE_EQ(cam.cx(), 320.0);
  EXPECT_DOUBLE_EQ(cam.cy(), 240.0);
}
