#include "cnnslam/cnn/async_predictor.h"

#include <chrono>

#include "cnnslam/util/error.h"

namespace cnnslam::cnn {

AsyncPredictor::AsyncPredictor(std::shared_ptr<DepthPredictor> predictor, std::size_t capacity)
    : predictor_(std::move(predictor)), capacity_(capacity == 0 ? 1 : capacity) {
  if (!predictor_) throw Error("AsyncPredictor: no predictor");
  worker_ = std::thread([this] { run(); });
}

AsyncPredictor::~AsyncPredictor() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
    requests_.clear();
  }
  work_cv_.notify_all();
  worker_.join();
}

bool AsyncPredictor::trySubmit(KeyframeRequest request) {
  {
    std::lock_guard lock(mutex_);
    if (stop_ || requests_.size() >= capacity_) return false;
    requests_.push_back(std::move(request));
  }
  work_cv_.notify_one();
  return true;
}

std::optional<KeyframeResult> AsyncPredictor::poll() {
  std::lock_guard lock(mutex_);
  if (results_.empty()) return std::nullopt;
  KeyframeResult r = std::move(results_.front());
  results_.pop_front();
  return r;
}

std::optional<KeyframeResult> AsyncPredictor::waitNext() {
  std::unique_lock lock(mutex_);
  done_cv_.wait(lock, [&] { return !results_.empty() || (requests_.empty() && running_ == 0); });
  if (results_.empty()) return std::nullopt;
  KeyframeResult r = std::move(results_.front());
  results_.pop_front();
  return r;
}

std::size_t AsyncPredictor::outstanding() const {
  std::lock_guard lock(mutex_);
  return requests_.size() + running_ + results_.size();
}

void AsyncPredictor::run() {
  for (;;) {
    KeyframeRequest req;
    {
      std::unique_lock lock(mutex_);
      work_cv_.wait(lock, [&] { return stop_ || !requests_.empty(); });
      if (stop_) return;
      req = std::move(requests_.front());
      requests_.pop_front();
      ++running_;
    }
    KeyframeResult res;
    res.id = req.id;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      res.prediction = predictor_->predict(req.image_bgr, req.camera);
    } catch (...) {
      res.error = std::current_exception();
    }
    res.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    {
      std::lock_guard lock(mutex_);
      results_.push_back(std::move(res));
      --running_;
    }
    done_cv_.notify_all();
  }
}

}  // namespace cnnslam::cnn
