// Linked into the program and every test in ThreadSanitizer builds (CNNSLAM_TSAN) only. TBB and OpenCV are not built with
// the sanitizer, so it cannot see how their worker threads synchronise and reports every parallel loop run
// through them as a race. Running their loops on the calling thread leaves the threads this project
// starts itself (std::thread, std::async), which are what the TSan run is for.
#include <oneapi/tbb/global_control.h>

#include <opencv2/core/utility.hpp>

namespace {
struct SerialLibraries {
  SerialLibraries() { cv::setNumThreads(0); }
  tbb::global_control one_thread{tbb::global_control::max_allowed_parallelism, 1};
};
const SerialLibraries serial_libraries;
}  // namespace
