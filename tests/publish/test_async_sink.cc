// The asynchronous sink: the wrapped sink sees every report, in order, from one thread that is not the
// caller's; a sink that throws is reported by flush(); destroying it finishes what is queued.
#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "cnnslam/publish/async_sink.h"
#include "cnnslam/util/error.h"

using namespace cnnslam;

namespace {
class Log : public publish::OutputSink {
 public:
  void onFrame(const publish::FrameReport& r) override {
    threads.push_back(std::this_thread::get_id());
    events.push_back(r.index);
  }
  void onKeyframe(const publish::KeyframeReport& r) override {
    threads.push_back(std::this_thread::get_id());
    if (delay_ms) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    if (r.id == fail_on) throw std::runtime_error("model write failed");
    events.push_back(-1 - r.id);
  }
  std::vector<int> events;
  std::vector<std::thread::id> threads;
  int delay_ms = 0;
  int fail_on = -100;
};
publish::FrameReport frame(int i) {
  publish::FrameReport r;
  r.index = i;
  return r;
}
publish::KeyframeReport keyframe(int id) {
  publish::KeyframeReport r;
  r.id = id;
  return r;
}
}  // namespace

TEST(AsyncSink, DeliversEveryReportInOrderOnOneOtherThread) {
  Log log;
  log.delay_ms = 1;  // slower than the producer: the small queue fills and the producer waits
  std::vector<int> expected;
  {
    publish::AsyncSink sink(log, "log", 4);
    for (int i = 0; i < 200; ++i) {
      sink.onFrame(frame(i));
      expected.push_back(i);
      if (i % 10 == 0) {
        sink.onKeyframe(keyframe(i / 10));
        expected.push_back(-1 - i / 10);
      }
    }
    sink.flush();
    EXPECT_EQ(log.events, expected);
  }
  ASSERT_FALSE(log.threads.empty());
  for (const auto& id : log.threads) {
    EXPECT_EQ(id, log.threads.front());
    EXPECT_NE(id, std::this_thread::get_id());
  }
}

TEST(AsyncSink, AFailingSinkIsReportedByFlush) {
  Log log;
  log.fail_on = 2;
  publish::AsyncSink sink(log, "model writer", 8);
  for (int k = 0; k < 5; ++k) sink.onKeyframe(keyframe(k));
  try {
    sink.flush();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model writer: model write failed"), std::string::npos) << e.what();
  }
  sink.onFrame(frame(7));  // does not block or reach the failed sink
  EXPECT_THROW(sink.flush(), Error);
  EXPECT_EQ(log.events, (std::vector<int>{-1, -2}));
}

TEST(AsyncSink, DestroyingItFinishesWhatIsQueued) {
  Log log;
  log.delay_ms = 2;
  {
    publish::AsyncSink sink(log, "log", 64);
    for (int k = 0; k < 20; ++k) sink.onKeyframe(keyframe(k));
  }
  EXPECT_EQ(log.events.size(), 20u);
}
