// bench_cnn: what the networks cost and how good PyDNet's raw depth is, as tables.
//   bench_cnn [--every N] [--threads N]
// 1. forward time per network at its input size (median of 5 after one warm-up) and the process's peak RSS while
//    it runs (the peak is reset before each network through /proc/self/clear_refs);
// 2. PyDNet's raw depth accuracy on 7-Scenes redkitchen (all 600 frames by default) with the card's nominal scale
//    and with the best per-frame scale (median ratio, an upper bound);
// 3. the PASCAL classes ESPNetv2-s2 predicts on every 20th frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/cnn/segmenter.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/process_memory.h"

namespace fs = std::filesystem;
using namespace cnnslam;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

fs::path sharedDir() {
  if (const char* env = std::getenv("CNNSLAM_SHARED_DIR")) return env;
  return CNNSLAM_SHARED_DEFAULT;
}

}  // namespace

int main(int argc, char** argv) {
  int every = 1, threads = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--every")) every = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(argv[i + 1]);
  }
  const fs::path models = CNNSLAM_MODELS_DIR;
  const fs::path data = sharedDir() / "data" / "7scenes-redkitchen-a";
  try {
    const auto dataset = io::openDataset(data);
    const data::Frame frame0 = dataset->frame(0);
    cnn::OnnxOptions opt;
    opt.threads = threads;

    std::printf("## Forward time, %d thread(s), median of 5 after a warm-up\n\n", threads);
    std::printf("| network | input | forward ms (median) | min ms | peak RSS MB |\n|---|---|---|---|---|\n");
    for (const char* card_file : {"pydnet-matterport.yaml", "espnetv2-pascal-s2.yaml", "espnetv2-pascal-s1.yaml",
                                  "espnet-cityscapes.yaml"}) {
      util::resetPeakMemory();
      const cnn::ModelCard card = cnn::loadModelCard(models / card_file);
      std::unique_ptr<cnn::OnnxDepthPredictor> depth;
      std::unique_ptr<cnn::OnnxSegmenter> seg;
      if (card.task == cnn::Task::Depth) depth = std::make_unique<cnn::OnnxDepthPredictor>(card, opt);
      else seg = std::make_unique<cnn::OnnxSegmenter>(card, opt);
      std::vector<double> ms;
      for (int k = 0; k < 6; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        if (depth) depth->predict(frame0.image_bgr, dataset->camera());
        else seg->segment(frame0.image_bgr);
        const double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (k > 0) ms.push_back(t);
      }
      std::printf("| %s | %dx%d | %.0f | %.0f | %.0f |\n", card.name.c_str(), card.input_width, card.input_height,
                  median(ms), *std::min_element(ms.begin(), ms.end()), util::peakMemoryMib());
      std::fflush(stdout);
    }
    std::printf("\n(time includes resizing to the input and back, softmax for the segmenters)\n\n");

    cnn::OnnxDepthPredictor pydnet(cnn::loadModelCard(models / "pydnet-matterport.yaml"), opt);
    cnn::OnnxSegmenter pascal(cnn::loadModelCard(models / "espnetv2-pascal-s2.yaml"), opt);
    eval::DepthMetricsAccumulator nominal, best;
    std::vector<double> scales;
    std::vector<int> present(pascal.classNames().size(), 0);
    std::vector<double> share(pascal.classNames().size(), 0.0);
    int seg_frames = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = 0; i < dataset->size(); i += every) {
      const data::Frame f = dataset->frame(i);
      const cnn::DepthPrediction p = pydnet.predict(f.image_bgr, dataset->camera());
      nominal.add(eval::computeDepthMetrics(p.depth_m, f.depth_m));
      eval::DepthMetricsOptions med;
      med.median_scale = true;
      const eval::DepthMetrics m = eval::computeDepthMetrics(p.depth_m, f.depth_m, med);
      best.add(m);
      scales.push_back(m.scale);
      if (i % 20 == 0) {
        const cnn::Segmentation s = pascal.segment(f.image_bgr);
        std::vector<size_t> counts(present.size(), 0);
        for (auto it = s.labels.begin<uchar>(); it != s.labels.end<uchar>(); ++it) ++counts[*it];
        for (size_t c = 0; c < counts.size(); ++c) {
          const double sh = double(counts[c]) / s.labels.total();
          share[c] += sh;
          present[c] += sh >= 0.01;
        }
        ++seg_frames;
      }
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double mean_s = 0, var_s = 0;
    for (double s : scales) mean_s += s / scales.size();
    for (double s : scales) var_s += (s - mean_s) * (s - mean_s) / scales.size();

    std::printf("## PyDNet raw depth on 7-Scenes redkitchen, %zu frames (every %d), Kinect depth as truth\n\n",
                nominal.frames(), every);
    std::printf("| scale | correct (within 10%%), frame mean | pixel-weighted | abs-rel (frame mean) | RMSE m |\n");
    std::printf("|---|---|---|---|---|\n");
    std::printf("| card nominal 0.148 m/unit | %.1f%% | %.1f%% | %.3f | %.3f |\n", 100 * nominal.meanCorrectShare(),
                100 * nominal.total().correctShare(), nominal.meanAbsRel(), nominal.meanRmseM());
    std::printf("| best per frame (median ratio, bound) | %.1f%% | %.1f%% | %.3f | %.3f |\n",
                100 * best.meanCorrectShare(), 100 * best.total().correctShare(), best.meanAbsRel(), best.meanRmseM());
    std::printf("\nbest per-frame scale relative to the card's: mean %.3f, coefficient of variation %.3f\n",
                mean_s, std::sqrt(var_s) / mean_s);
    std::printf("(%.1f s for depth on %zu frames plus segmentation on %d)\n\n", secs, nominal.frames(), seg_frames);

    std::printf("## ESPNetv2-s2 PASCAL classes on %d frames (every 20th)\n\n", seg_frames);
    std::printf("| class | frames with >= 1%% of pixels | mean share of pixels |\n|---|---|---|\n");
    for (size_t c = 0; c < present.size(); ++c)
      if (present[c] > 0 || share[c] > 0)
        std::printf("| %s | %d | %.1f%% |\n", pascal.classNames()[c].c_str(), present[c], 100 * share[c] / seg_frames);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_cnn: %s\n", e.what());
    return 1;
  }
  return 0;
}
