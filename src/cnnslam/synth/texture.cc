#include "cnnslam/synth/texture.h"

#include <algorithm>
#include <cmath>

namespace cnnslam::synth {

namespace {

constexpr double kEdge = kEdgeHalfWidthM;

// 0 for d <= -kEdge, 1 for d >= kEdge, linear between: the anti-aliased inside test of a signed distance.
inline double ramp(double d) { return std::clamp(0.5 + d / (2.0 * kEdge), 0.0, 1.0); }

// Square wave in [-1, 1] with cells of width w, each edge a ramp of width 2 * kEdge.
inline double squareWave(double x, double w) {
  const double period = 2.0 * w;
  const double u = x - period * std::floor(x / period);  // [0, 2w)
  double d, sign;
  if (u < w) {
    sign = 1.0;
    d = std::min(u, w - u);
  } else {
    sign = -1.0;
    d = std::min(u - w, period - u);
  }
  return sign * std::min(1.0, d / kEdge);
}

inline Eigen::Vector3f lerp(const Eigen::Vector3f& a, const Eigen::Vector3f& b, double w) {
  return a + static_cast<float>(w) * (b - a);
}

inline double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

// One mix per lattice point (the noise is the hot spot of rendering); odd multipliers decorrelate the axes.
inline double latticeValue(uint64_t seed, int64_t ix, int64_t iy) {
  const uint64_t h = hashMix(seed ^ (static_cast<uint64_t>(ix) * 0x9e3779b97f4a7c15ULL) ^
                             (static_cast<uint64_t>(iy) * 0xc2b2ae3d27d4eb4fULL));
  return 2.0 * hashUnit(h) - 1.0;
}

Eigen::Vector3f tiles(const Material& m, double a, double b) {
  const double w = m.scale_m;
  const double h = m.scale_m * m.aspect;
  const double row = std::floor(b / h);
  // Every other row shifted by half a tile (brick bond) for half the materials: T-junctions as well as crosses.
  const bool brick = (m.seed & 1u) != 0;
  const double offset = (brick && (static_cast<int64_t>(row) & 1)) ? 0.5 * w : 0.0;
  const double col = std::floor((a + offset) / w);
  const double fa = a + offset - col * w;
  const double fb = b - row * h;
  const double d = std::min(std::min(fa, w - fa), std::min(fb, h - fb));
  const uint64_t hc = hashCombine(m.seed, static_cast<int64_t>(col), static_cast<int64_t>(row));
  const double mix = hashUnit(hc);
  const double bright = 0.7 + 0.5 * hashUnit(hashMix(hc));
  const Eigen::Vector3f cell = lerp(m.base_rgb, m.second_rgb, mix) * static_cast<float>(bright);
  const Eigen::Vector3f grout = m.base_rgb * 0.35f;
  // The grout (half-width > kEdge) covers the cell border, so neighbouring cell colours never meet.
  const double grout_half = std::max(0.006, 0.03 * w);
  return lerp(grout, cell, ramp(d - grout_half));
}

Eigen::Vector3f checker(const Material& m, double a, double b) {
  const double p = 0.5 + 0.5 * squareWave(a, m.scale_m) * squareWave(b, m.scale_m * m.aspect);
  return lerp(m.second_rgb, m.base_rgb, p);
}

Eigen::Vector3f stripes(const Material& m, double a, double b) {
  const double p = 0.5 + 0.5 * squareWave(a, 0.5 * m.scale_m);
  // Finer cross-stripes at an unrelated scale: corners where they cross the main stripes.
  const double q = 0.5 + 0.5 * squareWave(b, m.scale_m * 0.37);
  return lerp(m.second_rgb, m.base_rgb, p) * static_cast<float>(0.8 + 0.2 * q);
}

Eigen::Vector3f panels(const Material& m, double a, double b) {
  const double cell = 4.0 * m.scale_m;
  const double ci = std::floor(a / cell), cj = std::floor(b / cell);
  const double fa = a - ci * cell, fb = b - cj * cell;
  const uint64_t h = hashCombine(m.seed ^ 0x5a5aULL, static_cast<int64_t>(ci), static_cast<int64_t>(cj));
  const Eigen::Vector3f wall = m.base_rgb;
  if (hashUnit(h) > 0.7) return wall;
  // A framed picture inset in the cell (insets >= 0.06 cell, so pictures never touch each other).
  const double l = (0.06 + 0.25 * hashUnit(hashMix(h + 1))) * cell;
  const double r = (0.06 + 0.25 * hashUnit(hashMix(h + 2))) * cell;
  const double t = (0.06 + 0.25 * hashUnit(hashMix(h + 3))) * cell;
  const double btm = (0.06 + 0.25 * hashUnit(hashMix(h + 4))) * cell;
  const double d = std::min(std::min(fa - l, cell - r - fa), std::min(fb - t, cell - btm - fb));
  const double frame_m = 0.015 + 0.02 * hashUnit(hashMix(h + 5));
  const Eigen::Vector3f frame = m.second_rgb * 0.5f;
  Eigen::Vector3f c1(static_cast<float>(hashUnit(hashMix(h + 6))), static_cast<float>(hashUnit(hashMix(h + 7))),
                     static_cast<float>(hashUnit(hashMix(h + 8))));
  const Eigen::Vector3f c2 = Eigen::Vector3f::Ones() - c1;
  const double pic_scale = 0.06 + 0.1 * hashUnit(hashMix(h + 9));
  const double n = valueNoise(h, a / pic_scale, b / pic_scale);
  Eigen::Vector3f picture = lerp(c1, c2, 0.5 + 0.5 * n);
  // Half of the pictures get a hard-edged motif (a checker) for corners inside the picture too.
  if (hashUnit(hashMix(h + 10)) < 0.5) {
    const double sq = 0.5 + 0.5 * squareWave(a, 2.0 * pic_scale) * squareWave(b, 2.0 * pic_scale);
    picture = lerp(picture * 0.45f, picture, sq);
  }
  const Eigen::Vector3f framed = lerp(frame, picture, ramp(d - frame_m));
  return lerp(wall, framed, ramp(d));
}

}  // namespace

double valueNoise(uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  const double u = fade(x - fx), v = fade(y - fy);
  const double v00 = latticeValue(seed, ix, iy), v10 = latticeValue(seed, ix + 1, iy);
  const double v01 = latticeValue(seed, ix, iy + 1), v11 = latticeValue(seed, ix + 1, iy + 1);
  return (v00 + u * (v10 - v00)) + v * ((v01 + u * (v11 - v01)) - (v00 + u * (v10 - v00)));
}

Eigen::Vector3f evaluateTexture(const Material& m, double s, double t) {
  if (!m.textured) return m.base_rgb;
  double a = s, b = t;
  if (m.angle_rad != 0.0) {
    const double ca = std::cos(m.angle_rad), sa = std::sin(m.angle_rad);
    a = ca * s - sa * t;
    b = sa * s + ca * t;
  }
  Eigen::Vector3f albedo;
  switch (m.pattern) {
    case PatternKind::Tiles: albedo = tiles(m, a, b); break;
    case PatternKind::Checker: albedo = checker(m, a, b); break;
    case PatternKind::Stripes: albedo = stripes(m, a, b); break;
    case PatternKind::Panels: albedo = panels(m, a, b); break;
    default: albedo = m.base_rgb; break;
  }
  // Smooth blobs at two scales plus a faint fine grain: gradient nearly everywhere for dense methods.
  const double ns = m.noise_scale_m;
  const double blobs = 0.65 * valueNoise(m.seed + 11, s / ns, t / ns) +
                       0.35 * valueNoise(m.seed + 12, 2.3 * s / ns, 2.3 * t / ns);
  const double grain = valueNoise(m.seed + 13, s / 0.03, t / 0.03);
  const double bright = std::max(0.05, 1.0 + m.noise_amplitude * blobs + 0.06 * grain);
  return (albedo * static_cast<float>(bright)).cwiseMax(0.0f).cwiseMin(1.0f);
}

}  // namespace cnnslam::synth
