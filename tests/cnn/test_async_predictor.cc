#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "cnnslam/cnn/async_predictor.h"
#include "cnnslam/util/error.h"

namespace cnnslam::cnn {
namespace {
using namespace std::chrono_literals;

// A stand-in network: takes 50 ms, returns a depth map filled with the image's first pixel, throws on 255.
class SlowFake : public DepthPredictor {
 public:
  std::atomic<int> calls{0};
  DepthPrediction predict(const cv::Mat& bgr, const camera::PinholeCamera& cam) override {
    ++calls;
    std::this_thread::sleep_for(50ms);
    const int v = bgr.at<cv::Vec3b>(0, 0)[0];
    if (v == 255) throw Error("fake network: cannot predict this frame");
    DepthPrediction p;
    p.depth_m = cv::Mat(cam.height(), cam.width(), CV_32FC1, cv::Scalar(v));
    return p;
  }
};

KeyframeRequest request(int id, int value) {
  return {id, cv::Mat(4, 6, CV_8UC3, cv::Scalar(value, 0, 0)), camera::PinholeCamera(6, 4, 5, 5, 3, 2)};
}

TEST(AsyncPredictor, ReturnsResultsInOrderWithoutBlocking) {
  auto fake = std::make_shared<SlowFake>();
  AsyncPredictor async(fake, 3);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(async.trySubmit(request(10, 1)));
  EXPECT_TRUE(async.trySubmit(request(11, 2)));
  EXPECT_TRUE(async.trySubmit(request(12, 3)));
  EXPECT_FALSE(async.poll());  // nothing done yet, and polling returns at once
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 30ms);
  for (int id = 10; id <= 12; ++id) {
    const auto r = async.waitNext();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->id, id);
    EXPECT_EQ(r->get().depth_m.at<float>(0, 0), static_cast<float>(id - 9));
    EXPECT_GT(r->elapsed_s, 0.04);
  }
  EXPECT_FALSE(async.waitNext());
  EXPECT_EQ(async.outstanding(), 0u);
}

TEST(AsyncPredictor, RefusesWhenFullInsteadOfBlocking) {
  auto fake = std::make_shared<SlowFake>();
  AsyncPredictor async(fake, 1);
  int accepted = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 10; ++i) accepted += async.trySubmit(request(i, 1));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 30ms);
  EXPECT_GE(accepted, 1);
  EXPECT_LE(accepted, 2);  // one running, one waiting
}

TEST(AsyncPredictor, DeliversTheNetworksException) {
  auto fake = std::make_shared<SlowFake>();
  AsyncPredictor async(fake, 2);
  ASSERT_TRUE(async.trySubmit(request(1, 255)));
  ASSERT_TRUE(async.trySubmit(request(2, 5)));
  const auto bad = async.waitNext();
  ASSERT_TRUE(bad);
  EXPECT_TRUE(bad->error);
  EXPECT_THROW(bad->get(), Error);
  const auto good = async.waitNext();  // the worker keeps going after a failure
  ASSERT_TRUE(good);
  EXPECT_EQ(good->get().depth_m.at<float>(0, 0), 5.0f);
}

TEST(AsyncPredictor, ShutsDownCleanlyWithWorkPending) {
  auto fake = std::make_shared<SlowFake>();
  {
    AsyncPredictor async(fake, 4);
    for (int i = 0; i < 4; ++i) async.trySubmit(request(i, 1));
  }  // destructor: finishes the request in progress, drops the rest
  EXPECT_LE(fake->calls.load(), 2);
}

}  // namespace
}  // namespace cnnslam::cnn
