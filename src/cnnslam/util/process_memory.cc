#include "cnnslam/util/process_memory.h"

#include <cstdlib>
#include <fstream>
#include <string>

#include <sys/resource.h>

namespace cnnslam::util {

double peakMemoryMib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  return 0.0;
}

double processCpuSeconds() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return 0.0;
  auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  return seconds(u.ru_utime) + seconds(u.ru_stime);
}

void resetPeakMemory() { std::ofstream("/proc/self/clear_refs") << "5"; }

}  // namespace cnnslam::util
