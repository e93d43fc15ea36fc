#include "cnnslam/map/global_model.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <type_traits>

#include <fcntl.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "cnnslam/util/error.h"

namespace cnnslam::map {
namespace {
constexpr float kMaxDepth = 1e6f;
constexpr float kMinRelative2 = 1e-8f;
}  // namespace

// An unlinked file of the key-frames' samples: nothing is left behind by any ending, a kill included.
class GlobalModel::SpillFile {
 public:
  explicit SpillFile(std::filesystem::path dir) : dir_(std::move(dir)) {
    fd_ = ::open(dir_.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
    if (fd_ < 0) {  // a file system without O_TMPFILE: a named file, unlinked at once
      std::string name = (dir_ / "cnnslam_model.XXXXXX").string();
      fd_ = ::mkostemp(name.data(), O_CLOEXEC);
      if (fd_ >= 0) ::unlink(name.c_str());
    }
    if (fd_ < 0) fail("cannot make the global model's spill file", errno);
  }
  ~SpillFile() { ::close(fd_); }
  SpillFile(const SpillFile&) = delete;
  SpillFile& operator=(const SpillFile&) = delete;

  std::int64_t append(const void* data, std::size_t bytes) {
    const std::int64_t at = end_;
    write(at, data, bytes);
    end_ += static_cast<std::int64_t>(bytes);
    return at;
  }
  void write(std::int64_t at, const void* data, std::size_t bytes) {
    const char* p = static_cast<const char*>(data);
    while (bytes > 0) {
      const ssize_t n = ::pwrite(fd_, p, bytes, at);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) fail("cannot write the global model's spill file", n < 0 ? errno : ENOSPC);
      p += n;
      bytes -= static_cast<std::size_t>(n);
      at += n;
    }
  }
  std::int64_t size() const { return end_; }
  void read(std::int64_t at, void* data, std::size_t bytes) const {
    char* p = static_cast<char*>(data);
    while (bytes > 0) {
      const ssize_t n = ::pread(fd_, p, bytes, at);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) fail("cannot read the global model's spill file back", n < 0 ? errno : EIO);
      p += n;
      bytes -= static_cast<std::size_t>(n);
      at += n;
    }
  }

 private:
  [[noreturn]] void fail(const std::string& what, int error) const {
    throw Error(dir_, what + ": " + std::strerror(error));
  }
  std::filesystem::path dir_;
  int fd_ = -1;
  std::int64_t end_ = 0;
};

GlobalModel::GlobalModel(GlobalModelSettings settings) : settings_(std::move(settings)) {
  if (settings_.fusion != "voxels" && settings_.fusion != "surfels")
    throw Error("global_model.fusion: '" + settings_.fusion + "' is neither 'voxels' nor 'surfels'");
  if (!settings_.spill_dir.empty()) spill_ = std::make_unique<SpillFile>(settings_.spill_dir);
}
GlobalModel::~GlobalModel() = default;
GlobalModel::GlobalModel(GlobalModel&&) noexcept = default;
GlobalModel& GlobalModel::operator=(GlobalModel&&) noexcept = default;

void GlobalModel::loadSamples(const Contribution& c, std::vector<Sample>& samples) const {
  // Samples go to the file as their bytes: plain floats and bytes (Eigen's fixed-size vectors and cv::Vec
  // are arrays), read back into the same build's layout.
  static_assert(std::is_trivially_destructible_v<Sample> && std::is_standard_layout_v<Sample>);
  samples.resize(c.spilled);
  spill_->read(c.offset, samples.data(), samples.size() * sizeof(Sample));
}

void GlobalModel::loadProbabilities(const Contribution& c, std::vector<float>& probabilities) const {
  probabilities.resize(c.spilled_probabilities);
  spill_->read(c.offset + static_cast<std::int64_t>(c.spilled * sizeof(Sample)), probabilities.data(),
               probabilities.size() * sizeof(float));
}

std::int64_t GlobalModel::spillFileBytes() const { return spill_ ? spill_->size() : 0; }

void GlobalModel::warnSpillFailed(const char* problem) {
  if (!warned_spill_) spdlog::warn("global model: {}; key-frames stay in memory", problem);
  warned_spill_ = true;
}

