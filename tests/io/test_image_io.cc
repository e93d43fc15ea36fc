#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "cnnslam/io/image_io.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;
namespace fs = std::filesystem;

static void truncateFile(const fs::path& p, double keep) {
  const auto size = fs::file_size(p);
  fs::resize_file(p, static_cast<uintmax_t>(size * keep));
}

static void expectErrorContaining(const std::function<void()>& f, const std::string& a, const std::string& b) {
  try {
    f();
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(a), std::string::npos) << msg;
    EXPECT_NE(msg.find(b), std::string::npos) << msg;
  }
}

TEST(ImageIo, DepthPngRoundTripAndInvalidMarkers) {
  test::TempDir dir;
  cv::Mat d(4, 6, CV_32FC1, cv::Scalar(1.2346f));
  d.at<float>(1, 1) = 0.0f;
  d.at<float>(2, 2) = std::numeric_limits<float>::quiet_NaN();
  io::writeDepthPng(dir / "d.png", d, 5000.0);
  const cv::Mat back = io::readDepthImage(dir / "d.png", 5000.0, {6, 4});
  EXPECT_NEAR(back.at<float>(0, 0), 1.2346f, 1e-4);
  EXPECT_EQ(back.at<float>(1, 1), 0.0f);
  EXPECT_EQ(back.at<float>(2, 2), 0.0f);
  cv::Mat raw(4, 6, CV_16UC1, cv::Scalar(65535));
  cv::imwrite((dir / "sat.png").string(), raw);
  EXPECT_EQ(io::readDepthImage(dir / "sat.png", 1000.0).at<float>(0, 0), 0.0f) << "65535 means no reading";
}

TEST(ImageIo, BadImagesAreClearErrors) {
  test::TempDir dir;
  cv::Mat img(120, 160, CV_8UC3);
  cv::randu(img, 0, 255);
  cv::imwrite((dir / "a.png").string(), img);
  cv::imwrite((dir / "a.jpg").string(), img);
  EXPECT_EQ(io::readColorImage(dir / "a.png").size(), img.size());
  EXPECT_EQ(io::readColorImage(dir / "a.jpg").type(), CV_8UC3);

  expectErrorContaining([&] { io::readColorImage(dir / "none.png"); }, "none.png", "does not exist");
  fs::copy_file(dir / "a.png", dir / "t.png");
  truncateFile(dir / "t.png", 0.6);
  expectErrorContaining([&] { io::readColorImage(dir / "t.png"); }, "t.png", "truncated PNG");
  fs::copy_file(dir / "a.jpg", dir / "t.jpg");
  truncateFile(dir / "t.jpg", 0.6);
  expectErrorContaining([&] { io::readColorImage(dir / "t.jpg"); }, "t.jpg", "truncated JPEG");
  // Cut short with an end-of-image marker written after the cut: the marker is there, the data is not.
  fs::copy_file(dir / "a.jpg", dir / "e.jpg");
  truncateFile(dir / "e.jpg", 0.6);
  std::ofstream(dir / "e.jpg", std::ios::binary | std::ios::app) << "\xFF\xD9";
  expectErrorContaining([&] { io::readColorImage(dir / "e.jpg"); }, "e.jpg", "ends early");
  expectErrorContaining([&] { io::readDepthImage(dir / "e.jpg", 1.0, {}); }, "e.jpg", "ends early");
  // The same bytes, whole: read (the check does not refuse good files).
  EXPECT_EQ(io::readColorImage(dir / "a.jpg").size(), img.size());
  std::ofstream(dir / "junk.png") << "this is not a png at all, but it is long enough....IEND1234";
  expectErrorContaining([&] { io::readColorImage(dir / "junk.png"); }, "junk.png", "cannot decode");
  std::ofstream(dir / "empty.png");
  expectErrorContaining([&] { io::readColorImage(dir / "empty.png"); }, "empty.png", "empty");

  cv::Mat depth(100, 100, CV_16UC1, cv::Scalar(1000));
  cv::imwrite((dir / "d.png").string(), depth);
  expectErrorContaining([&] { io::readDepthImage(dir / "d.png", 5000.0, {160, 120}); }, "d.png",
                        "expected 160x120");
}

