#include "cnnslam/map/surfel_fusion.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "cnnslam/map/global_model.h"

namespace cnnslam::map {

namespace {
constexpr float kMaxRing = 8.0f;  // cells searched around a surfel for its neighbours, at most
std::uint64_t cellBits(float v, float cell, int d) {
  const double c = std::clamp(std::floor(static_cast<double>(v) / cell), -1e15, 1e15);
  return static_cast<std::uint64_t>(static_cast<std::int64_t>(c) + d + (1 << 20)) & 0x1fffffu;
}
// A sample's footprint radius: half the diagonal of the square between it and its neighbours, widened where
// the surface is seen at a grazing angle (capped there: such samples are the least certain anyway).
float footprintRadius(float spacing_per_depth, const Eigen::Vector3f& p, const Eigen::Vector3f& n) {
  const float z = p.z();
  const float cos_view = std::abs(n.dot(p)) / std::max(p.norm(), 1e-12f);
  return 0.7071f * spacing_per_depth * z / std::max(cos_view, 0.3f);
}
}  // namespace

std::uint64_t gridCellKey(const Eigen::Vector3f& p, float cell, int dx, int dy, int dz) {
  return (cellBits(p.x(), cell, dx) << 42) | (cellBits(p.y(), cell, dy) << 21) | cellBits(p.z(), cell, dz);
}

SurfelFusion::SurfelFusion(SurfelSettings settings, int num_classes)
    : settings_(settings), num_classes_(std::max(0, num_classes)) {}

void SurfelFusion::addKeyframe(int id, const KeyframeGeometry& kf, std::span<const KeyframeSample> samples,
                               std::span<const float> probabilities) {
  const auto t0 = std::chrono::steady_clock::now();
  const int gw = kf.grid_width, gh = kf.grid_height;
  const std::size_t used_before = stats_.fused_samples + stats_.new_surfels;
  struct Count {  // a key-frame that adds nothing is counted, however it returns
    SurfelStats& stats;
    std::size_t before;
    ~Count() {
      if (stats.fused_samples + stats.new_surfels == before) ++stats.empty_keyframes;
    }
  } count{stats_, used_before};
  stats_.registration_spread.push_back(0.0f);  // measured below, if it can be
  if (gw <= 0 || gh <= 0) return;
  const Eigen::Matrix3f R = kf.S_w_kf.rotationMatrix().cast<float>();
  const Eigen::Matrix3f Rt = R.transpose();
  const float scale = static_cast<float>(kf.S_w_kf.scale());
  if (!(scale > 0) || !std::isfinite(scale)) return;
  const float inv_scale = 1.0f / scale;
  const Eigen::Vector3f t = kf.S_w_kf.translation().cast<float>();
  if (!R.allFinite() || !t.allFinite()) return;
  const bool votes = num_classes_ > 0 && probabilities.size() == samples.size() * static_cast<std::size_t>(num_classes_);
  auto cellOf = [&](const Eigen::Vector3f& q) -> int {
    int u = 0, v = 0;
    return kf.cellOf(q, u, v) ? v * gw + u : -1;
  };

  // The existing surfels by the grid cell they project into (a counting sort), with their position in the
  // key-frame's frame.
  const std::size_t cells = static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh);
  cell_start_.assign(cells + 1, 0);
  cell_of_.resize(surfels_.size());
  positions_kf_.resize(surfels_.size());
  for (std::size_t i = 0; i < surfels_.size(); ++i) {
    const Eigen::Vector3f q = inv_scale * (Rt * (surfels_[i].position_w - t));
    positions_kf_[i] = q;
    cell_of_[i] = cellOf(q);
    if (cell_of_[i] >= 0) ++cell_start_[static_cast<std::size_t>(cell_of_[i]) + 1];
  }
  std::partial_sum(cell_start_.begin(), cell_start_.end(), cell_start_.begin());
  cell_surfels_.resize(static_cast<std::size_t>(cell_start_.back()));
  {
    std::vector<int>& fill = fill_;
    fill.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < surfels_.size(); ++i)
      if (cell_of_[i] >= 0) cell_surfels_[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of_[i])]++)] = static_cast<int>(i);
  }

  const float gate_sigmas = static_cast<float>(settings_.association_sigmas);
  const float min_normal_dot = static_cast<float>(std::cos(settings_.max_normal_angle_deg * M_PI / 180.0));
  // Calls f(j, along, lateral2, reach, centre) for each existing surfel near sample p's ray: those that
  // project into its grid cell and the 8 around it, with their offset along the ray from p, their squared
  // distance from the ray, and the two footprints' reach.
  auto forCandidates = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& ray, int cell, float radius_m, auto&& f) {
    const int cx = cell % gw, cy = cell / gw;
    for (int y = std::max(0, cy - 1); y <= std::min(gh - 1, cy + 1); ++y)
      for (int x = std::max(0, cx - 1); x <= std::min(gw - 1, cx + 1); ++x) {
        const int c = y * gw + x;
        for (int e = cell_start_[static_cast<std::size_t>(c)]; e < cell_start_[static_cast<std::size_t>(c) + 1]; ++e) {
          const int j = cell_surfels_[static_cast<std::size_t>(e)];
          const Eigen::Vector3f d = positions_kf_[static_cast<std::size_t>(j)] - p;
          const float along = d.dot(ray);
          const float lateral2 = std::max(0.0f, d.squaredNorm() - along * along);
          // Within the larger of the two footprints (their sum would merge discs that only touch).
          const float reach = std::max(radius_m, surfels_[static_cast<std::size_t>(j)].radius_w * inv_scale);
          if (lateral2 <= reach * reach) f(j, along, c == cell);
        }
      }
  };
  auto usable = [](const KeyframeSample& s) { return s.relative_sigma > 0 && s.weight > 0 && std::isfinite(s.relative_sigma); };

  // How far this key-frame's surfaces lie from the model's where both see one, relative to the depth: the
  // depth maps' own sigmas leave out the poses' error (a few centimetres of drift put the same wall twice,
  // each copy "certain"). Measured as the robust spread of the differences to the nearest surfel within a
  // wide gate, on every 4th sample; the gate below is at least that wide.
  float spread_rel = 0;
  {
    std::vector<float>& diffs = diffs_;
    diffs.clear();
    const float wide = static_cast<float>(settings_.registration_gate);
    for (std::size_t m = 0; m < samples.size(); m += 4) {
      const KeyframeSample& s = samples[m];
      const Eigen::Vector3f& p = s.p_kf;
      const int cell = cellOf(p);
      if (cell < 0 || !usable(s)) continue;
      const Eigen::Vector3f ray = p.normalized();
      float nearest = wide * p.z();
      bool found = false;
      forCandidates(p, ray, cell, footprintRadius(kf.spacing_per_depth, p, s.n_kf), [&](int j, float along, bool) {
        if (std::abs(along) < std::abs(nearest) &&
            (Rt * surfels_[static_cast<std::size_t>(j)].normal_w).dot(s.n_kf) >= min_normal_dot) {
          nearest = along;
          found = true;
        }
      });
      if (found) diffs.push_back(nearest / p.z());
    }
    if (diffs.size() >= static_cast<std::size_t>(std::max(1, settings_.registration_min_samples))) {
      auto mid = diffs.begin() + static_cast<long>(diffs.size() / 2);
      std::nth_element(diffs.begin(), mid, diffs.end());
      const float median = *mid;
      for (float& d : diffs) d = std::abs(d - median);
      std::nth_element(diffs.begin(), mid, diffs.end());
      // The spread about zero, where the gate is centred: a common offset (a key-frame's scale off the
      // model's) and the robust sigma about it (1.4826 MAD, a normal distribution's).
      spread_rel = std::hypot(median, 1.4826f * *mid);
    }
  }
  stats_.registration_spread.back() = spread_rel;

  for (std::size_t m = 0; m < samples.size(); ++m) {
    const KeyframeSample& s = samples[m];
    const Eigen::Vector3f& p = s.p_kf;
    const int cell = cellOf(p);
    if (cell < 0 || !usable(s)) continue;
    const float sigma_m = s.relative_sigma * p.z();
    const float radius_m = footprintRadius(kf.spacing_per_depth, p, s.n_kf);
    const Eigen::Vector3f p_w = scale * (R * p) + t;
    const Eigen::Vector3f n_w = R * s.n_kf;
    const float sigma_w = sigma_m * scale;
    const float alpha = 1.0f / (sigma_w * sigma_w);
    // An absurd depth (its variance beyond a float) or a diverged pose adds nothing.
    if (!(alpha > 0) || !std::isfinite(alpha) || !p_w.allFinite() || !n_w.allFinite()) continue;
    const Eigen::Vector3f ray = p.normalized();
    const float spread = spread_rel * p.z();
    int best = -1;
    float best_score = 1.0f;
    forCandidates(p, ray, cell, radius_m, [&](int j, float along, bool centre) {
      Surfel& sf = surfels_[static_cast<std::size_t>(j)];
      const float sigma_s = inv_scale / std::sqrt(sf.inverse_variance);
      const float gate = gate_sigmas * std::max(std::sqrt(sigma_m * sigma_m + sigma_s * sigma_s), spread);
      if (along < -gate) {
        // In front of what this sample sees, along its ray: the sample looked through it. Keller et al.
        // remove only unstable surfels seen through; with key-frames (tens of views, not thousands of
        // frames) a wrong layer is as "stable" as a true one, so every surfel is put to the vote.
        if (settings_.free_space && centre && sf.last_keyframe != id) sf.seen_through += 1;
        return;
      }
      if (along > gate) return;  // behind the sample's surface: occluded here, no evidence
      if ((Rt * sf.normal_w).dot(s.n_kf) < min_normal_dot) return;
      const float score = std::abs(along) / gate;
      if (score < best_score) {
        best_score = score;
        best = j;
      }
    });
    const float* prob = votes ? &probabilities[m * static_cast<std::size_t>(num_classes_)] : nullptr;
    if (best >= 0) {
      Surfel& sf = surfels_[static_cast<std::size_t>(best)];
      const float total = sf.inverse_variance + alpha;
      const float share = alpha / total;  // the sample's share of the inverse-variance average
      sf.position_w += share * (p_w - sf.position_w);
      const Eigen::Vector3f n = (1.0f - share) * sf.normal_w + share * n_w;
      if (n.squaredNorm() > 1e-12f) sf.normal_w = n.normalized();
      sf.inverse_variance = total;
      sf.colour_sum += s.weight * Eigen::Vector3f(s.colour[0], s.colour[1], s.colour[2]);
      sf.confidence += s.weight;
      sf.radius_w = std::min(sf.radius_w, radius_m * scale);  // the finest view's footprint (Keller et al.)
      ++stats_.fused_samples;
      if (sf.last_keyframe != id) {
        // One observation, and one vote, per key-frame.
        sf.last_keyframe = id;
        ++sf.observations;
        if (prob) {
          float* h = &histograms_[static_cast<std::size_t>(best) * static_cast<std::size_t>(num_classes_)];
          for (int c = 0; c < num_classes_; ++c) h[c] += prob[c];
          const int own = static_cast<int>(std::max_element(prob, prob + num_classes_) - prob);
          if (sf.first_label < 0) sf.first_label = own;
          else if (own != sf.first_label) sf.consistent_label = false;
        }
      }
      continue;
    }
    Surfel sf;
    sf.position_w = p_w;
    sf.normal_w = n_w;
    sf.colour_sum = s.weight * Eigen::Vector3f(s.colour[0], s.colour[1], s.colour[2]);
    sf.radius_w = radius_m * scale;
    sf.inverse_variance = alpha;
    sf.confidence = s.weight;
    sf.seen_through = 0;
    sf.observations = 1;
    sf.last_keyframe = id;
    sf.first_label = -1;
    sf.consistent_label = true;
    surfels_.push_back(sf);
    ++stats_.new_surfels;
    if (num_classes_ > 0) {
      histograms_.resize(surfels_.size() * static_cast<std::size_t>(num_classes_), 0.0f);
      if (prob) {
        float* h = &histograms_[(surfels_.size() - 1) * static_cast<std::size_t>(num_classes_)];
        for (int c = 0; c < num_classes_; ++c) h[c] = prob[c];
        surfels_.back().first_label = static_cast<int>(std::max_element(prob, prob + num_classes_) - prob);
      }
    }
  }
  stats_.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::size_t markIsolated(std::span<const Eigen::Vector3f> positions, std::span<const float> reach, int min_neighbours,
                         std::vector<char>& keep) {
  if (min_neighbours <= 0 || positions.size() != reach.size() || keep.size() != positions.size()) return 0;
  std::vector<float> kept_reach;
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (keep[i]) kept_reach.push_back(reach[i]);
  if (kept_reach.empty()) return 0;
  std::nth_element(kept_reach.begin(), kept_reach.begin() + static_cast<long>(kept_reach.size() / 2), kept_reach.end());
  const float cell = kept_reach[kept_reach.size() / 2];
  if (!(cell > 0) || !std::isfinite(cell)) return 0;
  auto keyOf = [cell](const Eigen::Vector3f& p, int dx, int dy, int dz) { return gridCellKey(p, cell, dx, dy, dz); };
  // The kept points sorted by grid cell, and where each cell's run starts.
  std::vector<std::pair<std::uint64_t, int>> order;
  order.reserve(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (keep[i]) order.emplace_back(keyOf(positions[i], 0, 0, 0), static_cast<int>(i));
  std::sort(order.begin(), order.end());
  std::unordered_map<std::uint64_t, std::pair<int, int>> runs;
  runs.reserve(order.size());
  for (std::size_t a = 0; a < order.size();) {
    std::size_t b = a;
    while (b < order.size() && order[b].first == order[a].first) ++b;
    runs.emplace(order[a].first, std::make_pair(static_cast<int>(a), static_cast<int>(b)));
    a = b;
  }
  std::vector<int> isolated;
  for (const auto& [key, i] : order) {
    const Eigen::Vector3f& p = positions[static_cast<std::size_t>(i)];
    const float r = reach[static_cast<std::size_t>(i)];
    const float r2 = r * r;
    // A point reaching much further than the median (a far wall's) is kept: its neighbourhood is not searched.
    if (!(r <= kMaxRing * cell)) continue;
    const int ring = static_cast<int>(std::ceil(r / cell));
    int found = 0;
    for (int dz = -ring; dz <= ring && found < min_neighbours; ++dz)
      for (int dy = -ring; dy <= ring && found < min_neighbours; ++dy)
        for (int dx = -ring; dx <= ring && found < min_neighbours; ++dx) {
          const auto it = runs.find(keyOf(p, dx, dy, dz));
          if (it == runs.end()) continue;
          for (int e = it->second.first; e < it->second.second && found < min_neighbours; ++e) {
            const int j = order[static_cast<std::size_t>(e)].second;
            if (j != i && (positions[static_cast<std::size_t>(j)] - p).squaredNorm() <= r2) ++found;
          }
        }
    if (found < min_neighbours) isolated.push_back(i);
  }
  // Decided on the same set for every point, then removed.
  for (int i : isolated) keep[static_cast<std::size_t>(i)] = 0;
  return isolated.size();
}

void SurfelFusion::removeIsolated(std::vector<char>& keep, SurfelStats& stats) const {
  std::vector<Eigen::Vector3f> positions(surfels_.size());
  std::vector<float> reach(surfels_.size());
  for (std::size_t i = 0; i < surfels_.size(); ++i) {
    positions[i] = surfels_[i].position_w;
    reach[i] = static_cast<float>(settings_.neighbour_radii) * surfels_[i].radius_w;
  }
  stats.removed_isolated += markIsolated(positions, reach, settings_.min_neighbours, keep);
}

std::vector<ModelPoint> SurfelFusion::finish(SurfelStats* stats_out) {
  const auto t0 = std::chrono::steady_clock::now();
  SurfelStats stats = stats_;
  std::vector<char> keep(surfels_.size(), 1);
  for (std::size_t i = 0; i < surfels_.size(); ++i) {
    const Surfel& s = surfels_[i];
    // Seen through by more key-frames than saw it: a majority of the views says it is not there.
    if (s.seen_through > static_cast<float>(s.observations)) {
      keep[i] = 0;
      ++stats.removed_seen_through;
    } else if (s.observations < settings_.min_observations) {
      keep[i] = 0;
      ++stats.removed_unobserved;
    }
  }
  removeIsolated(keep, stats);
  std::vector<ModelPoint> out;
  out.reserve(surfels_.size());
  for (std::size_t i = 0; i < surfels_.size(); ++i) {
    if (!keep[i]) continue;
    const Surfel& s = surfels_[i];
    ModelPoint m;
    m.position_w = s.position_w;
    m.normal_w = s.normal_w;
    m.radius = s.radius_w;
    const Eigen::Vector3f col = s.colour_sum / std::max(s.confidence, 1e-12f);
    m.colour_bgr = cv::Vec3b(cv::saturate_cast<uchar>(col.x()), cv::saturate_cast<uchar>(col.y()),
                             cv::saturate_cast<uchar>(col.z()));
    m.confidence = s.confidence;
    m.observations = s.observations;
    if (num_classes_ > 0) {
      const float* h = &histograms_[i * static_cast<std::size_t>(num_classes_)];
      const float total = std::accumulate(h, h + num_classes_, 0.0f);
      if (total > 0) {
        const float* best = std::max_element(h, h + num_classes_);
        m.label = static_cast<int>(best - h);
        m.label_probability = *best / total;
        m.label_consistent = s.consistent_label;
      }
    }
    out.push_back(m);
  }
  stats.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats_out) *stats_out = stats;
  return out;
}

}  // namespace cnnslam::map