void GlobalModel::setKeyframe(int id, const geometry::SE3& T_w_kf, const cv::Mat& depth, const cv::Mat& var,
                              const cv::Mat& bgr, const camera::PinholeCamera& camera,
                              const std::vector<cv::Mat>& class_probabilities) {
  CV_Assert(depth.type() == CV_32FC1 && bgr.type() == CV_8UC3 && depth.size() == bgr.size());
  CV_Assert(var.empty() || (var.type() == CV_32FC1 && var.size() == depth.size()));
  const int classes = static_cast<int>(class_probabilities.size());
  if (classes > 0) {
    if (num_classes_ == 0) num_classes_ = classes;
    if (classes != num_classes_)
      throw Error("global model: key-frame " + std::to_string(id) + " has " + std::to_string(classes) +
                  " classes, the model " + std::to_string(num_classes_));
    for (const auto& p : class_probabilities) CV_Assert(p.type() == CV_32FC1 && p.size() == depth.size());
  }
  Contribution c;
  const int stride = std::max(1, settings_.stride);
  c.geometry.S_w_kf = geometry::Sim3::fromSE3(T_w_kf);
  c.geometry.uv_from_ray =
      Eigen::Vector4f(static_cast<float>(camera.fx() / camera.width()), static_cast<float>(camera.fy() / camera.height()),
                      static_cast<float>((camera.cx() + 0.5) / camera.width()),
                      static_cast<float>((camera.cy() + 0.5) / camera.height()));
  c.geometry.grid_intrinsics = Eigen::Vector4f(static_cast<float>(camera.fx() / stride), static_cast<float>(camera.fy() / stride),
                                               static_cast<float>(camera.cx() / stride), static_cast<float>(camera.cy() / stride));
  c.geometry.grid_width = (depth.cols + stride - 1) / stride;
  c.geometry.grid_height = (depth.rows + stride - 1) / stride;
  c.geometry.spacing_per_depth = static_cast<float>(stride / camera.fx());
  const float max_rel2 = static_cast<float>(settings_.max_relative_sigma * settings_.max_relative_sigma);
  // Without a variance map: a depth as good as the model takes (its weight is 1).
  const float default_rel = static_cast<float>(settings_.max_relative_sigma / 3.0);
  auto point = [&](int x, int y, Eigen::Vector3f& p) {
    if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) return false;
    const float d = depth.at<float>(y, x);
    // Beyond a million map units is no scene's depth (a corrupt map): nothing later can compute with it.
    if (!(d > 0) || !(d < kMaxDepth)) return false;
    p = camera.unproject({x, y}, d).cast<float>();
    return true;
  };
  // A neighbour `step` pixels away on the same surface: none across a depth edge (a jump of more than 5%
  // of the depth a pixel).
  auto neighbour = [&](int x, int y, float d, int step, Eigen::Vector3f& q) {
    return point(x, y, q) && std::abs(q.z() - d) < 0.05f * d * static_cast<float>(std::abs(step));
  };
  std::vector<float> depths;
  for (int y = 0; y < depth.rows; y += stride) {
    for (int x = 0; x < depth.cols; x += stride) {
      Eigen::Vector3f p;
      if (!point(x, y, p)) continue;
      const float d = p.z();
      // At least 0.01% (a variance of zero or below a float's resolution would take all the weight).
      const float rel2 = std::max(kMinRelative2, var.empty() ? default_rel * default_rel : var.at<float>(y, x) / (d * d));
      if (!(rel2 <= max_rel2)) continue;
      // The normal from the neighbours two samples away on each side (central differences, one-sided at an
      // edge; the wider baseline halves the depth noise's effect on it); a pixel with no neighbour on the
      // surface in x or in y has none and is left out (the flying pixels at depth edges).
      const int h = 2 * stride;
      Eigen::Vector3f a = Eigen::Vector3f::Zero(), b = Eigen::Vector3f::Zero(), du, dv;
      const bool left = neighbour(x - h, y, d, h, a), right = neighbour(x + h, y, d, h, b);
      if (left && right) du = b - a;
      else if (right) du = b - p;
      else if (left) du = p - a;
      else continue;
      const bool up = neighbour(x, y - h, d, h, a), down = neighbour(x, y + h, d, h, b);
      if (up && down) dv = b - a;
      else if (down) dv = b - p;
      else if (up) dv = p - a;
      else continue;
      Eigen::Vector3f n = du.normalized().cross(dv.normalized());
      if (!(n.squaredNorm() > 0) || !n.allFinite()) continue;
      n.normalize();
      if (n.dot(p) > 0) n = -n;  // towards the camera
      Sample s;
      s.p_kf = p;
      s.n_kf = n;
      s.colour = bgr.at<cv::Vec3b>(y, x);
      s.weight = std::min(1.0f, max_rel2 / rel2);
      s.relative_sigma = std::sqrt(rel2);
      c.samples.push_back(s);
      depths.push_back(d);
      for (int k = 0; k < classes; ++k) c.probabilities.push_back(class_probabilities[k].at<float>(y, x));
    }
  }
  if (!depths.empty()) {
    auto mid = depths.begin() + static_cast<long>(depths.size() / 2);
    std::nth_element(depths.begin(), mid, depths.end());
    c.footprint = *mid * c.geometry.spacing_per_depth;
  }
  if (spill_) {
    // A file that cannot take it (a full disk) leaves the key-frame in memory: the model stays whole.
    try {
      const std::size_t sample_bytes = c.samples.size() * sizeof(Sample);
      const std::size_t bytes = sample_bytes + c.probabilities.size() * sizeof(float);
      // A key-frame reported again (its depth refined since) takes its old region back where it fits.
      const auto old = keyframes_.find(id);
      std::int64_t offset = -1;
      if (old != keyframes_.end() && old->second.offset >= 0 && old->second.spill_capacity >= bytes) {
        offset = old->second.offset;
        c.spill_capacity = old->second.spill_capacity;
        spill_->write(offset, c.samples.data(), sample_bytes);
        spill_->write(offset + static_cast<std::int64_t>(sample_bytes), c.probabilities.data(), bytes - sample_bytes);
      } else {
        offset = spill_->append(c.samples.data(), sample_bytes);
        spill_->append(c.probabilities.data(), bytes - sample_bytes);
        c.spill_capacity = bytes;
      }
      c.offset = offset;
      c.spilled = c.samples.size();
      c.spilled_probabilities = c.probabilities.size();
      std::vector<Sample>().swap(c.samples);
      std::vector<float>().swap(c.probabilities);
    } catch (const Error& e) {
      warnSpillFailed(e.what());
    }
  }
  keyframes_[id] = std::move(c);
}

