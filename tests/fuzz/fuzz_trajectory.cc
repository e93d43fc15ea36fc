// TUM trajectories (io::readTrajectoryTum): ground truth and the peers' outputs.
#include <cmath>

#include "cnnslam/io/trajectory_tum.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cnnslam;
  const auto path = fuzz::writeInput(data, size, "trajectory.txt");
  fuzz::expectValueOrError([&] {
    const data::Trajectory trajectory = io::readTrajectoryTum(path);
    // What the reader promises: finite, strictly increasing timestamps and finite poses.
    for (std::size_t i = 0; i < trajectory.size(); ++i) {
      if (!std::isfinite(trajectory[i].timestamp_s)) std::abort();
      if (i > 0 && !(trajectory[i].timestamp_s > trajectory[i - 1].timestamp_s)) std::abort();
      if (!trajectory[i].T_w_c.matrix().allFinite()) std::abort();
    }
  });
  return 0;
}
