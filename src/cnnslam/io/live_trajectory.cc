#include "cnnslam/io/live_trajectory.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {

LiveTrajectoryWriter::LiveTrajectoryWriter(const std::filesystem::path& path, const std::string& header_comment,
                                           double flush_every_s)
    : path_(path), flush_every_s_(flush_every_s), last_flush_(std::chrono::steady_clock::now()) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error(path, std::string("cannot open for writing: ") + std::strerror(errno));
  appendTumHeader(pending_, header_comment);
  flush();
}

LiveTrajectoryWriter::~LiveTrajectoryWriter() { close(); }

void LiveTrajectoryWriter::onFrame(const publish::FrameReport& r) {
  if (fd_ < 0) return;
  // TUM readers want strictly increasing timestamps; a frame that repeats one is left out here (the final
  // trajectory decides about it).
  if (!(r.timestamp_s > last_timestamp_s_)) return;
  last_timestamp_s_ = r.timestamp_s;
  appendTumLine(pending_, {r.timestamp_s, r.T_w_c});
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
