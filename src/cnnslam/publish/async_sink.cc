#include "cnnslam/publish/async_sink.h"

#include <exception>

#include "cnnslam/util/error.h"

#include <utility>

namespace cnnslam::publish {

AsyncSink::AsyncSink(OutputSink& inner, std::string name, int capacity)
    : inner_(inner), name_(std::move(name)), capacity_(capacity < 1 ? 1 : capacity), worker_([this] { run(); }) {}

AsyncSink::~AsyncSink() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void AsyncSink::push(Item item) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [&] { return static_cast<int>(queue_.size()) < capacity_ || !error_.empty(); });
    if (!error_.empty()) return;  // the sink failed: flush() reports it
    queue_.push_back(std::move(item));
  }
  wake_.notify_one();
}

void AsyncSink::flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [&] { return (queue_.empty() && !busy_) || !error_.empty(); });
  if (!error_.empty()) {
    const std::string e = error_;
    throw Error(e);
  }
}

void AsyncSink::check() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!error_.empty()) throw Error(error_);
}

void AsyncSink::run() {
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;
      item = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    std::string failure;
    try {
      if (const auto* f = std::get_if<FrameReport>(&item)) inner_.onFrame(*f);
      else if (const auto* k = std::get_if<KeyframeReport>(&item)) inner_.onKeyframe(*k);
      else inner_.onKeyframePoses(std::get<KeyframePosesReport>(item));
    } catch (const std::exception& e) {
      failure = name_ + ": " + e.what();
    } catch (...) {
      failure = name_ + ": unknown exception";
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      busy_ = false;
      if (!failure.empty() && error_.empty()) {
        error_ = failure;
        queue_.clear();
      }
    }
    done_.notify_all();
  }
}

}  // namespace cnnslam::publish