// A corrupt header that claims a huge image must be refused before a decoder allocates for it (OpenCV's own
// limit is 2^30 pixels: 3 GiB for a colour image); a fuzz input (tests/fuzz/) can claim any size.
TEST(ImageIo, AHeaderClaimingOver100MegapixelsIsRefusedBeforeDecoding) {
  test::TempDir dir;
  cv::Mat img(24, 32, CV_8UC3);
  cv::randu(img, 0, 255);
  const auto patched = [&](const std::string& ext, const std::function<void(std::vector<uchar>&)>& patch) {
    std::vector<uchar> bytes;
    cv::imencode(ext, img, bytes);
    patch(bytes);
    const fs::path path = dir / ("huge" + ext);
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return path;
  };
  const auto be16 = [](std::vector<uchar>& b, size_t at, unsigned v) {
    b[at] = static_cast<uchar>(v >> 8);
    b[at + 1] = static_cast<uchar>(v);
  };
  // PNG: IHDR's width and height (bytes 16-23, big-endian), 20000 x 20000; the CRC is not the point.
  const auto png = patched(".png", [&](std::vector<uchar>& b) {
    for (size_t at : {16u, 20u}) {
      b[at] = b[at + 1] = 0;
      be16(b, at + 2, 20000);
    }
  });
  // JPEG: the baseline frame header (FF C0, length, precision, height, width).
  const auto jpg = patched(".jpg", [&](std::vector<uchar>& b) {
    for (size_t i = 0; i + 9 < b.size(); ++i)
      if (b[i] == 0xFF && b[i + 1] == 0xC0) {
        be16(b, i + 5, 20000);
        be16(b, i + 7, 20000);
        break;
      }
  });
  expectErrorContaining([&] { io::readColorImage(png); }, "huge.png", "20000x20000 pixels, over the 100-megapixel");
  expectErrorContaining([&] { io::readColorImage(jpg); }, "huge.jpg", "20000x20000 pixels, over the 100-megapixel");
  expectErrorContaining([&] { io::readDepthImage(png, 5000.0); }, "huge.png", "100-megapixel");
  // TIFF (float depth): ImageWidth and ImageLength in the first directory, either byte order.
  for (const bool little : {true, false}) {
    std::vector<uchar> t = little ? std::vector<uchar>{'I', 'I', 42, 0, 8, 0, 0, 0} : std::vector<uchar>{'M', 'M', 0, 42, 0, 0, 0, 8};
    const auto put16 = [&](unsigned v) {
      t.push_back(static_cast<uchar>(little ? v : v >> 8));
      t.push_back(static_cast<uchar>(little ? v >> 8 : v));
    };
    const auto put32 = [&](std::uint32_t v) {
      for (int i = 0; i < 4; ++i) t.push_back(static_cast<uchar>(v >> (8 * (little ? i : 3 - i))));
    };
    put16(2);
    for (unsigned tag : {256u, 257u}) {
      put16(tag);
      put16(4);  // LONG
      put32(1);
      put32(30000);
    }
    put32(0);
    const fs::path tif = dir / (little ? "huge_le.tif" : "huge_be.tif");
    std::ofstream(tif, std::ios::binary).write(reinterpret_cast<const char*>(t.data()), static_cast<std::streamsize>(t.size()));
    expectErrorContaining([&] { io::readDepthImage(tif, 1.0); }, tif.filename().string(), "30000x30000 pixels, over the 100-megapixel");
  }
  // An ordinary float TIFF still reads.
  cv::Mat depth(24, 32, CV_32F, cv::Scalar(1.5f));
  ASSERT_TRUE(cv::imwrite((dir / "ok.tif").string(), depth));
  EXPECT_EQ(io::readDepthImage(dir / "ok.tif", 1.0).size(), depth.size());
  // The limit is on pixels, not on files: an ordinary image still reads.
  cv::imwrite((dir / "ok.png").string(), img);
  EXPECT_EQ(io::readColorImage(dir / "ok.png").size(), img.size());
}
