// The one background-stage abstraction (util::Worker): jobs in order on one other thread, a bounded queue that
// makes the producer wait, the first failure kept (later jobs dropped, pushes refused), a drain at destruction.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "cnnslam/util/error.h"
#include "cnnslam/util/worker.h"

using namespace cnnslam;

TEST(Worker, HandlesEveryJobInOrderOnOneOtherThread) {
  std::vector<int> seen;
  std::vector<std::thread::id> threads;
  {
    util::Worker<int> worker("w", 3, [&](int& j) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));  // slower than the producer: the queue fills
      seen.push_back(j);
      threads.push_back(std::this_thread::get_id());
    });
    for (int i = 0; i < 100; ++i) EXPECT_TRUE(worker.push(i));
    worker.flush();
    ASSERT_EQ(seen.size(), 100u);
  }
  for (int i = 0; i < 100; ++i) EXPECT_EQ(seen[i], i);
  for (const auto& id : threads) {
    EXPECT_EQ(id, threads.front());
    EXPECT_NE(id, std::this_thread::get_id());
  }
}

TEST(Worker, TheQueueIsBounded) {
  std::atomic<bool> release{false};
  std::atomic<int> handled{0}, started{0};
  util::Worker<int> worker("w", 2, [&](int&) {
    ++started;
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ++handled;
  });
  // One job in hand and two waiting fill it; a fourth push must wait until the handler lets go.
  worker.push(0);
  while (started == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  worker.push(1);
  worker.push(2);
  std::atomic<bool> fourth_done{false};
  std::thread producer([&] {
    worker.push(3);
    fourth_done = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(fourth_done);
  release = true;
  producer.join();
  worker.flush();
  EXPECT_EQ(handled, 4);
}

TEST(Worker, TheFirstFailureIsKeptAndLaterJobsAreDropped) {
  std::vector<int> seen;
  util::Worker<int> worker("key-frame graph", 8, [&](int& j) {
    if (j == 2) throw std::runtime_error("key-frame 2: no memory");
    if (j == 3) throw std::runtime_error("a later failure");
    seen.push_back(j);
  });
  for (int i = 0; i < 6; ++i) worker.push(i);
  worker.waitIdle();
  EXPECT_TRUE(worker.failed());
  try {
    worker.flush();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "key-frame graph: key-frame 2: no memory");
  }
  EXPECT_THROW(worker.check(), Error);
  EXPECT_FALSE(worker.push(7));  // refused, and it does not wait
  EXPECT_EQ(seen, (std::vector<int>{0, 1}));
}

TEST(Worker, DestructionHandlesWhatIsQueued) {
  std::atomic<int> handled{0};
  {
    util::Worker<int> worker("w", 16, [&](int&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      ++handled;
    });
    for (int i = 0; i < 10; ++i) worker.push(i);
  }
  EXPECT_EQ(handled, 10);
}

TEST(Worker, ACapacityBelowOneIsAnError) {
  EXPECT_THROW(util::Worker<int>("w", 0, [](int&) {}), Error);
}
