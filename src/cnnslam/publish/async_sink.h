#pragma once
// Runs a sink's work on a thread of its own (the paper's key-frame thread for what is slow per key-frame:
// segmentation, model fusion, writing maps), so the frame thread does not wait for it. Every report goes
// through one bounded queue in the order it came (util::Worker, the system's one background-stage type), and
// the wrapped sink is called from that one thread only: it sees exactly what it would see called directly, so
// results do not depend on timing.
#include <string>
#include <variant>

#include "cnnslam/publish/output_sink.h"
#include "cnnslam/util/worker.h"

namespace cnnslam::publish {

class AsyncSink : public OutputSink {
 public:
  // `capacity`: reports waiting before the frame thread waits (a frame report is small; key-frame reports
  // share their images).
  // `name` prefixes its error messages (which sink failed).
  AsyncSink(OutputSink& inner, std::string name, int capacity = 256);
  ~AsyncSink() override = default;  // the worker finishes what is queued
  AsyncSink(const AsyncSink&) = delete;
  AsyncSink& operator=(const AsyncSink&) = delete;

  void onFrame(const FrameReport& r) override { worker_.push(r); }
  void onKeyframe(const KeyframeReport& r) override { worker_.push(r); }
  void onKeyframePoses(const KeyframePosesReport& r) override { worker_.push(r); }
  // Waits until the wrapped sink has seen every report. If the sink threw, the reports after that one
  // were dropped, and this throws cnnslam::Error with its name and message.
  void flush() { worker_.flush(); }
  // Throws as flush() does if the sink has failed, without waiting.
  void check() const { worker_.check(); }

 private:
  using Item = std::variant<FrameReport, KeyframeReport, KeyframePosesReport>;
  static void deliver(OutputSink& inner, const Item& item);

  util::Worker<Item> worker_;
};

}  // namespace cnnslam::publish
