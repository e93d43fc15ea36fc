#include "cnnslam/data/association.h"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace cnnslam::data {

std::vector<std::pair<size_t, size_t>> associateTimestamps(const std::vector<double>& a, const std::vector<double>& b,
                                                           double max_difference_s) {
  // Candidates within the window, found by a sliding window over the (sorted) b; then greedy by difference.
  std::vector<std::tuple<double, size_t, size_t>> candidates;
  std::vector<size_t> order_b(b.size());
  for (size_t j = 0; j < b.size(); ++j) order_b[j] = j;
  std::sort(order_b.begin(), order_b.end(), [&](size_t x, size_t y) { return b[x] < b[y]; });
  std::vector<double> sorted_b(b.size());
  for (size_t k = 0; k < b.size(); ++k) sorted_b[k] = b[order_b[k]];
  for (size_t i = 0; i < a.size(); ++i) {
    auto lo = std::lower_bound(sorted_b.begin(), sorted_b.end(), a[i] - max_difference_s);
    for (auto it = lo; it != sorted_b.end() && *it <= a[i] + max_difference_s; ++it) {
      const size_t j = order_b[static_cast<size_t>(it - sorted_b.begin())];
      candidates.emplace_back(std::abs(a[i] - b[j]), i, j);
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const auto& x, const auto& y) { return std::get<0>(x) < std::get<0>(y); });
  std::vector<char> used_a(a.size(), 0), used_b(b.size(), 0);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const auto& [diff, i, j] : candidates) {
    if (used_a[i] || used_b[j]) continue;
    used_a[i] = used_b[j] = 1;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

std::optional<geometry::SE3> poseAt(const Trajectory& trajectory, double t, double max_gap_s, double max_nearest_s) {
  if (trajectory.empty()) return std::nullopt;
  auto it = std::lower_bound(trajectory.begin(), trajectory.end(), t,
                             [](const StampedPose& p, double time) { return p.timestamp_s < time; });
  if (it != trajectory.end() && it->timestamp_s == t) return it->T_w_c;
  if (it != trajectory.begin() && it != trajectory.end()) {
    const StampedPose& before = *(it - 1);
    const StampedPose& after = *it;
    if (after.timestamp_s - before.timestamp_s <= max_gap_s + 1e-9) {
      const double s = (t - before.timestamp_s) / (after.timestamp_s - before.timestamp_s);
      return geometry::SE3::interpolate(before.T_w_c, after.T_w_c, s);
    }
  }
  // Nearest sample within the window.
  const StampedPose* best = nullptr;
  if (it != trajectory.end()) best = &*it;
  if (it != trajectory.begin() && (!best || t - (it - 1)->timestamp_s < best->timestamp_s - t)) best = &*(it - 1);
  if (best && std::abs(best->timestamp_s - t) <= max_nearest_s + 1e-9) return best->T_w_c;
  return std::nullopt;
}

std::vector<double> timestamps(const Trajectory& trajectory) {
  std::vector<double> out;
  out.reserve(trajectory.size());
  for (const auto& p : trajectory) out.push_back(p.timestamp_s);
  return out;
}

}  // namespace cnnslam::data
