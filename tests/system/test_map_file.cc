// The map format: what is saved reads back the same; a missing file, another version, truncated depth or
// another camera is an error naming the file.
#include "cnnslam/system/map_file.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cnnslam/util/error.h"
#include "test_support.h"

using namespace cnnslam;
namespace fs = std::filesystem;

namespace {

system::SavedMap smallMap() {
  system::SavedMap map;
  map.camera = camera::PinholeCamera(40, 30, 35, 35, 19.5, 14.5);
  for (int id : {3, 7}) {
    system::MapKeyframe k;
    k.id = id;
    k.timestamp_s = 0.5 * id;
    k.T_w_kf = geometry::SE3(geometry::SO3::exp(Eigen::Vector3d(0.1, -0.2, 0.3 * id)), Eigen::Vector3d(id, 2, -1));
    k.depth_m = cv::Mat(30, 40, CV_32F);
    cv::randu(k.depth_m, 0.5, 4.0);
    k.depth_var_m2 = k.depth_m * 0.01f;
    k.gray8 = cv::Mat(30, 40, CV_8U);
    cv::randu(k.gray8, 0, 255);
    if (id == 3) k.gray8_detail = cv::Mat(60, 80, CV_8U, cv::Scalar(9));
    map.keyframes.push_back(k);
  }
  return map;
}

std::string errorOf(const fs::path& dir) {
  try {
    system::loadMap(dir);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(MapFile, WhatIsSavedReadsBackTheSame) {
  test::TempDir dir("cnnslam_map");
  const system::SavedMap map = smallMap();
  system::saveMap(dir / "m", map);
  const system::SavedMap read = system::loadMap(dir / "m");
  ASSERT_EQ(read.keyframes.size(), 2u);
  EXPECT_NO_THROW(system::checkMapCamera(dir / "m", read, map.camera));
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& a = map.keyframes[i];
    const auto& b = read.keyframes[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_DOUBLE_EQ(a.timestamp_s, b.timestamp_s);
    EXPECT_LT((a.T_w_kf.matrix() - b.T_w_kf.matrix()).norm(), 1e-12);
    EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a.depth_var_m2, b.depth_var_m2, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a.gray8, b.gray8, cv::NORM_INF), 0.0);
    EXPECT_EQ(a.gray8_detail.empty(), b.gray8_detail.empty());
  }
  EXPECT_THROW(system::checkMapCamera(dir / "m", read, camera::PinholeCamera(40, 30, 36, 35, 19.5, 14.5)), Error);
}

TEST(MapFile, BadMapsAreErrorsNamingTheFile) {
  test::TempDir dir("cnnslam_map");
  EXPECT_NE(errorOf(dir / "none").find("map.json"), std::string::npos);
  system::saveMap(dir / "m", smallMap());
  // Another version.
  nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / "m" / "map.json"));
  j["version"] = system::kMapFormatVersion + 1;
  std::ofstream(dir / "m" / "map.json") << j.dump();
  EXPECT_NE(errorOf(dir / "m").find("map format version"), std::string::npos) << errorOf(dir / "m");
  j["version"] = system::kMapFormatVersion;
  std::ofstream(dir / "m" / "map.json") << j.dump();
  // A truncated depth file.
  fs::resize_file(dir / "m" / "kf_000007_depth.f32", 100);
  EXPECT_NE(errorOf(dir / "m").find("kf_000007_depth.f32"), std::string::npos) << errorOf(dir / "m");
  std::ofstream(dir / "m" / "map.json") << "{\"format\": \"cnnslam-map\"";
  EXPECT_NE(errorOf(dir / "m").find("not valid JSON"), std::string::npos);
}

}  // namespace
