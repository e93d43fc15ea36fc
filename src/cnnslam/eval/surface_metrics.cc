#include "cnnslam/eval/surface_metrics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <nlohmann/json.hpp>
#include <numeric>
#include <unordered_map>

#include <opencv2/core.hpp>

#include "cnnslam/io/frame_source.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/text.h"

namespace cnnslam::eval {

// ---------------------------------------------------------------------------------------------- index

namespace {
constexpr std::uint32_t kLeafSize = 12;
}

PointIndex::PointIndex(const std::vector<Eigen::Vector3f>& points) : points_(points), original_(points.size()) {
  if (points.size() >= kNone) throw Error("PointIndex: too many points (" + std::to_string(points.size()) + ")");
  std::iota(original_.begin(), original_.end(), 0u);
  nodes_.reserve(2 * (points.size() / kLeafSize + 1));
  if (!points_.empty()) build(0, static_cast<std::uint32_t>(points_.size()));
  // Points follow the permutation once, at the end (the build moves indices only).
  std::vector<Eigen::Vector3f> reordered(points_.size());
  for (std::size_t i = 0; i < original_.size(); ++i) reordered[i] = points[original_[i]];
  points_ = std::move(reordered);
}

std::int32_t PointIndex::build(std::uint32_t begin, std::uint32_t end) {
  const auto id = static_cast<std::int32_t>(nodes_.size());
  // points_ still holds the input order here; original_ is the permutation being built.
  Eigen::Vector3f lo = points_[original_[begin]], hi = lo;
  for (std::uint32_t i = begin + 1; i < end; ++i) {
    lo = lo.cwiseMin(points_[original_[i]]);
    hi = hi.cwiseMax(points_[original_[i]]);
  }
  nodes_.push_back({lo, hi, begin, end, -1, -1});
  if (end - begin <= kLeafSize) return id;
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(original_.begin() + begin, original_.begin() + mid, original_.begin() + end,
                   [&](std::uint32_t a, std::uint32_t b) { return points_[a][axis] < points_[b][axis]; });
  const std::int32_t left = build(begin, mid);
  const std::int32_t right = build(mid, end);
  nodes_[static_cast<std::size_t>(id)].left = left;
  nodes_[static_cast<std::size_t>(id)].right = right;
  return id;
}

namespace {
float boxDistanceSq(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f& q) {
  return (lo - q).cwiseMax(q - hi).cwiseMax(0.0f).squaredNorm();
}
}  // namespace

void PointIndex::search(std::int32_t id, const Eigen::Vector3f& q, float& best_sq, std::uint32_t& best) const {
  const Node& node = nodes_[static_cast<std::size_t>(id)];
  if (node.left < 0) {
    for (std::uint32_t i = node.begin; i < node.end; ++i) {
      const float d_sq = (points_[i] - q).squaredNorm();
      if (d_sq < best_sq) {
        best_sq = d_sq;
        best = i;
      }
    }
    return;
  }
  const Node& l = nodes_[static_cast<std::size_t>(node.left)];
  const Node& r = nodes_[static_cast<std::size_t>(node.right)];
  const float dl = boxDistanceSq(l.lo, l.hi, q), dr = boxDistanceSq(r.lo, r.hi, q);
  const bool left_first = dl <= dr;
  const std::int32_t first = left_first ? node.left : node.right, second = left_first ? node.right : node.left;
  const float d_first = left_first ? dl : dr, d_second = left_first ? dr : dl;
  if (d_first < best_sq) search(first, q, best_sq, best);
  if (d_second < best_sq) search(second, q, best_sq, best);
}

PointIndex::Neighbour PointIndex::nearest(const Eigen::Vector3f& query, float max_distance_m) const {
  Neighbour out;
  if (nodes_.empty()) return out;
  float best_sq = std::isfinite(max_distance_m) ? max_distance_m * max_distance_m
                                                 : std::numeric_limits<float>::infinity();
  std::uint32_t best = kNone;
  if (boxDistanceSq(nodes_[0].lo, nodes_[0].hi, query) < best_sq) search(0, query, best_sq, best);
  if (best == kNone) return out;
  out.index = original_[best];
  out.distance_m = std::sqrt(best_sq);
  return out;
}

std::vector<float> nearestDistances(const PointIndex& index, const std::vector<Eigen::Vector3f>& queries,
                                    float max_distance_m) {
  std::vector<float> out(queries.size());
  // Chunks of 4096 queries: enough work per task to hide the scheduling, enough tasks to balance the far points.
  const int chunks = static_cast<int>((queries.size() + 4095) / 4096);
  cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& range) {
    const std::size_t begin = static_cast<std::size_t>(range.start) * 4096;
    const std::size_t end = std::min(queries.size(), static_cast<std::size_t>(range.end) * 4096);
    for (std::size_t i = begin; i < end; ++i) out[i] = index.nearest(queries[i], max_distance_m).distance_m;
  });
  return out;
}

