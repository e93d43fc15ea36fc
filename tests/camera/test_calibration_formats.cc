// The calibration files of other systems that loadCameraYaml detects and reads (docs/calibration.md).
#include <gtest/gtest.h>

#include <fstream>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam::camera;
namespace fs = std::filesystem;

namespace {
void writeText(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }

// The error loadCameraYaml throws for `path`, or "" where it reads the file.
std::string errorOf(const fs::path& path, const ImageSizeSource& size = {}) {
  try {
    loadCameraYaml(path, size);
  } catch (const cnnslam::Error& e) {
    return e.what();
  }
  return "";
}

// ORB-SLAM3's Examples/Monocular/TUM1.yaml layout (settings file version 1.0), with an inertial matrix as the
// inertial examples have one.
const std::string kOrbSlam3Tum1 = R"(%YAML:1.0

#--------------------------------------------------------------------------------------------
# Camera Parameters. Adjust them!
#--------------------------------------------------------------------------------------------
File.version: "1.0"

Camera.type: "PinHole"

# Camera calibration and distortion parameters (OpenCV)
Camera1.fx: 517.306408
Camera1.fy: 516.469215
Camera1.cx: 318.643040
Camera1.cy: 255.313989

Camera1.k1: 0.262383
Camera1.k2: -0.953104
Camera1.p1: -0.005358
Camera1.p2: 0.002628
Camera1.k3: 1.163314

Camera.width: 640
Camera.height: 480

# Camera frames per second
Camera.fps: 30

# Color order of the images (0: BGR, 1: RGB. It is ignored if images are grayscale)
Camera.RGB: 1

IMU.T_b_c1: !!opencv-matrix
   rows: 4
   cols: 4
   dt: f
   data: [1.0, 0.0, 0.0, 0.0,
          0.0, 1.0, 0.0, 0.0,
          0.0, 0.0, 1.0, 0.0,
          0.0, 0.0, 0.0, 1.0]

#--------------------------------------------------------------------------------------------
# ORB Parameters
#--------------------------------------------------------------------------------------------
ORBextractor.nFeatures: 1000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7

#--------------------------------------------------------------------------------------------
# Viewer Parameters
#--------------------------------------------------------------------------------------------
Viewer.KeyFrameSize: 0.05
Viewer.KeyFrameLineWidth: 1.0
Viewer.GraphLineWidth: 0.9
Viewer.PointSize: 2.0
Viewer.CameraSize: 0.08
Viewer.CameraLineWidth: 3.0
Viewer.ViewpointX: 0.0
Viewer.ViewpointY: -0.7
Viewer.ViewpointZ: -1.8
Viewer.ViewpointF: 500.0
)";

// ORB-SLAM2's Examples/Monocular/TUM1.yaml layout: Camera.* keys and no image size.
const std::string kOrbSlam2Tum1 = R"(%YAML:1.0

# Camera calibration and distortion parameters (OpenCV)
Camera.fx: 517.306408
Camera.fy: 516.469215
Camera.cx: 318.643040
Camera.cy: 255.313989

Camera.k1: 0.262383
Camera.k2: -0.953104
Camera.p1: -0.005358
Camera.p2: 0.002628
Camera.k3: 1.163314

# Camera frames per second
Camera.fps: 30.0

# Color order of the images (0: BGR, 1: RGB. It is ignored if images are grayscale)
Camera.RGB: 1

ORBextractor.nFeatures: 1000
)";

// What ROS's camera_calibration writes (ost.yaml).
const std::string kRosCameraInfo = R"(image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [517.306408, 0.000000, 318.643040, 0.000000, 516.469215, 255.313989, 0.000000, 0.000000, 1.000000]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.262383, -0.953104, -0.005358, 0.002628, 1.163314]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.000000, 0.000000, 0.000000, 0.000000, 1.000000, 0.000000, 0.000000, 0.000000, 1.000000]
projection_matrix:
  rows: 3
  cols: 4
  data: [530.0, 0.000000, 318.0, 0.000000, 0.000000, 529.0, 255.0, 0.000000, 0.000000, 0.000000, 1.000000, 0.000000]
)";

