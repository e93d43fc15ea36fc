#pragma once
// SIGINT, SIGTERM and SIGHUP ask a run to stop (Ctrl-C, `timeout`, a service stop, a closed terminal): the
// frame loop ends at the next frame and the outputs are written as for a finished run. While a StopSignals
// is alive, later signals do not kill the process either: what is being written stays whole; each one
// prints a line saying so. The previous handlers come back when it goes.
#include <csignal>

namespace cnnslam::util {

class StopSignals {
 public:
  // `on_stop`: the line printed at the first signal (a string literal: it is read in the handler).
  explicit StopSignals(const char* on_stop = "cnnslam: stop requested; finishing the frame and writing the outputs");
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // Whether a stop was asked for since construction, and by which signal (0: none).
  static bool requested();
  static int signal();
  // "SIGINT", "SIGTERM", "SIGHUP" (or "signal N").
  static const char* name(int signal);
  // The handlers stay after this object goes, until the process exits: a program whose outputs are written
  // is not killed by a signal that arrives while it returns from main.
  void keepUntilExit() { restore_ = false; }

 private:
  struct sigaction previous_[3];
  bool restore_ = true;
};

}  // namespace cnnslam::util
