#pragma once
// Procedural textures: analytic functions of 2D surface coordinates in metres, so the same surface point has
// the same colour from every view. Edges are linear ramps a few millimetres wide in world units (band-limited
// enough for 2x2 supersampling at room-scale distances, still sharp edges and corners to a feature detector).
#include <cstdint>

#include <Eigen/Core>

#include "cnnslam/synth/scene.h"

namespace cnnslam::synth {

// Half-width of every pattern edge (a ramp from one colour to the other over 2 * kEdgeHalfWidthM).
inline constexpr double kEdgeHalfWidthM = 0.004;

// splitmix64: a tiny, well-mixed, portable hash (results are identical on every platform).
inline uint64_t hashMix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
inline uint64_t hashCombine(uint64_t seed, int64_t a, int64_t b = 0) {
  return hashMix(seed ^ hashMix(static_cast<uint64_t>(a) * 0x632be59bd9b4e019ULL + static_cast<uint64_t>(b)));
}
// Uniform in [0, 1).
inline double hashUnit(uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }

// Smooth (C2) value noise in [-1, 1], lattice spacing 1.
double valueNoise(uint64_t seed, double x, double y);

// Albedo of a material at surface coordinates (s, t) in metres; in [0, 1].
Eigen::Vector3f evaluateTexture(const Material& material, double s, double t);

}  // namespace cnnslam::synth