bool GlobalModel::scaleKeyframeDepth(int id, const std::function<float(float, float)>& factor) {
  auto it = keyframes_.find(id);
  if (it == keyframes_.end()) return false;
  Contribution& c = it->second;
  std::vector<Sample> spilled;
  if (c.offset >= 0) loadSamples(c, spilled);
  const Eigen::Vector4f& k = c.geometry.uv_from_ray;
  for (Sample& s : c.offset >= 0 ? spilled : c.samples) {
    if (!(s.p_kf.z() > 0)) continue;
    s.p_kf *= factor(k[0] * s.p_kf.x() / s.p_kf.z() + k[2], k[1] * s.p_kf.y() / s.p_kf.z() + k[3]);
  }
  if (c.offset >= 0) {
    try {
      spill_->write(c.offset, spilled.data(), spilled.size() * sizeof(Sample));
    } catch (const Error& e) {
      // Kept in memory instead: the correction is not lost.
      warnSpillFailed(e.what());
      loadProbabilities(c, c.probabilities);
      c.samples = std::move(spilled);
      c.offset = -1;
      c.spilled = c.spilled_probabilities = 0;
    }
  }
  return true;
}

bool GlobalModel::setKeyframePose(int id, const geometry::Sim3& S_w_kf) {
  auto it = keyframes_.find(id);
  if (it == keyframes_.end()) return false;
  it->second.geometry.S_w_kf = S_w_kf;
  return true;
}

void GlobalModel::forEachKeyframe(
    const std::function<void(int, const KeyframeGeometry&, std::span<const KeyframeSample>)>& f) const {
  std::vector<Sample> spilled;
  for (const auto& [id, c] : keyframes_) {
    if (c.offset >= 0) loadSamples(c, spilled);
    f(id, c.geometry, c.offset >= 0 ? spilled : c.samples);
  }
}

std::vector<ModelPoint> GlobalModel::fuse(ModelStats* stats) const {
  std::vector<ModelPoint> out = settings_.fusion == "surfels" ? fuseSurfels(stats) : fuseVoxels(stats);
  if (stats) stats->sample_spacing = medianSampleSpacing();
  return out;
}

double GlobalModel::medianSampleSpacing() const {
  std::vector<double> spacings;
  for (const auto& [id, c] : keyframes_)
    if (c.footprint > 0) spacings.push_back(c.footprint * c.geometry.S_w_kf.scale());
  if (spacings.empty()) return 0;
  std::nth_element(spacings.begin(), spacings.begin() + static_cast<long>(spacings.size() / 2), spacings.end());
  return spacings[spacings.size() / 2];
}

