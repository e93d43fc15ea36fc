#include "cnnslam/system/map_file.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::system {
namespace fs = std::filesystem;

namespace {
std::string stem(int id) {
  char s[32];
  std::snprintf(s, sizeof s, "kf_%06d", id);
  return s;
}

void writeFloats(const fs::path& path, const cv::Mat& m) {
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  util::writeFileAtomic(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(c.data), static_cast<std::streamsize>(c.total() * c.elemSize()));
  });
}

cv::Mat readFloats(const fs::path& path, int rows, int cols) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw Error(path, "missing");
  if (size != static_cast<std::uintmax_t>(rows) * cols * sizeof(float))
    throw Error(path, "holds " + std::to_string(size) + " bytes, not " + std::to_string(rows) + "x" +
                          std::to_string(cols) + " float32 values");
  cv::Mat m(rows, cols, CV_32F);
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(m.data), static_cast<std::streamsize>(size));
  if (!in) throw Error(path, "cannot read");
  cv::patchNaNs(m, 0.0);
  return m;
}

cv::Mat readGrey(const fs::path& path, int rows, int cols) {
  cv::Mat m = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw Error(path, "missing or not an image");
  if (rows > 0 && (m.rows != rows || m.cols != cols))
    throw Error(path, "is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + ", the map's camera " +
                          std::to_string(cols) + "x" + std::to_string(rows));
  return m;
}

nlohmann::json cameraJson(const camera::PinholeCamera& c) {
  return {{"width", c.width()}, {"height", c.height()}, {"fx", c.fx()}, {"fy", c.fy()}, {"cx", c.cx()}, {"cy", c.cy()}};
}
}  // namespace

void saveMap(const fs::path& dir, const SavedMap& map) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  util::requireDirectory(dir, "map folder");
  nlohmann::json j;
  j["format"] = "cnnslam-map";
  j["version"] = kMapFormatVersion;
  j["camera"] = cameraJson(map.camera);
  j["keyframes"] = nlohmann::json::array();
  for (const MapKeyframe& k : map.keyframes) {
    if (k.depth_m.size() != k.gray8.size() || k.depth_m.type() != CV_32F || k.gray8.type() != CV_8U)
      throw Error(dir, "key-frame " + std::to_string(k.id) + ": its depth and image disagree in size or type");
    const std::string s = stem(k.id);
    util::writeImageAtomic(dir / (s + "_gray.png"), k.gray8);
    if (!k.gray8_detail.empty()) util::writeImageAtomic(dir / (s + "_detail.png"), k.gray8_detail);
    writeFloats(dir / (s + "_depth.f32"), k.depth_m);
    writeFloats(dir / (s + "_var.f32"), k.depth_var_m2.empty() ? cv::Mat(k.depth_m.size(), CV_32F, cv::Scalar(0)) : k.depth_var_m2);
    const Eigen::Matrix4d M = k.T_w_kf.matrix();
    std::vector<double> m(M.data(), M.data() + 16);  // column-major, as Eigen stores it
    j["keyframes"].push_back({{"id", k.id},
                              {"timestamp", k.timestamp_s},
                              {"T_w_kf_column_major", m},
                              {"detail", !k.gray8_detail.empty()}});
  }
  util::writeTextAtomic(dir / "map.json", j.dump(1) + "\n");
}

SavedMap loadMap(const fs::path& dir) {
  const fs::path index = dir / "map.json";
  std::error_code ec;
  if (!fs::is_regular_file(index, ec)) throw Error(index, "missing: not a map that cnnslam run --save-map wrote");
  nlohmann::json j;
  try {
    std::ifstream in(index);
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error(index, std::string("not valid JSON: ") + e.what());
  }
  try {
    if (j.value("format", std::string()) != "cnnslam-map") throw Error(index, "not a cnnslam map");
    const int version = j.value("version", -1);
    if (version != kMapFormatVersion)
      throw Error(index, "map format version " + std::to_string(version) + "; this cnnslam reads version " +
                             std::to_string(kMapFormatVersion));
    const auto& c = j.at("camera");
    SavedMap map;
    map.camera = camera::PinholeCamera(c.at("width").get<int>(), c.at("height").get<int>(), c.at("fx").get<double>(),
                                       c.at("fy").get<double>(), c.at("cx").get<double>(), c.at("cy").get<double>());
    for (const auto& e : j.at("keyframes")) {
      MapKeyframe k;
      k.id = e.at("id").get<int>();
      k.timestamp_s = e.at("timestamp").get<double>();
      const std::vector<double> m = e.at("T_w_kf_column_major").get<std::vector<double>>();
      if (m.size() != 16) throw Error(index, "key-frame " + std::to_string(k.id) + ": a pose is 16 numbers");
      const Eigen::Matrix4d M = Eigen::Map<const Eigen::Matrix4d>(m.data());
      const Eigen::Matrix3d R = M.block<3, 3>(0, 0);
      if (!M.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6)
        throw Error(index, "key-frame " + std::to_string(k.id) + ": its pose is not a rigid motion");
      k.T_w_kf = geometry::SE3::fromMatrix(M);
      const std::string s = stem(k.id);
      k.gray8 = readGrey(dir / (s + "_gray.png"), map.camera.height(), map.camera.width());
      if (e.value("detail", false)) k.gray8_detail = readGrey(dir / (s + "_detail.png"), 0, 0);
      k.depth_m = readFloats(dir / (s + "_depth.f32"), map.camera.height(), map.camera.width());
      k.depth_var_m2 = readFloats(dir / (s + "_var.f32"), map.camera.height(), map.camera.width());
      map.keyframes.push_back(std::move(k));
    }
    if (map.keyframes.empty()) throw Error(index, "holds no key-frames");
    return map;
  } catch (const nlohmann::json::exception& e) {
    throw Error(index, std::string("malformed: ") + e.what());
  }
}

void checkMapCamera(const fs::path& dir, const SavedMap& map, const camera::PinholeCamera& camera) {
  const auto& a = map.camera;
  const bool same = a.width() == camera.width() && a.height() == camera.height() &&
                    std::abs(a.fx() - camera.fx()) < 1e-6 * a.fx() && std::abs(a.fy() - camera.fy()) < 1e-6 * a.fy() &&
                    std::abs(a.cx() - camera.cx()) < 1e-6 * a.width() && std::abs(a.cy() - camera.cy()) < 1e-6 * a.height();
  if (!same)
    throw Error(dir / "map.json", "made with another camera (processing " + std::to_string(a.width()) + "x" +
                                      std::to_string(a.height()) + ", fx " + std::to_string(a.fx()) + "; this run's " +
                                      std::to_string(camera.width()) + "x" + std::to_string(camera.height()) +
                                      ", fx " + std::to_string(camera.fx()) + ")");
}

}  // namespace cnnslam::system