// ---------------------------------------------------------------------------------------------- voxels

namespace {

// Sums of the points of each voxel, keyed by the voxel's integer coordinates packed into 21 bits each
// (+-2^20 voxels: +-21 km at 2 cm).
class VoxelAccumulator {
 public:
  explicit VoxelAccumulator(double voxel_m) : inv_voxel_(1.0 / voxel_m) {
    if (!(voxel_m > 0) || !std::isfinite(voxel_m))
      throw Error("voxel size must be positive, got " + std::to_string(voxel_m));
  }
  void reserve(std::size_t n) { sums_.reserve(n); }

  std::uint64_t key(const Eigen::Vector3d& p) const {
    std::uint64_t k = 0;
    for (int a = 0; a < 3; ++a) {
      const double c = std::floor(p[a] * inv_voxel_);
      if (!(std::abs(c) < kHalfRange)) throw Error("point (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) +
                                                   ", " + std::to_string(p.z()) + ") is out of the voxel grid's range");
      k = (k << 21) | static_cast<std::uint64_t>(static_cast<std::int64_t>(c) + kHalfRange);
    }
    return k;
  }
  void add(const Eigen::Vector3d& p) { add(key(p), p, 1); }
  void add(std::uint64_t key, const Eigen::Vector3d& sum, std::uint64_t count) {
    Sum& s = sums_[key];
    s.sum += sum;
    s.count += count;
  }

  // Means in key order (x, then y, then z): the same points in the same order on every run.
  std::vector<Eigen::Vector3f> means() const {
    std::vector<std::pair<std::uint64_t, const Sum*>> sorted;
    sorted.reserve(sums_.size());
    for (const auto& [key, s] : sums_) sorted.emplace_back(key, &s);
    std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<Eigen::Vector3f> out;
    out.reserve(sorted.size());
    for (const auto& [key, s] : sorted) out.push_back((s->sum / static_cast<double>(s->count)).cast<float>());
    return out;
  }

 private:
  static constexpr std::int64_t kHalfRange = std::int64_t{1} << 20;
  struct Sum {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::uint64_t count = 0;
  };
  double inv_voxel_;
  std::unordered_map<std::uint64_t, Sum> sums_;
};

// One frame's points summed per voxel, in key order.
struct VoxelSums {
  struct Entry {
    std::uint64_t key;
    Eigen::Vector3d sum;
    std::uint64_t count;
  };
  std::vector<Entry> entries;
};

}  // namespace

std::vector<Eigen::Vector3f> voxelDownsample(const std::vector<Eigen::Vector3f>& points, double voxel_m) {
  VoxelAccumulator acc(voxel_m);
  acc.reserve(points.size());
  for (const auto& p : points) acc.add(p.cast<double>());
  return acc.means();
}

// ---------------------------------------------------------------------------------------------- reference

nlohmann::json SurfaceReference::toJson() const {
  return {{"points", points_w.size()},
          {"frames_used", frames_used},
          {"frames_without_pose", frames_without_pose},
          {"frames_without_depth", frames_without_depth},
          {"frames_outside_window", frames_outside_window},
          {"depth_samples", depth_samples},
          {"frame_stride", settings.frame_stride},
          {"voxel_m", settings.voxel_m},
          {"min_depth_m", settings.min_depth_m},
          {"max_depth_m", settings.max_depth_m},
          {"pixel_stride", settings.pixel_stride},
          {"from_s", std::isfinite(settings.from_s) ? nlohmann::json(settings.from_s) : nlohmann::json()},
          {"to_s", std::isfinite(settings.to_s) ? nlohmann::json(settings.to_s) : nlohmann::json()}};
}

