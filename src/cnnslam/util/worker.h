#pragma once
// One background stage: a thread of its own, a bounded queue, jobs handled one at a time in the order they
// came, the first failure kept. Every background stage of the system is one (the key-frame graph, the key-frame
// maps' writer, the global model), so that they stop, fail and drain the same way.
//
// - push() waits while `capacity` jobs are waiting: a stage that falls behind slows its producer down rather
//   than growing without end.
// - A job that throws is the stage's failure: the jobs queued after it are dropped, later pushes are refused,
//   and flush() / check() throw cnnslam::Error "<name>: <what the job threw>".
// - The destructor handles what is queued, then joins (no job is lost at shutdown).
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <utility>

#include "cnnslam/util/error.h"

namespace cnnslam::util {

template <typename Job>
class Worker {
 public:
  using Handler = std::function<void(Job&)>;

  // The thread starts here: construct a worker after everything its handler uses.
  Worker(std::string name, int capacity, Handler handler)
      : name_(std::move(name)), capacity_(capacity), handler_(std::move(handler)) {
    if (capacity_ < 1) throw Error(name_ + ": the queue's capacity must be at least 1");
    thread_ = std::thread([this] { run(); });
  }
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  // Queues a job (waiting for room). False, and the job dropped, once the stage has failed.
  bool push(Job job) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      done_.wait(lock, [&] { return static_cast<int>(queue_.size()) < capacity_ || !error_.empty(); });
      if (!error_.empty()) return false;
      queue_.push_back(std::move(job));
    }
    wake_.notify_one();
    return true;
  }

  // Waits until every queued job has been handled; throws if one failed.
  void flush() {
    waitIdle();
    check();
  }

  // Waits until every queued job has been handled (or one failed), without throwing.
  void waitIdle() {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [&] { return (queue_.empty() && !busy_) || !error_.empty(); });
  }

  // Throws if a job has failed, without waiting.
  void check() const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_.empty()) throw Error(error_);
  }

  bool failed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return !error_.empty();
  }

  const std::string& name() const { return name_; }

 private:
  void run() {
    for (;;) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
        if (queue_.empty()) return;  // stopping with nothing left
        job = std::move(queue_.front());
        queue_.pop_front();
        busy_ = true;
      }
      std::string failure;
      try {
        handler_(job);
      } catch (const std::exception& e) {
        failure = name_ + ": " + e.what();
      } catch (...) {
        failure = name_ + ": unknown exception";
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        busy_ = false;
        if (!failure.empty() && error_.empty()) {
          error_ = std::move(failure);  // the first failure is the one reported
          queue_.clear();
        }
      }
      done_.notify_all();
    }
  }

  const std::string name_;
  const int capacity_;
  const Handler handler_;
  mutable std::mutex mutex_;  // guards queue_, busy_, stop_, error_
  std::condition_variable wake_, done_;
  std::deque<Job> queue_;
  bool busy_ = false, stop_ = false;
  std::string error_;
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace cnnslam::util
