#pragma once
// A one-line progress bar on stderr when it is a terminal; silent otherwise (logs and CI stay clean).
#include <chrono>
#include <cstdio>

namespace cnnslam::app {

class Progress {
 public:
  Progress(size_t total, bool enabled) : total_(total), enabled_(enabled), start_(std::chrono::steady_clock::now()) {}
  void update(size_t done, int keyframes, int lost) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(100) && done != total_) return;
    last_ = now;
    const double s = std::chrono::duration<double>(now - start_).count();
    const double fps = s > 0 ? done / s : 0.0;
    if (total_ > 0) {
      const int width = 30;
      const int filled = static_cast<int>(width * done / total_);
      std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu  %.1f fps  kf %d  lost %d ", filled,
                   "##############################", width - filled, "", done, total_, fps, keyframes, lost);
    } else {
      std::fprintf(stderr, "\r%zu frames  %.1f fps  kf %d  lost %d ", done, fps, keyframes, lost);
    }
    std::fflush(stderr);
    shown_ = true;
  }
  void finish() {
    if (shown_) std::fprintf(stderr, "\n");
  }

 private:
  size_t total_;
  bool enabled_, shown_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace cnnslam::app