SurfaceReference buildSurfaceReference(const io::Dataset& dataset, const SurfaceReferenceSettings& settings,
                                       const std::string& name) {
  if (settings.frame_stride < 1) throw Error(name + ": frame stride must be at least 1");
  if (settings.pixel_stride < 1) throw Error(name + ": pixel stride must be at least 1");
  if (!(settings.min_depth_m >= 0) || !(settings.max_depth_m > settings.min_depth_m))
    throw Error(name + ": the depth range must satisfy 0 <= min < max");
  if (!dataset.hasDepth()) throw Error(name + ": the dataset has no depth images (needed for the reference surface)");
  if (!dataset.hasGroundTruth())
    throw Error(name + ": the dataset has no ground-truth poses (needed for the reference surface)");

  // Each pixel's ray (x/z, y/z) once: undistorting per pixel per frame would cost more than the rest.
  const camera::PinholeCamera& cam = dataset.camera();
  const int w = cam.width(), h = cam.height();
  std::vector<Eigen::Vector2f> rays(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector2d xd((u - cam.cx()) / cam.fx(), (v - cam.cy()) / cam.fy());
      rays[static_cast<std::size_t>(v) * w + u] = (cam.isDistorted() ? cam.undistortNormalized(xd) : xd).cast<float>();
    }

  SurfaceReference out;
  out.settings = settings;
  VoxelAccumulator acc(settings.voxel_m);
  acc.reserve(1 << 20);
  const auto min_z = static_cast<float>(settings.min_depth_m), max_z = static_cast<float>(settings.max_depth_m);
  std::vector<std::size_t> taken;
  for (std::size_t i = 0; i < dataset.size(); i += static_cast<std::size_t>(settings.frame_stride)) taken.push_back(i);
  // Frames are read a batch at a time in parallel (decoding the images is most of the cost; the list readers'
  // frame() is const and touches only its own files) and summed in frame order, so the result does not depend
  // on the threads.
  constexpr std::size_t kBatch = 8;
  struct Loaded {
    enum { kUsed, kOutside, kNoPose, kNoDepth } status = kUsed;
    VoxelSums sums;
    std::size_t samples = 0;
    std::exception_ptr error;  // rethrown on the calling thread, in frame order
  };
  std::vector<Loaded> batch(kBatch);
  const auto reduce = [&](const data::Frame& frame, Loaded& out_frame) {
    if (frame.timestamp_s < settings.from_s || frame.timestamp_s > settings.to_s) {
      out_frame.status = Loaded::kOutside;
      return;
    }
    if (!frame.T_w_c_gt) {
      out_frame.status = Loaded::kNoPose;
      return;
    }
    if (frame.depth_m.empty()) {
      out_frame.status = Loaded::kNoDepth;
      return;
    }
    if (frame.depth_m.cols != w || frame.depth_m.rows != h || frame.depth_m.type() != CV_32FC1)
      throw Error(frame.image_path, "depth image is " + std::to_string(frame.depth_m.cols) + "x" +
                                        std::to_string(frame.depth_m.rows) + ", the camera " + std::to_string(w) +
                                        "x" + std::to_string(h));
    const Eigen::Matrix3d R_w_c = frame.T_w_c_gt->rotationMatrix();
    const Eigen::Vector3d t_w_c = frame.T_w_c_gt->translation();
    std::vector<VoxelSums::Entry>& e = out_frame.sums.entries;
    e.clear();
    for (int v = 0; v < h; v += settings.pixel_stride) {
      const float* z_row = frame.depth_m.ptr<float>(v);
      for (int u = 0; u < w; u += settings.pixel_stride) {
        const float z = z_row[u];
        if (!(z >= min_z && z <= max_z)) continue;
        const Eigen::Vector2f& ray = rays[static_cast<std::size_t>(v) * w + u];
        const Eigen::Vector3d p_w = R_w_c * Eigen::Vector3d(ray.x() * z, ray.y() * z, z) + t_w_c;
        e.push_back({acc.key(p_w), p_w, 1});
      }
    }
    out_frame.samples = e.size();
    // Sum runs of equal keys (a voxel holds tens of pixels at 2 m): the shared map then sees each voxel once a
    // frame instead of each pixel.
    std::sort(e.begin(), e.end(), [](const auto& a, const auto& b) { return a.key < b.key; });
    std::size_t kept = 0;
    for (std::size_t i = 0; i < e.size(); ++i) {
      if (kept > 0 && e[kept - 1].key == e[i].key) {
        e[kept - 1].sum += e[i].sum;
        e[kept - 1].count += e[i].count;
      } else {
        e[kept++] = e[i];
      }
    }
    e.resize(kept);
    out_frame.status = Loaded::kUsed;
  };
  for (std::size_t b = 0; b < taken.size(); b += kBatch) {
    const std::size_t n = std::min(kBatch, taken.size() - b);
    cv::parallel_for_(cv::Range(0, static_cast<int>(n)), [&](const cv::Range& range) {
      for (int k = range.start; k < range.end; ++k) {
        Loaded& f = batch[static_cast<std::size_t>(k)];
        f.error = nullptr;
        try {
          reduce(dataset.frame(taken[b + static_cast<std::size_t>(k)]), f);
        } catch (...) {
          f.error = std::current_exception();
        }
      }
    });
    for (std::size_t k = 0; k < n; ++k) {
      const Loaded& f = batch[k];
      if (f.error) std::rethrow_exception(f.error);
      switch (f.status) {
        case Loaded::kOutside: ++out.frames_outside_window; break;
        case Loaded::kNoPose: ++out.frames_without_pose; break;
        case Loaded::kNoDepth: ++out.frames_without_depth; break;
        case Loaded::kUsed:
          for (const auto& entry : f.sums.entries) acc.add(entry.key, entry.sum, entry.count);
          out.depth_samples += f.samples;
          ++out.frames_used;
          break;
      }
    }
  }
  out.points_w = acc.means();
  if (out.points_w.empty())
    throw Error(name + ": no depth within " + std::to_string(settings.min_depth_m) + "-" +
                std::to_string(settings.max_depth_m) + " m in the frames taken (every " +
                std::to_string(settings.frame_stride) + "th, with ground truth, in the time window)");
  return out;
}