namespace {
struct Accumulator {
  Eigen::Vector3d position = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero(), colour = Eigen::Vector3d::Zero();
  Eigen::Vector3d best_normal = Eigen::Vector3d::UnitZ();
  double weight = 0, normal_weight = 0, best_normal_weight = 0;
  double spacing = 0;  // weighted sum of the samples' spacing (map units)
  int observations = 0;
  int last_keyframe = -1;
  int first_label = -1;
  bool consistent = true;
  std::vector<float> histogram;
};
struct KeyHash {
  std::size_t operator()(const Eigen::Vector3i& k) const {
    return (static_cast<std::size_t>(k.x()) * 73856093u) ^ (static_cast<std::size_t>(k.y()) * 19349663u) ^
           (static_cast<std::size_t>(k.z()) * 83492791u);
  }
};
struct KeyEq {
  bool operator()(const Eigen::Vector3i& a, const Eigen::Vector3i& b) const { return a == b; }
};
}  // namespace

std::vector<ModelPoint> GlobalModel::fuseVoxels(ModelStats* stats) const {
  std::vector<float> medians;
  for (const auto& [id, c] : keyframes_)
    if (c.footprint > 0) medians.push_back(c.footprint * static_cast<float>(c.geometry.S_w_kf.scale()));
  std::vector<ModelPoint> out;
  if (stats) *stats = ModelStats{};
  if (medians.empty()) return out;
  std::nth_element(medians.begin(), medians.begin() + static_cast<long>(medians.size() / 2), medians.end());
  const double voxel = settings_.voxel_pixels * medians[medians.size() / 2];

  std::unordered_map<Eigen::Vector3i, Accumulator, KeyHash, KeyEq> voxels;
  std::vector<Sample> spilled;
  std::vector<float> spilled_probabilities;
  for (const auto& [id, c] : keyframes_) {
    const Eigen::Matrix3f R = c.geometry.S_w_kf.rotationMatrix().cast<float>();
    const float scale = static_cast<float>(c.geometry.S_w_kf.scale());
    const double spacing_per_unit = static_cast<double>(c.geometry.spacing_per_depth) * scale;  // sample spacing per kf depth unit, in world units
    const Eigen::Vector3f t = c.geometry.S_w_kf.translation().cast<float>();
    if (c.offset >= 0) {
      loadSamples(c, spilled);
      loadProbabilities(c, spilled_probabilities);
    }
    const std::vector<Sample>& samples = c.offset >= 0 ? spilled : c.samples;
    const std::vector<float>& probabilities = c.offset >= 0 ? spilled_probabilities : c.probabilities;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const Sample& s = samples[i];
      const Eigen::Vector3f p = scale * (R * s.p_kf) + t;
      const Eigen::Array3d cell = (p.cast<double>() / voxel).array().floor();
      if (!cell.allFinite() || cell.abs().maxCoeff() > 2e9) continue;  // a diverged pose: not in the model
      const Eigen::Vector3i key(cell.cast<int>().matrix());
      Accumulator& a = voxels[key];
      a.position += s.weight * p.cast<double>();
      if (s.n_kf.squaredNorm() > 0) {
        a.normal += s.weight * (R * s.n_kf).cast<double>();
        a.normal_weight += s.weight;
        if (s.weight > a.best_normal_weight) {
          a.best_normal_weight = s.weight;
          a.best_normal = (R * s.n_kf).cast<double>();
        }
      }
      a.colour += s.weight * Eigen::Vector3d(s.colour[0], s.colour[1], s.colour[2]);
      a.weight += s.weight;
      a.spacing += s.weight * spacing_per_unit * s.p_kf.z();
      if (a.last_keyframe != id) {
        // One observation (and one vote) per key-frame, however many of its pixels fall in the voxel.
        a.last_keyframe = id;
        ++a.observations;
        if (num_classes_ > 0 && !probabilities.empty()) {
          const float* prob = &probabilities[i * static_cast<std::size_t>(num_classes_)];
          if (a.histogram.empty()) a.histogram.assign(static_cast<std::size_t>(num_classes_), 0.0f);
          const int own = static_cast<int>(std::max_element(prob, prob + num_classes_) - prob);
          for (int k = 0; k < num_classes_; ++k) a.histogram[static_cast<std::size_t>(k)] += prob[k];
          if (a.first_label < 0) a.first_label = own;
          else if (own != a.first_label) a.consistent = false;
        }
      }
    }
  }
  out.reserve(voxels.size());
  for (const auto& [key, a] : voxels) {
    if (!(a.weight > 0)) continue;
    ModelPoint m;
    m.position_w = (a.position / a.weight).cast<float>();
    // Normals that disagree (an edge, a thin object seen from both sides) average to a short vector: then
    // the most certain sample's.
    if (a.normal_weight > 0) {
      const Eigen::Vector3d n = a.normal / a.normal_weight;
      m.normal_w = (n.norm() > 0.3 ? n : a.best_normal).normalized().cast<float>();
    }
    const Eigen::Vector3d col = a.colour / a.weight;
    m.colour_bgr = cv::Vec3b(cv::saturate_cast<uchar>(col.x()), cv::saturate_cast<uchar>(col.y()),
                             cv::saturate_cast<uchar>(col.z()));
    m.confidence = static_cast<float>(a.weight);
    m.observations = a.observations;
    if (!a.histogram.empty()) {
      const auto best = std::max_element(a.histogram.begin(), a.histogram.end());
      m.label = static_cast<int>(best - a.histogram.begin());
      float total = 0;
      for (float h : a.histogram) total += h;
      m.label_probability = total > 0 ? *best / total : 0.0f;
      m.label_consistent = a.consistent;
    }
    // The disc a point stands for: its samples' spacing where that is wider than the voxel (far surfaces).
    m.radius = static_cast<float>(0.7071 * std::max(voxel, a.spacing / a.weight));
    out.push_back(m);
  }
  // Isolated points go, as the surfels' (with no other within 4 of their radii).
  std::size_t removed_isolated = 0;
  if (settings_.isolated_min_neighbours > 0) {
    std::vector<Eigen::Vector3f> positions(out.size());
    std::vector<float> reach(out.size());
    for (std::size_t i = 0; i < out.size(); ++i) {
      positions[i] = out[i].position_w;
      reach[i] = static_cast<float>(settings_.surfels.neighbour_radii) * out[i].radius;
    }
    std::vector<char> keep(out.size(), 1);
    removed_isolated = markIsolated(positions, reach, settings_.isolated_min_neighbours, keep);
    std::size_t n = 0;
    for (std::size_t i = 0; i < out.size(); ++i)
      if (keep[i]) out[n++] = out[i];
    out.resize(n);
  }
  // A stable order (the hash map's is not), so outputs are identical run to run.
  std::sort(out.begin(), out.end(), [](const ModelPoint& a, const ModelPoint& b) {
    if (a.position_w.x() != b.position_w.x()) return a.position_w.x() < b.position_w.x();
    if (a.position_w.y() != b.position_w.y()) return a.position_w.y() < b.position_w.y();
    return a.position_w.z() < b.position_w.z();
  });
  if (stats) {
    stats->keyframes = static_cast<int>(keyframes_.size());
    stats->points = out.size();
    stats->element_size = voxel;
    stats->fusion.removed_isolated = removed_isolated;
    for (const ModelPoint& m : out)
      if (m.observations >= 2) {
        ++stats->multi_view_points;
        if (m.label >= 0 && m.label_consistent) ++stats->consistent_labels;
      }
  }
  return out;
}

