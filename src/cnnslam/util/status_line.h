#pragma once
// A one-line progress bar on stderr when it is a terminal; silent otherwise (logs and CI stay clean).
// Log lines (spdlog, stdout) share the terminal with it: installStatusAwareLogger() makes every log line first
// erase the bar and draw it again after itself, so that a warning never lands in the middle of the bar.
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace cnnslam::util {

// The terminal's one status line (stderr). Thread-safe: log lines come from the workers too.
class StatusLine {
 public:
  static StatusLine& instance();
  void show(const std::string& text);  // replaces the line
  void end();                          // leaves it where it is and moves on to a new line
  // Runs `write` (which prints whole lines) with the status line erased, then draws it again.
  template <typename F>
  void around(F&& write) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (shown_) erase();
    write();
    if (shown_) draw();
  }

 private:
  void erase() const;
  void draw() const;
  std::mutex mutex_;
  std::string text_;
  bool shown_ = false;
};

// The default logger with its usual format and colours, through StatusLine::around.
void installStatusAwareLogger();

class Progress {
 public:
  Progress(size_t total, bool enabled) : total_(total), enabled_(enabled), start_(std::chrono::steady_clock::now()) {}
  ~Progress() { finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  void update(size_t done, int keyframes, int lost);
  void finish();

 private:
  size_t total_;
  bool enabled_, shown_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace cnnslam::util
