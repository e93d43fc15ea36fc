// The dataset readers give a calibration without an image size (DROID-SLAM's one line) their frames' size.
#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "cnnslam/io/frame_source.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;
namespace fs = std::filesystem;

namespace {
void writeText(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }
}  // namespace

TEST(CalibrationCallers, ImageFolderGivesADroidLineItsImageSize) {
  test::TempDir dir;
  for (int i = 0; i < 2; ++i)
    cv::imwrite((dir / ("img" + std::to_string(i) + ".png")).string(), cv::Mat(24, 32, CV_8UC3, cv::Scalar(i)));
  writeText(dir / "calib.txt", "30 31 15.5 11.5\n");
  io::DatasetOptions options;
  options.camera_yaml = (dir / "calib.txt").string();
  const auto ds = io::openDataset(dir.path(), options);
  EXPECT_EQ(ds->camera().width(), 32);
  EXPECT_EQ(ds->camera().height(), 24);
  EXPECT_DOUBLE_EQ(ds->camera().fy(), 31.0);
  EXPECT_EQ(ds->frame(1).image_bgr.cols, 32);
}

TEST(CalibrationCallers, TumFolderGivesADroidLineItsImageSize) {
  test::TempDir dir;
  fs::create_directories(dir / "seq" / "rgb");
  std::string list;
  for (int i = 0; i < 3; ++i) {
    const std::string name = std::to_string(100 + i) + ".png";
    cv::imwrite((dir / "seq" / "rgb" / name).string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(i)));
    list += std::to_string(100.0 + i / 30.0) + " rgb/" + name + "\n";
  }
  writeText(dir / "seq" / "rgb.txt", list);
  // The folder's own camera.yaml may be any of the formats; here a DROID-SLAM line with distortion.
  writeText(dir / "seq" / "camera.yaml", "50 51 31.5 23.5 0.1 -0.2 0 0 0.05\n");
  const auto ds = io::openDataset(dir / "seq");
  EXPECT_EQ(ds->camera().width(), 64);
  EXPECT_EQ(ds->camera().height(), 48);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 50.0);
  EXPECT_DOUBLE_EQ(ds->camera().distortion().k3, 0.05);
}

TEST(CalibrationCallers, AnEmptyFolderCannotGiveTheSize) {
  test::TempDir dir;
  writeText(dir / "camera.yaml", "30 31 15.5 11.5\n");
  try {
    io::openDataset(dir.path());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("camera.yaml: this calibration has no image size"), std::string::npos) << msg;
  }
}
