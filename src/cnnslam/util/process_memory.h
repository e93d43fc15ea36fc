#pragma once
// The process's own memory and CPU time, for run summaries and benchmarks.

namespace cnnslam::util {

// Peak resident memory so far (VmHWM of /proc/self/status), MiB; 0 where /proc is not there.
double peakMemoryMib();
// Resets the peak to the current resident size (writes 5 to /proc/self/clear_refs), so a later peakMemoryMib()
// measures one phase; does nothing where that is not allowed.
void resetPeakMemory();
// CPU time of all the process's threads so far (user + system), seconds. On a loaded machine it says more
// than the wall clock about what a change saved.
double processCpuSeconds();

}  // namespace cnnslam::util
