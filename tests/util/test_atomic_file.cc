#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "test_support.h"

namespace fs = std::filesystem;
using cnnslam::Error;
namespace util = cnnslam::util;

static std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(AtomicFile, WritesAndReplaces) {
  cnnslam::test::TempDir dir;
  const fs::path p = dir / "a.txt";
  util::writeTextAtomic(p, "first");
  EXPECT_EQ(slurp(p), "first");
  util::writeTextAtomic(p, "second");
  EXPECT_EQ(slurp(p), "second");
  // No temporary files left behind.
  int count = 0;
  for (auto& e : fs::directory_iterator(dir.path())) count += e.is_regular_file();
  EXPECT_EQ(count, 1);
}

TEST(AtomicFile, FailureKeepsThePreviousFile) {
  cnnslam::test::TempDir dir;
  const fs::path p = dir / "a.txt";
  util::writeTextAtomic(p, "complete");
  EXPECT_THROW(util::writeFileAtomic(p,
                                     [](std::ostream& out) {
                                       out << "half";
                                       throw Error("simulated failure");
                                     }),
               Error);
  EXPECT_EQ(slurp(p), "complete");
  int count = 0;
  for (auto& e : fs::directory_iterator(dir.path())) count += e.is_regular_file();
  EXPECT_EQ(count, 1) << "the temporary file must be removed";
}

TEST(AtomicFile, MissingFolderIsAClearError) {
  cnnslam::test::TempDir dir;
  const fs::path p = dir / "no_such_folder" / "a.txt";
  try {
    util::writeTextAtomic(p, "x");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_folder"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

TEST(AtomicFile, ReadOnlyFolderIsAClearError) {
  if (::geteuid() == 0) GTEST_SKIP() << "running as root: permissions do not stop writes";
  cnnslam::test::TempDir dir;
  fs::permissions(dir.path(), fs::perms::owner_read | fs::perms::owner_exec);
  EXPECT_THROW(util::writeTextAtomic(dir / "a.txt", "x"), Error);
  fs::permissions(dir.path(), fs::perms::owner_all);
}

TEST(AtomicFile, ImagesKeepTheirEncoderByExtension) {
  cnnslam::test::TempDir dir;
  cv::Mat img(4, 5, CV_16UC1, cv::Scalar(1234));
  util::writeImageAtomic(dir / "d.png", img);
  cv::Mat back = cv::imread((dir / "d.png").string(), cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(back.at<uint16_t>(2, 3), 1234);
  EXPECT_THROW(util::writeImageAtomic(dir / "x" / "d.png", img), Error);
  EXPECT_THROW(util::writeImageAtomic(dir / "e.png", cv::Mat()), Error);
}
