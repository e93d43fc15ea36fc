#include "cnnslam/util/process_memory.h"

#include <cstdlib>
#include <fstream>
#include <string>

namespace cnnslam::util {

double peakMemoryMib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  return 0.0;
}

void resetPeakMemory() { std::ofstream("/proc/self/clear_refs") << "5"; }

}  // namespace cnnslam::util
