#include "cnnslam/depth/depth_correction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Cholesky>

#include "cnnslam/util/error.h"

namespace cnnslam::depth {
namespace {
// The four nodes around (u, v) and their bilinear weights.
struct Stencil {
  int index[4];
  double weight[4];
};
Stencil stencil(int gx, int gy, float u, float v) {
  const double x = std::clamp(static_cast<double>(u), 0.0, 1.0) * gx, y = std::clamp(static_cast<double>(v), 0.0, 1.0) * gy;
  const int x0 = std::min(static_cast<int>(x), gx - 1), y0 = std::min(static_cast<int>(y), gy - 1);
  const double fx = x - x0, fy = y - y0;
  const int w = gx + 1;
  return {{y0 * w + x0, y0 * w + x0 + 1, (y0 + 1) * w + x0, (y0 + 1) * w + x0 + 1},
          {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy}};
}
}  // namespace

DepthCorrection::DepthCorrection(int grid_x, int grid_y, Eigen::VectorXd node_log_ratio)
    : gx_(grid_x), gy_(grid_y), nodes_(std::move(node_log_ratio)) {
  if (gx_ < 1 || gy_ < 1 || nodes_.size() != (gx_ + 1) * (gy_ + 1))
    throw Error("depth correction: the grid needs at least one cell and one value per node");
}

double DepthCorrection::logRatio(float u, float v) const {
  const Stencil s = stencil(gx_, gy_, u, v);
  double f = 0;
  for (int k = 0; k < 4; ++k) f += s.weight[k] * nodes_[s.index[k]];
  return f;
}

cv::Mat DepthCorrection::apply(const cv::Mat& depth) const {
  CV_Assert(depth.type() == CV_32FC1);
  cv::Mat out(depth.size(), CV_32FC1);
  for (int y = 0; y < depth.rows; ++y) {
    const float* in = depth.ptr<float>(y);
    float* o = out.ptr<float>(y);
    const float v = (y + 0.5f) / depth.rows;
    for (int x = 0; x < depth.cols; ++x) {
      const float d = in[x];
      o[x] = d > 0 && std::isfinite(d) ? d * static_cast<float>(std::exp(logRatio((x + 0.5f) / depth.cols, v))) : d;
    }
  }
  return out;
}

namespace {
// A sample both fit and residual can use.
bool usable(const DepthSample& s) {
  return s.base_depth > 0 && s.depth > 0 && std::isfinite(s.base_depth) && std::isfinite(s.depth);
}

// |log(depth / (corrected base_depth))| at one sample; NaN where it is not usable.
double absLogResidual(const DepthCorrection& c, const DepthSample& s) {
  if (!usable(s)) return std::numeric_limits<double>::quiet_NaN();
  return std::abs(std::log(static_cast<double>(s.depth) / s.base_depth) - c.logRatio(s.uv.x(), s.uv.y()));
}

// The median of the finite values (the upper one of an even count); infinity if there are none.
double medianOfFinite(std::vector<double> r) {
  r.erase(std::remove_if(r.begin(), r.end(), [](double x) { return !std::isfinite(x); }), r.end());
  if (r.empty()) return std::numeric_limits<double>::infinity();
  std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
  return r[r.size() / 2];
}
}  // namespace

double DepthCorrection::medianAbsLogResidual(const std::vector<DepthSample>& samples) const {
  std::vector<double> r;
  r.reserve(samples.size());
  for (const DepthSample& s : samples) r.push_back(absLogResidual(*this, s));
  return medianOfFinite(std::move(r));
}

std::optional<DepthCorrection> fitDepthCorrection(const std::vector<DepthSample>& samples,
                                                  const DepthCorrectionSettings& settings) {
  if (settings.grid_x < 1 || settings.grid_y < 1 || !(settings.huber_log > 0) || settings.smoothness < 0)
    throw Error("depth correction: grid, Huber threshold and smoothness must be positive");
  std::vector<Stencil> stencils;
  std::vector<double> y;
  for (const DepthSample& s : samples) {
    if (!usable(s)) continue;
    stencils.push_back(stencil(settings.grid_x, settings.grid_y, s.uv.x(), s.uv.y()));
    y.push_back(std::log(static_cast<double>(s.depth) / s.base_depth));
  }
  const int m = static_cast<int>(y.size());
  if (m < settings.min_samples) return std::nullopt;
  const int w = settings.grid_x + 1, h = settings.grid_y + 1, n = w * h;
  // Smoothness scaled with the samples, so its meaning does not change with their number; a small pull
  // towards no correction keeps nodes far from every sample defined.
  const double lambda = settings.smoothness * m / n, ridge = 1e-3 * m / n;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);
  auto second_difference = [&](int a, int b, int c) {
    const int idx[3] = {a, b, c};
    const double coef[3] = {1, -2, 1};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) S(idx[i], idx[j]) += lambda * coef[i] * coef[j];
  };
  for (int r = 0; r < h; ++r)
    for (int c = 1; c + 1 < w; ++c) second_difference(r * w + c - 1, r * w + c, r * w + c + 1);
  for (int c = 0; c < w; ++c)
    for (int r = 1; r + 1 < h; ++r) second_difference((r - 1) * w + c, r * w + c, (r + 1) * w + c);
  S.diagonal().array() += ridge;

  Eigen::VectorXd f = Eigen::VectorXd::Zero(n);
  std::vector<double> weight(static_cast<std::size_t>(m), 1.0);
  for (int it = 0; it < std::max(1, settings.iterations); ++it) {
    Eigen::MatrixXd A = S;
    Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < m; ++i) {
      const Stencil& s = stencils[static_cast<std::size_t>(i)];
      const double wi = weight[static_cast<std::size_t>(i)];
      for (int p = 0; p < 4; ++p) {
        b[s.index[p]] += wi * s.weight[p] * y[static_cast<std::size_t>(i)];
        for (int q = 0; q < 4; ++q) A(s.index[p], s.index[q]) += wi * s.weight[p] * s.weight[q];
      }
    }
    f = A.ldlt().solve(b);
    // Huber weights from the residuals of this round.
    for (int i = 0; i < m; ++i) {
      const Stencil& s = stencils[static_cast<std::size_t>(i)];
      double fi = 0;
      for (int p = 0; p < 4; ++p) fi += s.weight[p] * f[s.index[p]];
      const double r = std::abs(fi - y[static_cast<std::size_t>(i)]);
      weight[static_cast<std::size_t>(i)] = r <= settings.huber_log ? 1.0 : settings.huber_log / r;
    }
  }
  if (!f.allFinite()) return std::nullopt;
  f = f.cwiseMax(-settings.max_log_correction).cwiseMin(settings.max_log_correction);
  return DepthCorrection(settings.grid_x, settings.grid_y, f);
}

