#pragma once
// The process's own memory, for run summaries and benchmarks.

namespace cnnslam::util {

// Peak resident memory so far (VmHWM of /proc/self/status), MiB; 0 where /proc is not there.
double peakMemoryMib();
// Resets the peak to the current resident size (writes 5 to /proc/self/clear_refs), so a later peakMemoryMib()
// measures one phase; does nothing where that is not allowed.
void resetPeakMemory();

}  // namespace cnnslam::util
