#include "cnnslam/map/model_ply.h"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "cnnslam/map/model_mesh.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::map {
namespace {
constexpr const char* kProperties =
    "property float x\nproperty float y\nproperty float z\n"
    "property float nx\nproperty float ny\nproperty float nz\n"
    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
    "property float confidence\nproperty int class\n";
constexpr const char* kFaceProperties = "property list uchar int vertex_indices\n";
constexpr std::size_t kRecordBytes = 6 * 4 + 3 + 4 + 4;

template <typename T>
void put(std::string& buf, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  buf.append(b, sizeof(T));
}
template <typename T>
T get(const char*& p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  p += sizeof(T);
  return v;
}
}  // namespace

namespace {
void appendRecord(std::string& body, const ModelPoint& m, PlyColour colour, const std::vector<cv::Vec3b>& palette_bgr) {
  for (int i = 0; i < 3; ++i) put<float>(body, m.position_w[i]);
  for (int i = 0; i < 3; ++i) put<float>(body, m.normal_w[i]);
  cv::Vec3b bgr = m.colour_bgr;
  if (colour == PlyColour::Class) {
    bgr = (m.label >= 0 && m.label < static_cast<int>(palette_bgr.size())) ? palette_bgr[static_cast<size_t>(m.label)]
                                                                          : cv::Vec3b(128, 128, 128);
    if (bgr == cv::Vec3b(0, 0, 0)) bgr = cv::Vec3b(96, 96, 96);  // background / void: visible, but dim
  }
  put<unsigned char>(body, bgr[2]);
  put<unsigned char>(body, bgr[1]);
  put<unsigned char>(body, bgr[0]);
  put<float>(body, m.confidence);
  put<int>(body, m.label);
}
}  // namespace

void writeModelPly(const std::filesystem::path& path, const std::vector<ModelPoint>& points, PlyColour colour,
                   const std::vector<cv::Vec3b>& palette_bgr) {
  static_assert(sizeof(float) == 4 && sizeof(int) == 4);
  static_assert(std::endian::native == std::endian::little, "the PLY is written in native byte order");
  std::string body;
  body.reserve(points.size() * kRecordBytes);
  for (const ModelPoint& m : points) appendRecord(body, m, colour, palette_bgr);
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\ncomment cnnslam global model\nelement vertex " << points.size()
         << "\n" << kProperties << "end_header\n";
  util::writeFileAtomic(path, [&](std::ostream& out) {
    out << header.str();
    out.write(body.data(), static_cast<std::streamsize>(body.size()));
  });
}

void writeMeshPly(const std::filesystem::path& path, const ModelMesh& mesh, PlyColour colour,
                  const std::vector<cv::Vec3b>& palette_bgr) {
  std::string body;
  body.reserve(mesh.vertices.size() * kRecordBytes + mesh.triangles.size() * 13);
  for (const ModelPoint& m : mesh.vertices) appendRecord(body, m, colour, palette_bgr);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    put<unsigned char>(body, 3);
    for (int i = 0; i < 3; ++i) put<int>(body, t[i]);
  }
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\ncomment cnnslam global model mesh\nelement vertex "
         << mesh.vertices.size() << "\n" << kProperties << "element face " << mesh.triangles.size() << "\n"
         << kFaceProperties << "end_header\n";
  util::writeFileAtomic(path, [&](std::ostream& out) {
    out << header.str();
    out.write(body.data(), static_cast<std::streamsize>(body.size()));
  });
}

std::vector<ModelPoint> readModelPly(const std::filesystem::path& path) {
  // A FIFO or a device (/dev/zero) would be read forever: only regular files.
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(path, "model file does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path, "not a regular file (a folder, FIFO or device?)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "cannot open");
  std::string line, header, face_header;
  std::size_t count = 0;
  bool have_count = false, have_end = false, in_faces = false;
  if (!std::getline(in, line) || line != "ply") throw Error(path, "not a PLY file");
  while (std::getline(in, line)) {
    if (line == "end_header") {
      have_end = true;
      break;
    }
    if (line.rfind("element vertex ", 0) == 0) {
      const char* b = line.data() + 15;
      const char* e = line.data() + line.size();
      const auto [ptr, ec] = std::from_chars(b, e, count);
      if (ec != std::errc() || ptr != e) throw Error(path, "bad vertex count '" + line.substr(15) + "'");
      have_count = true;
      continue;
    }
    // A mesh (map_mesh.ply): its faces follow the vertices, which are all that is read.
    if (line.rfind("element face ", 0) == 0 && have_count && !in_faces) {
      in_faces = true;
      continue;
    }
    if (line.rfind("element", 0) == 0) throw Error(path, "not a cnnslam model PLY (other elements)");
    if (line.rfind("property", 0) == 0) (in_faces ? face_header : header) += line + "\n";
    if (line.rfind("format", 0) == 0 && line != "format binary_little_endian 1.0")
      throw Error(path, "not a binary little-endian PLY");
  }
  if (!have_end) throw Error(path, "no end_header");
  if (!have_count || header != kProperties || (in_faces && face_header != kFaceProperties))
    throw Error(path, "not a cnnslam model PLY (other properties)");
  // Check the announced size against the file before allocating for it.
  const auto body_start = static_cast<std::uintmax_t>(in.tellg());
  const std::uintmax_t size = std::filesystem::file_size(path);
  if (size < body_start || count > (size - body_start) / kRecordBytes)
    throw Error(path, "truncated: " + std::to_string(count) + " points announced");
  std::string body(count * kRecordBytes, '\0');
  in.read(body.data(), static_cast<std::streamsize>(body.size()));
  if (static_cast<std::size_t>(in.gcount()) != body.size())
    throw Error(path, "truncated: " + std::to_string(count) + " points announced");
  std::vector<ModelPoint> points(count);
  const char* p = body.data();
  for (ModelPoint& m : points) {
    for (int i = 0; i < 3; ++i) m.position_w[i] = get<float>(p);
    for (int i = 0; i < 3; ++i) m.normal_w[i] = get<float>(p);
    const unsigned char r = get<unsigned char>(p), g = get<unsigned char>(p), b = get<unsigned char>(p);
    m.colour_bgr = cv::Vec3b(b, g, r);
    m.confidence = get<float>(p);
    m.label = get<int>(p);
    // Positions and confidences are used as numbers (bounds, rendering, meshing): NaN or inf is corruption.
    if (!m.position_w.allFinite() || !std::isfinite(m.confidence))
      throw Error(path, "point " + std::to_string(&m - points.data()) + " has a non-finite position or confidence");
  }
  return points;
}

}  // namespace cnnslam::map
