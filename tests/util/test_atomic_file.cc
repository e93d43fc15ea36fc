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

TEST(AtomicFile, TemporaryFilesAreRecognisedAndRemoved) {
  // What a killed run leaves: the names writeFileAtomic and writeImageAtomic use.
  EXPECT_TRUE(util::isTempFileName(".map.tmp1234_0.ply"));
  EXPECT_TRUE(util::isTempFileName(".kf_000003_depth.tmp99_12.png"));
  EXPECT_TRUE(util::isTempFileName(".run.tmp7_1.json"));
  EXPECT_TRUE(util::isTempFileName(".noext.tmp7_1"));
  EXPECT_FALSE(util::isTempFileName("map.ply"));
  EXPECT_FALSE(util::isTempFileName(".map.tmpx_0.ply"));
  EXPECT_FALSE(util::isTempFileName(".map.tmp12.ply"));
  EXPECT_FALSE(util::isTempFileName("map.tmp12_3.ply"));  // not hidden: a user's file
  EXPECT_FALSE(util::isTempFileName(".tmp1_2"));

  cnnslam::test::TempDir dir;
  fs::create_directories(dir / "keyframes");
  util::writeTextAtomic(dir / "kept.txt", "x");
  std::ofstream(dir / ".map.tmp1234_0.ply") << "half";
  std::ofstream(dir / "keyframes" / ".kf_000001_depth.tmp1234_5.png") << "half";
  std::ofstream(dir / "keyframes" / "kf_000001_depth.png") << "whole";
  EXPECT_EQ(util::removeTempFiles(dir.path()), 2);
  EXPECT_TRUE(fs::exists(dir / "kept.txt"));
  EXPECT_TRUE(fs::exists(dir / "keyframes" / "kf_000001_depth.png"));
  EXPECT_FALSE(fs::exists(dir / ".map.tmp1234_0.ply"));
  EXPECT_EQ(util::removeTempFiles(dir / "missing"), 0);
}

TEST(AtomicFile, CopyReplacesAtomically) {
  cnnslam::test::TempDir dir;
  util::writeTextAtomic(dir / "a.txt", "source");
  util::writeTextAtomic(dir / "b.txt", "old");
  util::copyFileAtomic(dir / "a.txt", dir / "b.txt");
  EXPECT_EQ(slurp(dir / "b.txt"), "source");
  try {
    util::copyFileAtomic(dir / "missing.txt", dir / "b.txt");
    FAIL() << "copying a missing file must throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.txt"), std::string::npos) << e.what();
  }
  EXPECT_EQ(slurp(dir / "b.txt"), "source");
  EXPECT_EQ(util::removeTempFiles(dir.path()), 0);
}

TEST(AtomicFile, AnOutputFileIsCheckedBeforeTheWork) {
  cnnslam::test::TempDir dir;
  EXPECT_NO_THROW(util::requireOutputFile(dir / "out.json"));
  for (const fs::path& bad : {dir / "no_such_folder" / "out.json", dir.path()}) {
    try {
      util::requireOutputFile(bad);
      FAIL() << bad << " must be refused";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    }
  }
}

TEST(AtomicFile, TemporaryFoldersAreNewAndEmpty) {
  const fs::path a = util::createTemporaryFolder("cnnslam_test_tmp_");
  const fs::path b = util::createTemporaryFolder("cnnslam_test_tmp_");
  EXPECT_NE(a, b);
  for (const fs::path& p : {a, b}) {
    EXPECT_TRUE(fs::is_directory(p));
    EXPECT_TRUE(fs::is_empty(p));
    EXPECT_EQ(p.filename().string().rfind("cnnslam_test_tmp_", 0), 0u) << p;
    fs::remove(p);
  }
}
