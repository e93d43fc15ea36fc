#pragma once
// Depth prediction off the tracking thread: key-frame requests go into a bounded queue, one worker thread runs
// the network, results come back through a completion queue that the caller polls, so tracking never waits.
// Results come back in submission order. An exception from the network is delivered with its request's result.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/cnn/depth_predictor.h"

namespace cnnslam::cnn {

struct KeyframeRequest {
  int id = 0;
  cv::Mat image_bgr;
  camera::PinholeCamera camera;
};

struct KeyframeResult {
  int id = 0;
  DepthPrediction prediction;  // empty when `error` is set
  std::exception_ptr error;    // what the network threw, if anything
  double elapsed_s = 0.0;      // time the network took

  // The prediction, or rethrows the network's exception.
  const DepthPrediction& get() const {
    if (error) std::rethrow_exception(error);
    return prediction;
  }
};

class AsyncPredictor {
 public:
  // The predictor is used only from the worker thread from now on. capacity: requests waiting at most.
  explicit AsyncPredictor(std::shared_ptr<DepthPredictor> predictor, std::size_t capacity = 2);
  // Stops the worker after the request in progress; requests still waiting are dropped.
  ~AsyncPredictor();
  AsyncPredictor(const AsyncPredictor&) = delete;
  AsyncPredictor& operator=(const AsyncPredictor&) = delete;

  // Never blocks: false when the queue is full (the caller keeps tracking and tries again at the next key-frame).
  // The image is not copied; the caller must not write into it afterwards.
  bool trySubmit(KeyframeRequest request);
  // Never blocks: the next finished result, if any.
  std::optional<KeyframeResult> poll();
  // Blocks until the next result (for tools and tests); nullopt when nothing is queued or running.
  std::optional<KeyframeResult> waitNext();
  // Requests submitted whose results have not been taken yet.
  std::size_t outstanding() const;

 private:
  void run();

  std::shared_ptr<DepthPredictor> predictor_;
  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  std::deque<KeyframeRequest> requests_;
  std::deque<KeyframeResult> results_;
  std::size_t running_ = 0;
  bool stop_ = false;
  std::thread worker_;
};

}  // namespace cnnslam::cnn
