#include "cnnslam/io/trajectory_tum.h"

#include "cnnslam/io/text_lines.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

data::Trajectory parseTrajectoryTum(const std::string& text, const std::string& source) {
  data::Trajectory trajectory;
  std::istringstream in(text);
  forEachDataLine(in, [&](std::string& line, int line_no) {
    // Commas are accepted as separators too (some tools write CSV-like TUM files).
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream fields(line);
    double v[8];
    int n = 0;
    bool numeric = true;
    std::string token;
    // strtod, unlike operator>>, reads "nan"/"inf", so those get their own message below.
    while (fields >> token) {
      char* end = nullptr;
      const double x = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') numeric = false;
      if (n < 8) v[n] = x;
      ++n;
    }
    const std::string where = source + ": line " + std::to_string(line_no);
    if (n != 8 || !numeric) throw Error(where + ": expected 8 numbers 'timestamp tx ty tz qx qy qz qw'");
    for (double x : v)
      if (!std::isfinite(x)) throw Error(where + ": non-finite value");
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (q.norm() < 1e-6) throw Error(where + ": quaternion has zero norm");
    if (!trajectory.empty() && v[0] <= trajectory.back().timestamp_s)
      throw Error(where + ": timestamp " + std::to_string(v[0]) + " is not after the previous one (" +
                  (v[0] == trajectory.back().timestamp_s ? "duplicate" : "unsorted") + ")");
    trajectory.push_back({v[0], geometry::SE3(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]))});
  });
  return trajectory;
}

data::Trajectory readTrajectoryTum(const fs::path& path) {
  return parseTrajectoryTum(util::readTextFile(path, "trajectory file"), path.string());
}

void appendTumHeader(std::string& out, const std::string& header_comment) {
  if (!header_comment.empty()) out += "# " + header_comment + "\n";
  out += "# timestamp tx ty tz qx qy qz qw (camera-to-world)\n";
}

void appendTumLine(std::string& out, const data::StampedPose& p) {
  const Eigen::Vector3d& t = p.T_w_c.translation();
  const Eigen::Quaterniond q = p.T_w_c.quaternion();
  char buf[256];
  const int n = std::snprintf(buf, sizeof(buf), "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.timestamp_s, t.x(),
                              t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  if (n > 0 && n < static_cast<int>(sizeof buf)) out.append(buf, static_cast<size_t>(n));
}

std::string formatTrajectoryTum(const data::Trajectory& trajectory, const std::string& header_comment) {
  std::string out;
  appendTumHeader(out, header_comment);
  for (const auto& p : trajectory) appendTumLine(out, p);
  return out;
}

void writeTrajectoryTum(const fs::path& path, const data::Trajectory& trajectory, const std::string& header_comment) {
  util::writeTextAtomic(path, formatTrajectoryTum(trajectory, header_comment));
}

}  // namespace cnnslam::io