std::vector<ModelPoint> GlobalModel::fuseSurfels(ModelStats* stats) const {
  SurfelFusion fusion(settings_.surfels, num_classes_);
  std::vector<Sample> spilled;
  std::vector<float> spilled_probabilities;
  for (const auto& [id, c] : keyframes_) {
    if (c.offset >= 0) {
      loadSamples(c, spilled);
      loadProbabilities(c, spilled_probabilities);
    }
    fusion.addKeyframe(id, c.geometry, c.offset >= 0 ? spilled : c.samples,
                       c.offset >= 0 ? spilled_probabilities : c.probabilities);
  }
  SurfelStats fusion_stats;
  std::vector<ModelPoint> out = fusion.finish(&fusion_stats);
  if (stats) {
    *stats = ModelStats{};
    stats->keyframes = static_cast<int>(keyframes_.size());
    stats->points = out.size();
    stats->fusion = fusion_stats;
    std::vector<float> diameters;
    diameters.reserve(out.size());
    for (const ModelPoint& m : out) {
      diameters.push_back(2.0f * m.radius);
      if (m.observations >= 2) {
        ++stats->multi_view_points;
        if (m.label >= 0 && m.label_consistent) ++stats->consistent_labels;
      }
    }
    if (!diameters.empty()) {
      std::nth_element(diameters.begin(), diameters.begin() + static_cast<long>(diameters.size() / 2), diameters.end());
      stats->element_size = diameters[diameters.size() / 2];
    }
  }
  return out;
}

}  // namespace cnnslam::map
