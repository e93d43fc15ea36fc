// Pyramid::build() on a fixed random frame: the per-frame cost of the direct tracker's input.
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "cnnslam/image/pyramid.h"

namespace {

void buildPyramid(benchmark::State& state, int type) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  cv::Mat img(h, w, type);
  cv::RNG rng(1);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  cnnslam::image::Pyramid pyr(w, h, 4);
  for (auto _ : state) {
    pyr.build(img);
    benchmark::DoNotOptimize(pyr.level(3).grad_mag.data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(w) * h);
}

void BM_BuildGray(benchmark::State& state) { buildPyramid(state, CV_8UC1); }
void BM_BuildBgr(benchmark::State& state) { buildPyramid(state, CV_8UC3); }
void BM_BuildFloat(benchmark::State& state) { buildPyramid(state, CV_32FC1); }

}  // namespace

BENCHMARK(BM_BuildGray)->Args({640, 480})->Args({320, 240})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BuildBgr)->Args({640, 480})->Args({320, 240})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BuildFloat)->Args({640, 480})->Args({320, 240})->Unit(benchmark::kMicrosecond);
