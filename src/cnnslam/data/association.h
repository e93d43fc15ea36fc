#pragma once
// Timestamp association and pose look-up, as the TUM RGB-D benchmark tools do it.
#include <optional>
#include <utility>
#include <vector>

#include "cnnslam/data/trajectory.h"

namespace cnnslam::data {

// Pairs (i, j) with |a[i] - b[j]| <= max_difference_s, each index used at most once, chosen greedily by
// smallest difference first (TUM's associate.py); returned sorted by i.
std::vector<std::pair<size_t, size_t>> associateTimestamps(const std::vector<double>& a, const std::vector<double>& b,
                                                           double max_difference_s);

// The pose at time t: linear interpolation (SE(3) geodesic) between the two samples around t when they are
// at most max_gap_s apart, or the nearest sample when it is within max_nearest_s; nullopt otherwise.
std::optional<geometry::SE3> poseAt(const Trajectory& trajectory, double t, double max_gap_s = 0.1,
                                    double max_nearest_s = 0.02);

std::vector<double> timestamps(const Trajectory& trajectory);

}  // namespace cnnslam::data
