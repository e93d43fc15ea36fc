#include "cnnslam/util/stop_signals.h"

#include <unistd.h>

#include <atomic>
#include <cstring>

namespace cnnslam::util {

namespace {
constexpr int kSignals[3] = {SIGINT, SIGTERM, SIGHUP};
std::atomic<int> g_signal{0};
std::atomic<int> g_count{0};
std::atomic<const char*> g_on_stop{""};

void say(const char* text) {
  // write(2) is async-signal-safe; a closed terminal (SIGHUP) makes it fail, which changes nothing.
  const ssize_t ignored = ::write(STDERR_FILENO, text, std::strlen(text));
  (void)ignored;
}

void onSignal(int sig) {
  int none = 0;
  g_signal.compare_exchange_strong(none, sig);
  if (g_count.fetch_add(1) == 0) {
    say("\n");
    say(g_on_stop.load());
    say("\n");
  } else
    say("\ncnnslam: still writing the outputs; they stay whole (kill -9 loses only what is not written yet)\n");
}
}  // namespace

StopSignals::StopSignals(const char* on_stop) {
  g_on_stop = on_stop;
  g_signal = 0;
  g_count = 0;
  struct sigaction action {};
  action.sa_handler = onSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // reads and writes in progress go on
  for (int i = 0; i < 3; ++i) sigaction(kSignals[i], &action, &previous_[i]);
}

StopSignals::~StopSignals() {
  if (!restore_) return;
  for (int i = 0; i < 3; ++i) sigaction(kSignals[i], &previous_[i], nullptr);
}

bool StopSignals::requested() { return g_signal.load() != 0; }
int StopSignals::signal() { return g_signal.load(); }

const char* StopSignals::name(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGHUP: return "SIGHUP";
    default: return "a signal";
  }
}

}  // namespace cnnslam::util