void expectTum1(const PinholeCamera& cam) {
  EXPECT_EQ(cam.width(), 640);
  EXPECT_EQ(cam.height(), 480);
  EXPECT_DOUBLE_EQ(cam.fx(), 517.306408);
  EXPECT_DOUBLE_EQ(cam.fy(), 516.469215);
  EXPECT_DOUBLE_EQ(cam.cx(), 318.643040);
  EXPECT_DOUBLE_EQ(cam.cy(), 255.313989);
  EXPECT_DOUBLE_EQ(cam.distortion().k1, 0.262383);
  EXPECT_DOUBLE_EQ(cam.distortion().k2, -0.953104);
  EXPECT_DOUBLE_EQ(cam.distortion().p1, -0.005358);
  EXPECT_DOUBLE_EQ(cam.distortion().p2, 0.002628);
  EXPECT_DOUBLE_EQ(cam.distortion().k3, 1.163314);
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST(CalibrationFormats, OrbSlam3SettingsVersion1) {
  cnnslam::test::TempDir dir;
  writeText(dir / "TUM1.yaml", kOrbSlam3Tum1);
  expectTum1(loadCameraYaml(dir / "TUM1.yaml"));
  // A rectified stereo file: Camera1 intrinsics without distortion.
  std::string rectified = replaced(kOrbSlam3Tum1, "\"PinHole\"", "\"Rectified\"");
  rectified = replaced(rectified, "Camera1.k1: 0.262383\n", "");
  writeText(dir / "rect.yaml", rectified);
  const PinholeCamera rect = loadCameraYaml(dir / "rect.yaml");
  EXPECT_DOUBLE_EQ(rect.distortion().k1, 0.0);
  EXPECT_DOUBLE_EQ(rect.distortion().k2, -0.953104);
  // Fisheye is refused by name.
  writeText(dir / "kb.yaml", replaced(kOrbSlam3Tum1, "\"PinHole\"", "\"KannalaBrandt8\""));
  const std::string msg = errorOf(dir / "kb.yaml");
  EXPECT_TRUE(contains(msg, "kb.yaml: Camera.type 'KannalaBrandt8' is not supported")) << msg;
  writeText(dir / "v2.yaml", replaced(kOrbSlam3Tum1, "\"1.0\"", "\"2.0\""));
  EXPECT_TRUE(contains(errorOf(dir / "v2.yaml"), "File.version '2.0'")) << errorOf(dir / "v2.yaml");
}

TEST(CalibrationFormats, OrbSlam2SettingsTakeTheImageSizeFromTheCaller) {
  cnnslam::test::TempDir dir;
  writeText(dir / "TUM1.yaml", kOrbSlam2Tum1);
  const std::string msg = errorOf(dir / "TUM1.yaml");
  EXPECT_TRUE(contains(msg, "TUM1.yaml: this calibration has no image size: an ORB-SLAM2 settings file")) << msg;
  expectTum1(loadCameraYaml(dir / "TUM1.yaml", ImageSize{640, 480}));
  // With Camera.width / Camera.height (ORB-SLAM3's files before version 1.0) the file's own size is used.
  writeText(dir / "sized.yaml", kOrbSlam2Tum1 + "Camera.type: \"PinHole\"\nCamera.width: 640\nCamera.height: 480\n");
  int asked = 0;
  expectTum1(loadCameraYaml(dir / "sized.yaml", [&] {
    ++asked;
    return std::optional<ImageSize>(ImageSize{320, 240});
  }));
  EXPECT_EQ(asked, 0) << "the caller is asked only where the file has no size";
}

TEST(CalibrationFormats, RosCameraInfo) {
  cnnslam::test::TempDir dir;
  writeText(dir / "ost.yaml", kRosCameraInfo);
  expectTum1(loadCameraYaml(dir / "ost.yaml"));
  // rational_polynomial is the same camera where k4, k5, k6 are 0, and refused otherwise.
  const std::string rational = replaced(replaced(kRosCameraInfo, "plumb_bob", "rational_polynomial"),
                                        "1.163314]", "1.163314, 0, 0, 0]");
  writeText(dir / "rational0.yaml", rational);
  expectTum1(loadCameraYaml(dir / "rational0.yaml"));
  writeText(dir / "rational.yaml", replaced(rational, "1.163314, 0, 0, 0]", "1.163314, 0.01, 0, 0]"));
  std::string msg = errorOf(dir / "rational.yaml");
  EXPECT_TRUE(contains(msg, "rational.yaml: distortion_model 'rational_polynomial' with a non-zero coefficient 6"))
      << msg;
  writeText(dir / "fisheye.yaml", replaced(kRosCameraInfo, "plumb_bob", "equidistant"));
  msg = errorOf(dir / "fisheye.yaml");
  EXPECT_TRUE(contains(msg, "distortion_model 'equidistant' is not supported")) << msg;
  writeText(dir / "skew.yaml", replaced(kRosCameraInfo, "517.306408, 0.000000,", "517.306408, 0.5,"));
  msg = errorOf(dir / "skew.yaml");
  EXPECT_TRUE(contains(msg, "key 'camera_matrix.data' has a skew")) << msg;
  writeText(dir / "inf.yaml", replaced(kRosCameraInfo, "-0.953104", ".inf"));
  msg = errorOf(dir / "inf.yaml");
  EXPECT_TRUE(contains(msg, "key 'distortion_coefficients.data' item 2 (k2) is not a finite number: '.inf'")) << msg;
}

TEST(CalibrationFormats, RosCameraInfoMessageAndOpenCvCalibrationOutput) {
  cnnslam::test::TempDir dir;
  // `ros2 topic echo --once /camera_info`.
  writeText(dir / "echo.yaml", "header:\n  stamp:\n    sec: 1\n    nanosec: 0\n  frame_id: camera\nheight: 480\n"
                               "width: 640\ndistortion_model: plumb_bob\nd:\n- 0.262383\n- -0.953104\n- -0.005358\n"
                               "- 0.002628\n- 1.163314\nk:\n- 517.306408\n- 0.0\n- 318.643040\n- 0.0\n- 516.469215\n"
                               "- 255.313989\n- 0.0\n- 0.0\n- 1.0\nbinning_x: 0\n---\n");
  expectTum1(loadCameraYaml(dir / "echo.yaml"));
  // OpenCV's calibration sample (FileStorage, matrices tagged !!opencv-matrix), no distortion_model.
  writeText(dir / "out_camera_data.yml",
            "%YAML:1.0\n---\ncalibration_time: \"Mon 01 Jan 2024\"\nimage_width: 640\nimage_height: 480\n"
            "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 517.306408, 0., "
            "318.643040, 0.,\n       516.469215, 255.313989, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n"
            "   rows: 5\n   cols: 1\n   dt: d\n   data: [ 0.262383, -0.953104, -0.005358, 0.002628, 1.163314 ]\n"
            "avg_reprojection_error: 0.31\n");
  expectTum1(loadCameraYaml(dir / "out_camera_data.yml"));
}

TEST(CalibrationFormats, DsoCameraTxtWithRelativeValues) {
  cnnslam::test::TempDir dir;
  // Relative values (cx, cy < 1) are scaled by the image size, and the principal point moved by half a pixel.
  writeText(dir / "camera.txt", "RadTan 0.8083 1.0761 0.4978 0.5320 0.2624 -0.9531 -0.0054 0.0026\n640 480\n"
                                "crop\n640 480\n");
  const PinholeCamera cam = loadCameraYaml(dir / "camera.txt");
  EXPECT_EQ(cam.width(), 640);
  EXPECT_EQ(cam.height(), 480);
  EXPECT_DOUBLE_EQ(cam.fx(), 0.8083 * 640);
  EXPECT_DOUBLE_EQ(cam.fy(), 1.0761 * 480);
  EXPECT_DOUBLE_EQ(cam.cx(), 0.4978 * 640 - 0.5);
  EXPECT_DOUBLE_EQ(cam.cy(), 0.5320 * 480 - 0.5);
  EXPECT_DOUBLE_EQ(cam.distortion().k1, 0.2624);
  EXPECT_DOUBLE_EQ(cam.distortion().p2, 0.0026);
  EXPECT_DOUBLE_EQ(cam.distortion().k3, 0.0);
}

TEST(CalibrationFormats, DsoCameraTxtInPixels) {
  cnnslam::test::TempDir dir;
  // DSO's older layout (8 numbers, no model name), and its Pinhole line whose fifth value is 0. Lines 3-4 asking
  // for another output size are ignored (with a warning).
  writeText(dir / "radtan.txt", "517.3 516.5 318.6 255.3 0.2624 -0.9531 -0.0054 0.0026\r\n640 480\r\nnone\r\n"
                                "640 480\r\n");
  const PinholeCamera radtan = loadCameraYaml(dir / "radtan.txt");
  EXPECT_DOUBLE_EQ(radtan.fx(), 517.3);
  EXPECT_DOUBLE_EQ(radtan.cy(), 255.3);
  EXPECT_DOUBLE_EQ(radtan.distortion().k2, -0.9531);
  writeText(dir / "pinhole.txt", "Pinhole 517.3 516.5 318.6 255.3 0\n640 480\ncrop\n320 240\n");
  const PinholeCamera pinhole = loadCameraYaml(dir / "pinhole.txt");
  EXPECT_EQ(pinhole.width(), 640);
  EXPECT_DOUBLE_EQ(pinhole.fy(), 516.5);
  EXPECT_FALSE(pinhole.isDistorted());
  // DSO's other models are refused by name; five numbers with a non-zero fifth are its FOV model.
  writeText(dir / "fov.txt", "0.349153 0.436593 0.493140 0.499021 0.933271\n1280 1024\ncrop\n640 480\n");
  std::string msg = errorOf(dir / "fov.txt");
  EXPECT_TRUE(contains(msg, "fov.txt: line 1: a 5th value of '0.933271' means DSO's FOV (ATAN) model")) << msg;
  writeText(dir / "kb.txt", "KannalaBrandt 0.5 0.5 0.5 0.5 0 0 0 0\n640 480\n");
  msg = errorOf(dir / "kb.txt");
  EXPECT_TRUE(contains(msg, "DSO's 'KannalaBrandt' camera model is not supported")) << msg;
  writeText(dir / "seven.txt", "517.3 516.5 318.6 255.3 0.1 0.2 0.3\n640 480\n");
  msg = errorOf(dir / "seven.txt");
  EXPECT_TRUE(contains(msg, "seven.txt: line 1: expected fx fy cx cy") && contains(msg, "not 7 numbers")) << msg;
}

TEST(CalibrationFormats, DroidSlamLineNeedsTheImageSizeFromTheCaller) {
  cnnslam::test::TempDir dir;
  writeText(dir / "tum3.txt", "535.4 539.2 320.1 247.6\n");
  writeText(dir / "tum1.txt", "517.306408 516.469215 318.643040 255.313989 0.262383 -0.953104 -0.005358 0.002628 "
                              "1.163314\n");
  std::string msg = errorOf(dir / "tum1.txt");
  EXPECT_TRUE(contains(msg, "tum1.txt: this calibration has no image size: a DROID-SLAM calibration line")) << msg;
  msg = errorOf(dir / "tum1.txt", [] { return std::optional<ImageSize>(); });
  EXPECT_TRUE(contains(msg, "this calibration has no image size")) << msg;
  expectTum1(loadCameraYaml(dir / "tum1.txt", ImageSize{640, 480}));
  const PinholeCamera tum3 = loadCameraYaml(dir / "tum3.txt", ImageSize{640, 480});
  EXPECT_DOUBLE_EQ(tum3.fx(), 535.4);
  EXPECT_DOUBLE_EQ(tum3.cy(), 247.6);
  EXPECT_FALSE(tum3.isDistorted());
  // Relative values without the image size line cannot be DROID-SLAM's.
  writeText(dir / "rel.txt", "0.8 1.07 0.49 0.53\n");
  msg = errorOf(dir / "rel.txt", [] { return std::optional<ImageSize>(ImageSize{640, 480}); });
  EXPECT_TRUE(contains(msg, "look like DSO's relative values")) << msg;
}

TEST(CalibrationFormats, MissingKeysNameTheFileTheKeyAndTheFormat) {
  cnnslam::test::TempDir dir;
  writeText(dir / "cam.yaml", replaced(kOrbSlam3Tum1, "Camera1.fx: 517.306408\n", ""));
  EXPECT_EQ(errorOf(dir / "cam.yaml"),
            (dir / "cam.yaml").string() + ": missing key 'Camera1.fx' (an ORB-SLAM3 settings file)");
  writeText(dir / "noheight.yaml", replaced(kOrbSlam3Tum1, "Camera.height: 480\n", ""));
  EXPECT_TRUE(contains(errorOf(dir / "noheight.yaml"), "missing key 'Camera.height' (an ORB-SLAM3 settings file)"));
  writeText(dir / "ros.yaml", replaced(kRosCameraInfo, "image_height: 480\n", ""));
  EXPECT_TRUE(contains(errorOf(dir / "ros.yaml"), "ros.yaml: missing key 'image_height' (a ROS camera_info file)"));
  writeText(dir / "rosdata.yaml", replaced(kRosCameraInfo, "  data: [517.306408", "  values: [517.306408"));
  EXPECT_TRUE(contains(errorOf(dir / "rosdata.yaml"), "missing key 'camera_matrix.data' (a ROS camera_info file)"));
  writeText(dir / "dso.txt", "0.8 1.07 0.49 0.53 0\n640\n");
  EXPECT_TRUE(contains(errorOf(dir / "dso.txt"), "dso.txt: line 2: expected the image size 'width height'"));
}

TEST(CalibrationFormats, NonFiniteNumbersAreErrorsNamingTheKey) {
  cnnslam::test::TempDir dir;
  writeText(dir / "orb3.yaml", replaced(kOrbSlam3Tum1, "Camera1.k1: 0.262383", "Camera1.k1: .nan"));
  std::string msg = errorOf(dir / "orb3.yaml");
  EXPECT_TRUE(contains(msg, "orb3.yaml: key 'Camera1.k1' is not a finite number: '.nan' (an ORB-SLAM3 settings file)"))
      << msg;
  writeText(dir / "orb2.yaml", replaced(kOrbSlam2Tum1, "Camera.p2: 0.002628", "Camera.p2: nan"));
  msg = errorOf(dir / "orb2.yaml", ImageSizeSource([] { return std::optional<ImageSize>(ImageSize{640, 480}); }));
  EXPECT_TRUE(contains(msg, "key 'Camera.p2' is not a finite number: 'nan'")) << msg;
  writeText(dir / "own.yaml", "width: 640\nheight: 480\nfx: 500\nfy: 500\ncx: 319.5\ncy: 239.5\n"
                              "distortion: [0.1, -0.2, 0, .nan, 0]\n");
  msg = errorOf(dir / "own.yaml");
  EXPECT_TRUE(contains(msg, "key 'distortion' item 4 (p2) is not a finite number")) << msg;
  writeText(dir / "cy.yaml", "width: 640\nheight: 480\nfx: 500\nfy: 500\ncx: 319.5\ncy: -.inf\n");
  msg = errorOf(dir / "cy.yaml");
  EXPECT_TRUE(contains(msg, "key 'cy' is not a finite number")) << msg;
  writeText(dir / "dso.txt", "RadTan 517.3 516.5 318.6 255.3 0.26 inf 0 0\n640 480\n");
  msg = errorOf(dir / "dso.txt");
  EXPECT_TRUE(contains(msg, "dso.txt: line 1: k2 is not a finite number: 'inf' (a DSO camera.txt)")) << msg;
  writeText(dir / "droid.txt", "517.3 1e999 318.6 255.3\n");
  msg = errorOf(dir / "droid.txt", ImageSizeSource([] { return std::optional<ImageSize>(ImageSize{640, 480}); }));
  EXPECT_TRUE(contains(msg, "line 1: fy is not a finite number: '1e999' (a DROID-SLAM calibration)")) << msg;
}

TEST(CalibrationFormats, ImageSizesMustBeWholeAndInRange) {
  cnnslam::test::TempDir dir;
  writeText(dir / "big.yaml", replaced(kOrbSlam3Tum1, "Camera.width: 640", "Camera.width: 3e9"));
  std::string msg = errorOf(dir / "big.yaml");
  EXPECT_TRUE(contains(msg, "big.yaml: key 'Camera.width' must be a whole number of pixels from 1 to 100000, not "
                            "'3e9' (an ORB-SLAM3 settings file)"))
      << msg;
  writeText(dir / "half.yaml", "width: 640.5\nheight: 480\nfx: 500\nfy: 500\ncx: 319.5\ncy: 239.5\n");
  EXPECT_TRUE(contains(errorOf(dir / "half.yaml"), "key 'width' must be a whole number")) << errorOf(dir / "half.yaml");
  writeText(dir / "zero.yaml", replaced(kRosCameraInfo, "image_height: 480", "image_height: 0"));
  EXPECT_TRUE(contains(errorOf(dir / "zero.yaml"), "key 'image_height' must be a whole number"));
  writeText(dir / "big.txt", "517.3 516.5 318.6 255.3 0\n3e9 480\n");
  msg = errorOf(dir / "big.txt");
  EXPECT_TRUE(contains(msg, "big.txt: line 2: width must be a whole number of pixels from 1 to 100000, not '3e9'"))
      << msg;
}

TEST(CalibrationFormats, FocalLengthsMustBePositive) {
  cnnslam::test::TempDir dir;
  writeText(dir / "orb.yaml", replaced(kOrbSlam3Tum1, "Camera1.fy: 516.469215", "Camera1.fy: 0"));
  EXPECT_TRUE(contains(errorOf(dir / "orb.yaml"), "key 'Camera1.fy' must be positive, not '0'"));
  writeText(dir / "ros.yaml", replaced(kRosCameraInfo, "[517.306408,", "[-517.306408,"));
  EXPECT_TRUE(contains(errorOf(dir / "ros.yaml"), "focal lengths must be positive"));
  writeText(dir / "dso.txt", "-0.8 1.07 0.49 0.53 0\n640 480\n");
  EXPECT_TRUE(contains(errorOf(dir / "dso.txt"), "line 1: fx must be positive, not '-0.8'"));
}

TEST(CalibrationFormats, UnknownFilesSayWhichFormatsAreRead) {
  cnnslam::test::TempDir dir;
  writeText(dir / "kalibr.yaml", "cam0:\n  camera_model: pinhole\n  intrinsics: [517.3, 516.5, 318.6, 255.3]\n"
                                 "  resolution: [640, 480]\n");
  writeText(dir / "notes.txt", "my camera is a webcam\n");
  writeText(dir / "empty.yaml", "");
  for (const char* name : {"kalibr.yaml", "notes.txt", "empty.yaml"}) {
    const std::string msg = errorOf(dir / name);
    EXPECT_TRUE(contains(msg, std::string(name) + ": not a camera calibration of a type cnnslam reads")) << msg;
    for (const char* format : {"ORB-SLAM3", "ORB-SLAM2", "ROS camera_info", "DSO camera.txt", "DROID-SLAM"})
      EXPECT_TRUE(contains(msg, format)) << msg;
  }
}
