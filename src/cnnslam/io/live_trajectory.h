#pragma once
// The trajectory written as the run goes: each frame's pose as the odometry reports it (a lost frame's is
// the prediction the final trajectory also holds) appended to a TUM file, flushed to the disk every second
// and at each key-frame. A run killed hard (SIGKILL, a power cut) leaves every pose up to the last flush
// readable; a run that ends writes its final trajectory over it.
#include <chrono>
#include <filesystem>
#include <string>

#include "cnnslam/publish/output_sink.h"

namespace cnnslam::io {

class LiveTrajectoryWriter : public publish::OutputSink {
 public:
  // Creates (truncates) the file with a TUM header; throws cnnslam::Error naming it if it cannot.
  LiveTrajectoryWriter(const std::filesystem::path& path, const std::string& header_comment,
                       double flush_every_s = 1.0);
  ~LiveTrajectoryWriter() override;
  LiveTrajectoryWriter(const LiveTrajectoryWriter&) = delete;
  LiveTrajectoryWriter& operator=(const LiveTrajectoryWriter&) = delete;

  void onFrame(const publish::FrameReport& report) override;
  void onKeyframe(const publish::KeyframeReport& report) override;
  // Flushes and closes; later reports are ignored. An error while the run went on (disk full) is kept, not
  // thrown mid-run: it is returned here (empty: none).
  std::string close();

 private:
  void flush();
  std::filesystem::path path_;
  int fd_ = -1;
  std::string pending_;  // whole lines not yet written: the file never ends inside a line
  double flush_every_s_;
  double last_timestamp_s_ = -1e300;
  std::chrono::steady_clock::time_point last_flush_;
  std::string error_;
};

}  // namespace cnnslam::io
