#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/open_input.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;
namespace fs = std::filesystem;

namespace {
void writeText(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// A small TUM RGB-D folder: 5 rgb frames at 30 Hz, depth 3 ms later, ground truth at 100 Hz along x.
fs::path makeTumFolder(const fs::path& root, int width = 640, int height = 480) {
  fs::create_directories(root / "rgb");
  fs::create_directories(root / "depth");
  std::string rgb = "# color images\n# timestamp filename\n", depth = "# depth\n";
  for (int i = 0; i < 5; ++i) {
    const double t = 100.0 + i / 30.0;
    char name[64];
    std::snprintf(name, sizeof(name), "%.6f.png", t);
    cv::Mat img(height, width, CV_8UC3, cv::Scalar(10 * i, 20, 30));
    cv::imwrite((root / "rgb" / name).string(), img);
    rgb += std::to_string(t) + " rgb/" + name + "\n";
    std::snprintf(name, sizeof(name), "%.6f.png", t + 0.003);
    cv::Mat d(height, width, CV_16UC1, cv::Scalar(5000 * (i + 1)));
    cv::imwrite((root / "depth" / name).string(), d);
    depth += std::to_string(t + 0.003) + " depth/" + name + "\n";
  }
  writeText(root / "rgb.txt", rgb);
  writeText(root / "depth.txt", depth);
  data::Trajectory gt;
  for (int k = 0; k <= 30; ++k)
    gt.push_back({99.99 + k * 0.01, geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(k * 0.01, 0, 0))});
  io::writeTrajectoryTum(root / "groundtruth.txt", gt);
  return root;
}
}  // namespace

TEST(TumRgbd, ReadsAssociatesAndInterpolates) {
  test::TempDir dir;
  const fs::path root = makeTumFolder(dir / "rgbd_dataset_freiburg1_test");
  auto ds = io::openDataset(root);
  ASSERT_EQ(ds->size(), 5u);
  EXPECT_TRUE(ds->hasDepth());
  EXPECT_TRUE(ds->hasGroundTruth());
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 517.3) << "fr1 calibration from the folder name";
  EXPECT_TRUE(ds->camera().isDistorted());
  const data::Frame f = ds->frame(3);
  EXPECT_NEAR(f.timestamp_s, 100.1, 1e-6);
  EXPECT_NEAR(f.depth_m.at<float>(0, 0), 4.0f, 1e-6);
  ASSERT_TRUE(f.T_w_c_gt);
  // Ground truth x = t - 99.99 at 1 m/s: interpolated, not snapped to the 100 Hz grid.
  EXPECT_NEAR(f.T_w_c_gt->translation().x(), 100.1 - 99.99, 1e-6);
  EXPECT_EQ(ds->groundTruth().size(), 5u);
}

TEST(TumRgbd, StreamingWithoutDepthKeepsItForRandomAccess) {
  test::TempDir dir;
  auto ds = io::openDataset(makeTumFolder(dir / "rgbd_dataset_freiburg1_test"));
  ds->setStreamDepth(false);
  const std::optional<data::Frame> first = ds->next();
  ASSERT_TRUE(first);
  EXPECT_TRUE(first->depth_m.empty()) << "streamed frames carry no depth";
  EXPECT_FALSE(first->image_bgr.empty());
  EXPECT_TRUE(ds->hasDepth()) << "the dataset still has depth";
  EXPECT_NEAR(ds->frame(0).depth_m.at<float>(0, 0), 1.0f, 1e-6) << "random access reads it";
  ds->setStreamDepth(true);
  const std::optional<data::Frame> second = ds->next();
  ASSERT_TRUE(second);
  ASSERT_FALSE(second->depth_m.empty());
  EXPECT_NEAR(second->depth_m.at<float>(0, 0), 2.0f, 1e-6);
}

TEST(TumRgbd, CameraYamlInTheFolderWins) {
  test::TempDir dir;
  const fs::path root = makeTumFolder(dir / "seq", 64, 48);
  camera::saveCameraYaml(root / "camera.yaml", camera::PinholeCamera(64, 48, 50, 51, 31.5, 23.5));
  auto ds = io::openDataset(root);
  EXPECT_DOUBLE_EQ(ds->camera().fy(), 51.0);
  EXPECT_EQ(ds->frame(0).image_bgr.cols, 64);
}

