// Dataset readers checked on rendered data, where images, depth and poses agree exactly: a reader whose
// intrinsics or pose convention is wrong (the sign of ICL-NUIM's fy, say) makes the warp below fail.
#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/io/video_source.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;
namespace fs = std::filesystem;

namespace {
// Mean absolute grey difference of frame a warped into frame b with a's depth and the poses, over pixels
// that land inside b and are not occluded there.
double warpError(const data::Frame& a, const data::Frame& b, const camera::PinholeCamera& cam) {
  cv::Mat ga, gb;
  cv::cvtColor(a.image_bgr, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b.image_bgr, gb, cv::COLOR_BGR2GRAY);
  const geometry::SE3 T_b_a = b.T_w_c_gt->inverse() * *a.T_w_c_gt;
  double sum = 0;
  int n = 0;
  for (int y = 2; y < ga.rows - 2; y += 2)
    for (int x = 2; x < ga.cols - 2; x += 2) {
      const float d = a.depth_m.at<float>(y, x);
      if (d <= 0) continue;
      const Eigen::Vector3d pb = T_b_a * cam.unproject({x, y}, d);
      if (pb.z() <= 0.1) continue;
      const Eigen::Vector2d uv = cam.project(pb);
      if (!cam.inImage(uv, 2)) continue;
      const float db = b.depth_m.at<float>(cvRound(uv.y()), cvRound(uv.x()));
      if (std::abs(db - pb.z()) > 0.02 * pb.z()) continue;  // occluded in b
      cv::Mat patch;
      cv::getRectSubPix(gb, {1, 1}, cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y())), patch,
                        CV_32F);
      sum += std::abs(patch.at<float>(0, 0) - ga.at<uchar>(y, x));
      ++n;
    }
  EXPECT_GT(n, 1000);
  return n ? sum / n : 1e9;
}

synth::SynthOptions iclLikeSequence() {
  synth::SynthOptions o;
  o.seed = 4;
  o.num_frames = 8;
  o.width = 640;
  o.height = 480;
  o.fx = 481.20;
  o.fy = 480.0;
  o.cx = 319.5;
  o.cy = 239.5;
  o.supersample = 1;
  o.motion = synth::MotionKind::Handheld;
  o.motion_options.speed_mps = 0.6;  // a few centimetres between the frames compared
  return o;
}
}  // namespace

TEST(RenderedFormats, IclNuimLayoutReprojectsWithPositiveFy) {
  test::TempDir dir;
  const synth::SynthOptions o = iclLikeSequence();
  const synth::Scene scene = synth::synthScene(o);
  const synth::CameraMotion motion = synth::synthMotion(scene, o);
  const fs::path root = dir / "living_room_traj2_frei_png";
  fs::create_directories(root / "rgb");
  fs::create_directories(root / "depth");
  std::ofstream assoc(root / "associations.txt");
  data::Trajectory gt;
  for (int i : {0, 7}) {
    const synth::FrameImages img = synth::renderFrame(scene, motion, o, i);
    cv::imwrite((root / "rgb" / (std::to_string(i) + ".png")).string(), img.bgr);
    io::writeDepthPng(root / "depth" / (std::to_string(i) + ".png"), img.depth_m, 5000.0);
    assoc << i << " depth/" << i << ".png " << i << " rgb/" << i << ".png\n";
    gt.push_back({static_cast<double>(i), motion.poseAt(i / o.fps)});
  }
  assoc.close();
  io::writeTrajectoryTum(root / "livingRoom2.gt.freiburg", gt);

  auto ds = io::openDataset(root);
  ASSERT_NE(ds->describe().find("ICL-NUIM"), std::string::npos) << ds->describe();
  const camera::PinholeCamera& cam = ds->camera();
  EXPECT_GT(cam.fy(), 0.0);
  const data::Frame a = ds->frame(0), b = ds->frame(1);
  ASSERT_TRUE(a.T_w_c_gt && b.T_w_c_gt);
  EXPECT_GT((a.T_w_c_gt->translation() - b.T_w_c_gt->translation()).norm(), 0.05);
  const double err = warpError(a, b, cam);
  EXPECT_LT(err, 4.0) << "images, depth and poses disagree under the reader's conventions";
  // The same check with the image y axis flipped (the "fy = -480" reading) fails clearly: the test can fail.
  const camera::PinholeCamera flipped(cam.width(), cam.height(), cam.fx(), cam.fy(), cam.cx(), cam.cy());
  data::Frame a_flip = a, b_flip = b;
  cv::flip(a.image_bgr, a_flip.image_bgr, 0);
  cv::flip(a.depth_m, a_flip.depth_m, 0);
  EXPECT_GT(warpError(a_flip, b_flip, flipped), 3 * err + 5);
}

TEST(RenderedFormats, SynthFolderIsATumSequenceWithConsistentGeometry) {
  test::TempDir dir;
  synth::SynthOptions o = iclLikeSequence();
  o.width = 320;
  o.height = 240;
  o.fx = o.fy = 0;
  o.cx = o.cy = -1;
  synth::writeSequence(dir / "seq", o);
  auto ds = io::openDataset(dir / "seq");
  EXPECT_NE(ds->describe().find("TUM"), std::string::npos);
  EXPECT_LT(warpError(ds->frame(0), ds->frame(7), ds->camera()), 4.0);
}

TEST(VideoSource, ReadsAVideoFileAndFailsClearly) {
  test::TempDir dir;
  const fs::path video = dir / "clip.avi";
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(64, 48));
    if (!writer.isOpened()) GTEST_SKIP() << "this OpenCV build cannot write MJPG video";
    for (int i = 0; i < 10; ++i) writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(20 * i, 100, 50)));
  }
  auto source = io::VideoSource::openFile(video, std::nullopt);
  EXPECT_EQ(source->camera().width(), 64);
  EXPECT_NEAR(source->camera().fx(), 0.9 * 64, 1e-9) << "guessed intrinsics without a camera file";
  int n = 0;
  double last_t = -1;
  while (auto f = source->next()) {
    EXPECT_EQ(f->image_bgr.size(), cv::Size(64, 48));
    EXPECT_GT(f->timestamp_s, last_t);
    last_t = f->timestamp_s;
    ++n;
  }
  EXPECT_EQ(n, 10);
  EXPECT_NEAR(last_t, 9 / 25.0, 1e-6);
  try {
    io::VideoSource::openFile(dir / "missing.mp4", std::nullopt);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.mp4"), std::string::npos);
  }
  std::ofstream(dir / "junk.avi") << "not a video";
  EXPECT_THROW(io::VideoSource::openFile(dir / "junk.avi", std::nullopt), Error);
}