// ---------------------------------------------------------------------------------------------- metrics

namespace {
void requireFinite(const std::vector<Eigen::Vector3f>& points, const std::string& name) {
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite()) throw Error(name + ": point " + std::to_string(i) + " is not finite");
}
}  // namespace

SurfaceMetrics compareToSurface(const std::vector<Eigen::Vector3f>& points_w,
                                const std::vector<Eigen::Vector3f>& reference_w, const SurfaceMetricsOptions& options,
                                const std::string& points_name, const std::string& reference_name) {
  const auto start = std::chrono::steady_clock::now();
  if (points_w.empty()) throw Error(points_name + ": no points to evaluate");
  if (reference_w.empty()) throw Error(reference_name + ": the reference surface has no points");
  requireFinite(points_w, points_name);
  requireFinite(reference_w, reference_name);
  const double cap = options.search_cap_m;
  if (!(cap > 0) || !std::isfinite(cap)) throw Error("surface metrics: the search cap must be positive and finite");
  for (const double t : options.within_m)
    if (!(t > 0 && t <= cap)) throw Error("surface metrics: thresholds must lie in (0, search cap]");
  if (!(options.far_m > 0 && options.far_m <= cap))
    throw Error("surface metrics: the far distance must lie in (0, search cap]");
  if (!(options.completeness_m > 0) || !std::isfinite(options.completeness_m))
    throw Error("surface metrics: the completeness distance must be positive");

  SurfaceMetrics m;
  m.points = points_w.size();
  m.reference_points = reference_w.size();
  m.within_m = options.within_m;
  m.far_m = options.far_m;
  m.search_cap_m = cap;
  m.completeness_m = options.completeness_m;

  // Accuracy: each point's nearest reference point.
  {
    const PointIndex reference(reference_w);
    std::vector<float> d = nearestDistances(reference, points_w, static_cast<float>(cap));
    const auto n = static_cast<double>(d.size());
    for (float& x : d)
      if (!std::isfinite(x)) {
        x = static_cast<float>(cap);  // ">= cap": the cap stands in for the unknown distance
        ++m.beyond_cap;
      }
    for (const double t : options.within_m)
      m.within_share.push_back(static_cast<double>(std::count_if(d.begin(), d.end(), [&](float x) {
                                 return x <= t && x < cap;
                               })) / n);
    m.far_share =
        static_cast<double>(std::count_if(d.begin(), d.end(), [&](float x) { return x > options.far_m; })) / n;
    // The ranks of stats.h's percentile(): floor(q * (n - 1)).
    const auto rank = [&](double q) {
      const auto k = static_cast<std::ptrdiff_t>(q * (n - 1));
      std::nth_element(d.begin(), d.begin() + k, d.end());
      return static_cast<double>(d[static_cast<std::size_t>(k)]);
    };
    m.median_m = rank(0.5);
    m.p90_m = rank(0.9);
    m.max_m = *std::max_element(d.begin(), d.end());
  }
  // Completeness: each reference point's nearest evaluated point, searched just past the threshold.
  {
    const PointIndex model(points_w);
    const std::vector<float> d = nearestDistances(model, reference_w, static_cast<float>(options.completeness_m * 1.5));
    m.completeness_share = static_cast<double>(std::count_if(d.begin(), d.end(), [&](float x) {
                             return x <= options.completeness_m;
                           })) / static_cast<double>(d.size());
  }
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

nlohmann::json SurfaceMetrics::toJson() const {
  nlohmann::json within = nlohmann::json::array();
  for (std::size_t i = 0; i < within_m.size(); ++i)
    within.push_back({{"distance_m", within_m[i]}, {"share", within_share[i]}});
  return {{"points", points},
          {"reference_points", reference_points},
          {"within", within},
          {"median_m", median_m},
          {"p90_m", p90_m},
          {"max_m", max_m},
          {"far_m", far_m},
          {"far_share", far_share},
          {"search_cap_m", search_cap_m},
          {"beyond_cap", beyond_cap},
          {"capped_note", "distances are searched up to search_cap_m; a point with no reference point closer counts "
                          "as at the cap (median_m, p90_m or max_m equal to search_cap_m mean '>= cap')"},
          {"completeness_m", completeness_m},
          {"completeness_share", completeness_share},
          {"seconds", seconds}};
}

std::vector<Eigen::Vector3f> transformPoints(const std::vector<Eigen::Vector3f>& points,
                                             const AlignmentTransform& transform) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size());
  for (const auto& p : points) out.push_back(transform.apply(p.cast<double>()).cast<float>());
  return out;
}

