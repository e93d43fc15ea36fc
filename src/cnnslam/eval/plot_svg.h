#pragma once
// A top view of a trajectory evaluation as a self-contained SVG file: the ground truth in grey and the
// aligned estimate as a polyline coloured by its ATE error, with a colour bar and axes in metres.
// Hand-written SVG, so there is no plotting dependency.
#include <filesystem>
#include <string>

#include "cnnslam/data/trajectory.h"
#include "cnnslam/eval/ate.h"

namespace cnnslam::eval {

// The two world axes (0 = x, 1 = y, 2 = z) the plot shows: those of the largest ground-truth extent, in
// increasing order (so a camera moving on the floor plane of a y-down world gives x-z).
std::pair<int, int> topViewAxes(const data::Trajectory& gt);

// `gt` is the whole ground truth (drawn in grey); the estimate comes from `ate` (its matched, aligned poses).
std::string trajectoryPlotSvg(const AteResult& ate, const data::Trajectory& gt, const std::string& title);

// The estimate alone (a run without ground truth): drawn as it is, in one colour.
std::string trajectoryPlotSvg(const data::Trajectory& estimate, const std::string& title);

// Written atomically; throws cnnslam::Error naming `path` if its folder does not exist or is not writable.
void writeTrajectoryPlotSvg(const std::filesystem::path& path, const AteResult& ate, const data::Trajectory& gt,
                            const std::string& title);

}  // namespace cnnslam::eval
