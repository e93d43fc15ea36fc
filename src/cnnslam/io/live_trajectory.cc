#include "cnnslam/io/live_trajectory.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "cnnslam/util/error.h"

namespace cnnslam::io {

LiveTrajectoryWriter::LiveTrajectoryWriter(const std::filesystem::path& path, const std::string& header_comment,
                                           double flush_every_s)
    : path_(path), flush_every_s_(flush_every_s), last_flush_(std::chrono::steady_clock::now()) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error(path, std::string("cannot open for writing: ") + std::strerror(errno));
  pending_ = "# " + header_comment + "\n# timestamp tx ty tz qx qy qz qw (camera-to-world)\n";
  flush();
}

LiveTrajectoryWriter::~LiveTrajectoryWriter() { close(); }

void LiveTrajectoryWriter::onFrame(const publish::FrameReport& r) {
  if (fd_ < 0) return;
  // TUM readers want strictly increasing timestamps; a frame that repeats one is left out here (the final
  // trajectory decides about it).
  if (!(r.timestamp_s > last_timestamp_s_)) return;
  last_timestamp_s_ = r.timestamp_s;
  const Eigen::Vector3d& t = r.T_w_c.translation();
  const Eigen::Quaterniond q = r.T_w_c.quaternion();
  char line[256];
  const int n = std::snprintf(line, sizeof line, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", r.timestamp_s, t.x(),
                              t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  if (n > 0 && n < static_cast<int>(sizeof line)) pending_.append(line, static_cast<size_t>(n));
  if (std::chrono::duration<double>(std::chrono::steady_clock::now() - last_flush_).count() >= flush_every_s_) flush();
}

void LiveTrajectoryWriter::onKeyframe(const publish::KeyframeReport&) {
  if (fd_ >= 0) flush();
}

void LiveTrajectoryWriter::flush() {
  last_flush_ = std::chrono::steady_clock::now();
  size_t done = 0;
  while (done < pending_.size()) {
    const ssize_t w = ::write(fd_, pending_.data() + done, pending_.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      if (error_.empty()) error_ = std::string("write failed: ") + std::strerror(errno);
      break;
    }
    done += static_cast<size_t>(w);
  }
  pending_.clear();
  // To the disk, not only the kernel's cache: a power cut keeps what was flushed.
  if (::fdatasync(fd_) != 0 && error_.empty()) error_ = std::string("cannot sync: ") + std::strerror(errno);
}

std::string LiveTrajectoryWriter::close() {
  if (fd_ >= 0) {
    flush();
    if (::close(fd_) != 0 && error_.empty()) error_ = std::string("write failed: ") + std::strerror(errno);
    fd_ = -1;
  }
  return error_.empty() ? std::string() : path_.string() + ": " + error_;
}

}  // namespace cnnslam::io