TEST(TumRgbd, BadInputIsAClearError) {
  test::TempDir dir;
  {
    const fs::path root = makeTumFolder(dir / "unsorted");
    writeText(root / "rgb.txt", "2.0 rgb/a.png\n1.0 rgb/b.png\n");
    const std::string msg = errorOf([&] { io::openDataset(root); });
    EXPECT_NE(msg.find("rgb.txt: line 2"), std::string::npos) << msg;
    EXPECT_NE(msg.find("unsorted"), std::string::npos) << msg;
  }
  {
    const fs::path root = makeTumFolder(dir / "dup");
    writeText(root / "rgb.txt", "1.0 rgb/a.png\n1.0 rgb/b.png\n");
    EXPECT_NE(errorOf([&] { io::openDataset(root); }).find("duplicate"), std::string::npos);
  }
  {
    const fs::path root = makeTumFolder(dir / "empty");
    writeText(root / "rgb.txt", "# nothing\n");
    const std::string msg = errorOf([&] { io::openDataset(root); });
    EXPECT_NE(msg.find("empty sequence"), std::string::npos) << msg;
  }
  {
    const fs::path root = makeTumFolder(dir / "missing_image");
    writeText(root / "rgb.txt", "1.0 rgb/gone.png\n");
    auto ds = io::openDataset(root);
    const std::string msg = errorOf([&] { ds->frame(0); });
    EXPECT_NE(msg.find("gone.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  }
  {
    const fs::path root = makeTumFolder(dir / "bad_depth");
    for (auto& e : fs::directory_iterator(root / "depth"))
      cv::imwrite(e.path().string(), cv::Mat(10, 10, CV_16UC1, cv::Scalar(1)));
    auto ds = io::openDataset(root);
    const std::string msg = errorOf([&] { ds->frame(0); });
    EXPECT_NE(msg.find("depth image is 10x10, expected 640x480"), std::string::npos) << msg;
  }
  {
    const fs::path root = makeTumFolder(dir / "bad_gt");
    writeText(root / "groundtruth.txt", "1.0 0 0 0 0 0 0 1\n1.5 0 0 0 0 1\n");
    const std::string msg = errorOf([&] { io::openDataset(root); });
    EXPECT_NE(msg.find("groundtruth.txt: line 2"), std::string::npos) << msg;
  }
  EXPECT_NE(errorOf([&] { io::openDataset(dir / "nowhere"); }).find("does not exist"), std::string::npos);
}

TEST(ImageFolder, NeedsACameraFileAndReadsInNameOrder) {
  test::TempDir dir;
  for (int i = 2; i >= 0; --i)
    cv::imwrite((dir / ("img" + std::to_string(i) + ".png")).string(), cv::Mat(24, 32, CV_8UC1, cv::Scalar(i * 50)));
  const std::string msg = errorOf([&] { io::openDataset(dir.path()); });
  EXPECT_NE(msg.find("camera.yaml"), std::string::npos) << msg;
  camera::saveCameraYaml(dir / "camera.yaml", camera::PinholeCamera(32, 24, 30, 30, 15.5, 11.5));
  auto ds = io::openDataset(dir.path());
  ASSERT_EQ(ds->size(), 3u);
  EXPECT_EQ(ds->frame(2).image_bgr.at<cv::Vec3b>(0, 0)[0], 100);
  EXPECT_FALSE(ds->hasDepth());
  // A frame of another size than the camera is a clear error.
  cv::imwrite((dir / "img3.png").string(), cv::Mat(10, 10, CV_8UC1));
  auto ds2 = io::openDataset(dir.path());
  EXPECT_NE(errorOf([&] { ds2->frame(3); }).find("the camera is 32x24"), std::string::npos);
}

TEST(ImageFolder, NumberedNamesAreReadInTheirNumbersOrderWithTheirTimestamps) {
  // `ffmpeg -i video.mp4 %d.png` writes 1.png ... 12.png: a plain name sort would read 1, 10, 11, 12, 2, ...
  test::TempDir dir;
  camera::saveCameraYaml(dir / "camera.yaml", camera::PinholeCamera(32, 24, 30, 30, 15.5, 11.5));
  for (int i = 1; i <= 12; ++i)
    cv::imwrite((dir / (std::to_string(i) + ".png")).string(), cv::Mat(24, 32, CV_8UC1, cv::Scalar(i * 10)));
  auto ds = io::openDataset(dir.path());
  ASSERT_EQ(ds->size(), 12u);
  for (size_t i = 0; i < 12; ++i) EXPECT_EQ(ds->frame(i).image_bgr.at<cv::Vec3b>(0, 0)[0], (i + 1) * 10) << i;
  // "name timestamp" lines in any order: each image takes its own line's time.
  std::string lines;
  for (int i = 12; i >= 1; --i) lines += std::to_string(i) + ".png " + std::to_string(100 + 0.5 * i) + "\n";
  writeText(dir / "times.txt", lines);
  auto timed = io::openDataset(dir.path());
  EXPECT_DOUBLE_EQ(timed->frame(0).timestamp_s, 100.5);
  EXPECT_DOUBLE_EQ(timed->frame(11).timestamp_s, 106.0);
  // An image without a line is a clear error naming it.
  writeText(dir / "times.txt", "1.png 1.0\n2.png 2.0\n");
  const std::string msg = errorOf([&] { io::openDataset(dir.path()); });
  EXPECT_NE(msg.find("no timestamp for 3.png"), std::string::npos) << msg;
}

TEST(IclNuim, NumbersGroundTruthByFrameAndDetectsOneBasedFiles) {
  test::TempDir dir;
  const fs::path root = dir / "living_room_traj0_frei_png";
  fs::create_directories(root / "rgb");
  fs::create_directories(root / "depth");
  std::string assoc, gt;
  for (int i = 0; i < 4; ++i) {
    cv::imwrite((root / "rgb" / (std::to_string(i) + ".png")).string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(i)));
    cv::imwrite((root / "depth" / (std::to_string(i) + ".png")).string(),
                cv::Mat(480, 640, CV_16UC1, cv::Scalar(10000)));
    assoc += std::to_string(i) + " depth/" + std::to_string(i) + ".png " + std::to_string(i) + " rgb/" +
             std::to_string(i) + ".png\n";
    gt += std::to_string(i + 1) + " " + std::to_string(0.1 * i) + " 0 0 0 0 0 1\n";  // numbered from 1
  }
  writeText(root / "associations.txt", assoc);
  writeText(root / "livingRoom0.gt.freiburg", gt);
  auto ds = io::openDataset(root);
  ASSERT_EQ(ds->size(), 4u);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 481.20);
  EXPECT_DOUBLE_EQ(ds->camera().fy(), 480.0);
  const data::Frame f = ds->frame(2);
  EXPECT_NEAR(f.depth_m.at<float>(5, 5), 2.0f, 1e-6);
  ASSERT_TRUE(f.T_w_c_gt);
  EXPECT_NEAR(f.T_w_c_gt->translation().x(), 0.2, 1e-9);
}

TEST(SevenScenes, AnExcerptStartingAtAnyFrameIsRead) {
  // A user's excerpt: frames 300-302 only; timestamps keep the frame numbers (frame / 30 s).
  test::TempDir dir;
  for (int i = 300; i < 303; ++i) {
    char stem[32];
    std::snprintf(stem, sizeof stem, "frame-%06d", i);
    cv::imwrite((dir / (std::string(stem) + ".color.png")).string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(i % 7)));
    cv::imwrite((dir / (std::string(stem) + ".depth.png")).string(), cv::Mat(480, 640, CV_16UC1, cv::Scalar(1500)));
    writeText(dir / (std::string(stem) + ".pose.txt"), "1 0 0 " + std::to_string(0.01 * i) + "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  }
  auto ds = io::openDataset(dir.path());
  EXPECT_EQ(ds->describe().rfind("7-Scenes", 0), 0u) << ds->describe();
  ASSERT_EQ(ds->size(), 3u);
  const data::Frame f = ds->frame(1);
  EXPECT_NEAR(f.timestamp_s, 301 / 30.0, 1e-12);
  ASSERT_TRUE(f.T_w_c_gt);
  EXPECT_NEAR(f.T_w_c_gt->translation().x(), 3.01, 1e-9);
  EXPECT_NEAR(f.depth_m.at<float>(10, 10), 1.5f, 1e-6);
}

// The layout from another camera (or resized frames): camera-intrinsics.txt holds no image size, so the
// frames give it; without any calibration the nominal 640x480 intrinsics are scaled to them.
TEST(SevenScenes, TheFramesGiveTheImageSize) {
  test::TempDir dir;
  const auto write_frames = [](const fs::path& root) {
    fs::create_directories(root);
    for (int i = 0; i < 2; ++i) {
      char stem[32];
      std::snprintf(stem, sizeof stem, "frame-%06d", i);
      cv::imwrite((root / (std::string(stem) + ".color.png")).string(), cv::Mat(240, 320, CV_8UC3, cv::Scalar(9)));
    }
  };
  write_frames(dir / "with_intrinsics");
  writeText(dir / "with_intrinsics" / "camera-intrinsics.txt", "300 0 160\n0 301 120\n0 0 1\n");
  auto ds = io::openDataset(dir / "with_intrinsics");
  EXPECT_EQ(ds->camera().width(), 320);
  EXPECT_EQ(ds->camera().height(), 240);
  EXPECT_DOUBLE_EQ(ds->camera().fy(), 301.0);
  EXPECT_EQ(ds->frame(1).image_bgr.cols, 320);

  write_frames(dir / "without");
  ds = io::openDataset(dir / "without");
  EXPECT_EQ(ds->camera().width(), 320);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 292.5);
  EXPECT_DOUBLE_EQ(ds->camera().cx(), 159.75);
}

TEST(SevenScenes, LoadsAllSixHundredFramesOfTheSharedSequence) {
  CNNSLAM_REQUIRE_SHARED(root, "data/7scenes-redkitchen-a");
  auto ds = io::openDataset(root);
  ASSERT_EQ(ds->size(), 600u);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 585.0);
  EXPECT_DOUBLE_EQ(ds->camera().cx(), 320.0);
  EXPECT_TRUE(ds->hasDepth());
  EXPECT_TRUE(ds->hasGroundTruth());
  EXPECT_EQ(ds->groundTruth().size(), 600u);
  double valid_share_sum = 0;
  for (size_t i = 0; i < ds->size(); ++i) {
    const data::Frame f = ds->frame(i);
    ASSERT_EQ(f.image_bgr.size(), cv::Size(640, 480)) << f.image_path;
    ASSERT_EQ(f.depth_m.size(), cv::Size(640, 480)) << f.image_path;
    ASSERT_TRUE(f.T_w_c_gt) << f.image_path;
    EXPECT_NEAR(f.timestamp_s, i / 30.0, 1e-12);
    valid_share_sum += cv::countNonZero(f.depth_m) / double(f.depth_m.total());
    if (i == 0) {
      // frame-000000.pose.txt, first row: 0.9093129 0.27262229 -0.31422433 -0.34045634
      // The stored rotation is orthonormal to ~4e-5 only; fromMatrix re-orthonormalises it.
      EXPECT_NEAR(f.T_w_c_gt->rotationMatrix()(0, 0), 0.9093129, 1e-4);
      EXPECT_NEAR(f.T_w_c_gt->translation().x(), -0.34045634, 1e-7);
      double min_d, max_d;
      cv::minMaxLoc(f.depth_m, &min_d, &max_d, nullptr, nullptr, f.depth_m > 0);
      EXPECT_GT(min_d, 0.3);
      EXPECT_LT(max_d, 6.0);
    }
  }
  EXPECT_GT(valid_share_sum / ds->size(), 0.7) << "Kinect depth should be valid on most pixels";
}