namespace {
// A candidate judged by points it was not fitted to: its median residual (for a fit, two-fold over alternate
// samples: the mean of each half's median under the other half's fit; infinity when a half cannot be fitted),
// and each sample's residual (NaN where unusable). A fit judged on its own points always looks better than
// none; held-out points are the fair test.
struct Judged {
  double median = std::numeric_limits<double>::infinity();
  std::vector<double> residual;
};

Judged asItIs(const std::vector<DepthSample>& samples, const DepthCorrection& none) {
  Judged j;
  if (samples.empty()) return j;
  for (const DepthSample& s : samples) j.residual.push_back(absLogResidual(none, s));
  j.median = medianOfFinite(j.residual);
  return j;
}

Judged heldOut(const std::vector<DepthSample>& samples, const DepthCorrectionSettings& settings) {
  Judged j;
  std::vector<DepthSample> half[2];
  for (std::size_t i = 0; i < samples.size(); ++i) half[i % 2].push_back(samples[i]);
  const std::optional<DepthCorrection> a = fitDepthCorrection(half[0], settings);
  const std::optional<DepthCorrection> b = fitDepthCorrection(half[1], settings);
  if (!a || !b) return j;
  // Each sample under the other half's fit; per half, the median of those.
  std::vector<double> by_half[2];
  for (std::size_t i = 0; i < samples.size(); ++i) {
    j.residual.push_back(absLogResidual(i % 2 == 0 ? *b : *a, samples[i]));
    by_half[i % 2].push_back(j.residual.back());
  }
  j.median = 0.5 * (medianOfFinite(std::move(by_half[1])) + medianOfFinite(std::move(by_half[0])));
  return j;
}

// Whether `c` meets the points better than `base` beyond chance: of the points both judge (paired by their
// place in the image), more are met closer by c than a fair coin would give in 2 standard deviations (a sign
// test, one-sided, about 2%). A smaller median alone can be the luck of which points the bundle kept.
bool significantlyBetter(const std::vector<DepthSample>& c_samples, const Judged& c,
                         const std::vector<DepthSample>& base_samples, const Judged& base) {
  std::map<std::pair<float, float>, double> base_at;
  for (std::size_t i = 0; i < base_samples.size(); ++i)
    if (std::isfinite(base.residual[i])) base_at[{base_samples[i].uv.x(), base_samples[i].uv.y()}] = base.residual[i];
  int better = 0, differ = 0;
  for (std::size_t i = 0; i < c_samples.size(); ++i) {
    const auto it = base_at.find({c_samples[i].uv.x(), c_samples[i].uv.y()});
    if (it == base_at.end() || !std::isfinite(c.residual[i]) || c.residual[i] == it->second) continue;
    ++differ;
    better += c.residual[i] < it->second;
  }
  return differ > 0 && better > 0.5 * differ + std::sqrt(static_cast<double>(differ));
}
}  // namespace

