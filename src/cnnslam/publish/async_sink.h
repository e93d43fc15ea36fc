#pragma once
// Runs a sink's work on a thread of its own (the paper's key-frame thread for what is slow per key-frame:
// segmentation, model fusion, writing maps), so the frame thread does not wait for it. Every report goes
// through one bounded queue in the order it came, and the wrapped sink is called from that one thread only:
// it sees exactly what it would see called directly, so results do not depend on timing.
#include <condition_variable>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <variant>

#include "cnnslam/publish/output_sink.h"

namespace cnnslam::publish {

class AsyncSink : public OutputSink {
 public:
  // `capacity`: reports waiting before the frame thread waits (a frame report is small; key-frame reports
  // share their images).
  // `name` prefixes its error messages (which sink failed).
  AsyncSink(OutputSink& inner, std::string name, int capacity = 256);
  ~AsyncSink() override;  // finishes what is queued
  AsyncSink(const AsyncSink&) = delete;
  AsyncSink& operator=(const AsyncSink&) = delete;

  void onFrame(const FrameReport& r) override { push(r); }
  void onKeyframe(const KeyframeReport& r) override { push(r); }
  void onKeyframePoses(const KeyframePosesReport& r) override { push(r); }
  // Waits until the wrapped sink has seen every report. If the sink threw, the reports after that one
  // were dropped, and this throws cnnslam::Error with its name and message.
  void flush();
  // Throws as flush() does if the sink has failed, without waiting.
  void check();

 private:
  using Item = std::variant<FrameReport, KeyframeReport, KeyframePosesReport>;
  void push(Item item);
  void run();

  OutputSink& inner_;
  std::string name_;
  int capacity_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::deque<Item> queue_;
  bool busy_ = false, stop_ = false;
  std::string error_;
  std::thread worker_;
};

}  // namespace cnnslam::publish