TEST(OpenInput, ADatasetIsASourceWithItsFramesAndAVideoThatIsNotThereIsAClearError) {
  test::TempDir dir;
  makeTumFolder(dir / "tum", 64, 48);
  io::InputSpec spec;
  spec.dataset = (dir / "tum").string();
  spec.max_frames = 3;
  camera::saveCameraYaml(dir / "cam.yaml", camera::PinholeCamera(64, 48, 60, 60, 31.5, 23.5));
  spec.calib = (dir / "cam.yaml").string();  // over the format's built-in 640x480 calibration
  const io::OpenedInput in = io::openInput(spec);
  ASSERT_NE(in.dataset, nullptr);
  EXPECT_EQ(static_cast<const io::FrameSource*>(in.dataset), in.source.get());
  EXPECT_EQ(in.dataset->size(), 3u);  // max_frames
  EXPECT_EQ(in.describe, spec.dataset);
  EXPECT_EQ(in.source->camera().width(), 64);
  EXPECT_EQ(in.source->camera().fx(), 60);

  io::InputSpec video;
  video.video = (dir / "missing.mp4").string();
  EXPECT_NE(errorOf([&] { io::openInput(video); }).find("missing.mp4"), std::string::npos);
  io::InputSpec folder;
  folder.dataset = (dir / "nothing").string();
  EXPECT_NE(errorOf([&] { io::openInput(folder); }).find("nothing"), std::string::npos);
  // Exactly one input: nothing named is not "the first camera", and two named are not "the dataset".
  EXPECT_NE(errorOf([&] { io::openInput(io::InputSpec{}); }).find("none given"), std::string::npos);
  spec.camera = 0;
  EXPECT_NE(errorOf([&] { io::openInput(spec); }).find("2 given"), std::string::npos);
}