std::string formatSurfaceTable(const SurfaceMetrics& m) {
  const auto dist = [&](double d) { return util::formatf("%s%.3f", m.atCap(d) ? ">= " : "", d); };
  std::string out = util::formatf("points %zu, reference points %zu\n", m.points, m.reference_points);
  out += "within";
  for (std::size_t i = 0; i < m.within_m.size(); ++i)
    util::appendf(out, "  %.0f cm: %5.1f %%", 100 * m.within_m[i], 100 * m.within_share[i]);
  out += "\n";
  util::appendf(out, "distance m: median %s, p90 %s, max %s; further than %.2f m: %.2f %%\n",
                dist(m.median_m).c_str(), dist(m.p90_m).c_str(), dist(m.max_m).c_str(), m.far_m, 100 * m.far_share);
  if (m.beyond_cap > 0)
    util::appendf(out, "%zu points (%.2f %%) have no reference point within the %.2f m search cap\n", m.beyond_cap,
                  100.0 * static_cast<double>(m.beyond_cap) / static_cast<double>(m.points), m.search_cap_m);
  util::appendf(out, "completeness: %.1f %% of reference points have a point within %.0f cm\n",
                100 * m.completeness_share, 100 * m.completeness_m);
  return out;
}

}  // namespace cnnslam::eval
