// Global-model PLY files (map::readModelPly): what `view --ply` and the tests read back.
#include <cmath>

#include "cnnslam/map/model_ply.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cnnslam;
  const auto path = fuzz::writeInput(data, size, "map.ply");
  fuzz::expectValueOrError([&] {
    const auto points = map::readModelPly(path);
    for (const auto& p : points)
      if (!p.position_w.allFinite() || !std::isfinite(p.confidence)) std::abort();  // a viewer's bounds and a mesher take positions as finite
  });
  return 0;
}