std::optional<ChosenCorrection> fitDepthCorrectionOnBest(const std::vector<DepthSample>& on_refined,
                                                         const std::vector<DepthSample>& on_network,
                                                         const DepthCorrectionSettings& settings) {
  const double inf = std::numeric_limits<double>::infinity();
  const DepthCorrection none(settings.grid_x, settings.grid_y,
                             Eigen::VectorXd::Zero((settings.grid_x + 1) * (settings.grid_y + 1)));
  // Four candidates, each judged by points it was not fitted to: either depth corrected, or as it is.
  struct Candidate {
    CorrectionBase base;
    bool fitted;
    Judged judged;
  };
  const Candidate candidates[] = {{CorrectionBase::Refined, false, asItIs(on_refined, none)},
                                  {CorrectionBase::Network, false, asItIs(on_network, none)},
                                  {CorrectionBase::Refined, true, heldOut(on_refined, settings)},
                                  {CorrectionBase::Network, true, heldOut(on_network, settings)}};
  // The refined depth as it is is what a key-frame has without a correction: another candidate replaces it
  // only when the points prefer it beyond chance. Of those, the one that meets them best (smallest median).
  const Candidate& kept = candidates[0];
  std::vector<const Candidate*> order;
  for (const Candidate& c : candidates) order.push_back(&c);
  std::stable_sort(order.begin(), order.end(),
                   [](const Candidate* a, const Candidate* b) { return a->judged.median < b->judged.median; });
  const Candidate* best = nullptr;
  for (const Candidate* c : order) {
    if (!(c->judged.median < inf)) break;
    if (c == &kept || !(kept.judged.median < inf) ||
        significantlyBetter(c->base == CorrectionBase::Refined ? on_refined : on_network, c->judged, on_refined,
                            kept.judged)) {
      best = c;
      break;
    }
  }
  if (!best) return std::nullopt;
  const double r_refined = candidates[2].judged.median, r_network = candidates[3].judged.median;
  if (!best->fitted) {
    // The refined depth as it is: nothing to apply. The network's as it is: the identity on it.
    if (best->base == CorrectionBase::Refined) return std::nullopt;
    return ChosenCorrection{none, CorrectionBase::Network, r_refined, r_network};
  }
  const std::optional<DepthCorrection> fit =
      fitDepthCorrection(best->base == CorrectionBase::Refined ? on_refined : on_network, settings);
  if (!fit) return std::nullopt;
  return ChosenCorrection{*fit, best->base, r_refined, r_network};
}

}  // namespace cnnslam::depth
