// Tracking benchmark (issue: direct photometric tracking, RGB-D mode): accuracy and speed of the frame loop
// on rendered sequences with exact ground truth and on ../shared/data/7scenes-redkitchen-a.
// Frames are rendered / loaded into memory first; the frame loop then runs on ONE thread, and the table
// gives per-frame times (median, 90th percentile), the share of each stage and the Gauss-Newton iterations
// per pyramid level. Usage: bench_tracking [--quick] [--shared DIR]
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cnnslam/eval/ate.h"
#include "cnnslam/eval/stats.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/publish/recorder.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/system/odometry.h"

using namespace cnnslam;
namespace fs = std::filesystem;

namespace {
struct Sequence {
  std::string name;
  camera::PinholeCamera camera;
  std::vector<data::Frame> frames;
};

Sequence renderSynthetic(const std::string& name, synth::MotionKind kind, uint64_t seed, int frames,
                         double path_length_m, double textured) {
  synth::SynthOptions o;
  o.seed = seed;
  o.num_frames = frames;
  o.width = 320;
  o.height = 240;
  o.motion = kind;
  o.textured_fraction = textured;
  if (path_length_m > 0) o.motion_options.path_length_m = path_length_m;
  return Sequence{name, synth::synthCamera(o), synth::renderFrames(o)};
}

void runAndPrint(const Sequence& seq) {
  publish::Recorder sink;
  system::SensorDepthSource depth;
  system::Odometry odo(seq.camera, {}, depth, sink);
  {
    // The frame loop on one core, as the paper's frame-wise thread.
    tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    cv::setNumThreads(1);
    for (const auto& f : seq.frames) odo.process(f);
    cv::setNumThreads(-1);
  }
  data::Trajectory gt;
  double path = 0;
  for (size_t i = 0; i < seq.frames.size(); ++i) {
    gt.push_back({seq.frames[i].timestamp_s, *seq.frames[i].T_w_c_gt});
    if (i) path += (gt[i].T_w_c.translation() - gt[i - 1].T_w_c.translation()).norm();
  }
  eval::AteOptions se3, sim3;
  sim3.alignment = eval::Alignment::Sim3;
  const double ate_se3 = eval::computeAte(gt, sink.trajectory, se3).error_m.rmse;
  const double ate_sim3 = eval::computeAte(gt, sink.trajectory, sim3).error_m.rmse;
  std::vector<double> total, non_kf;
  double pre = 0, pyr = 0, align = 0, kf = 0;
  double iters[4] = {0, 0, 0, 0};
  int tracked = 0;
  for (const auto& r : sink.frames) {
    total.push_back(r.tracking_ms);
    if (!r.new_keyframe) non_kf.push_back(r.tracking_ms);
    pre += r.preprocess_ms;
    pyr += r.pyramid_ms;
    align += r.align_ms;
    kf += r.keyframe_ms;
    if (r.tracked && r.index > 0) {
      ++tracked;
      for (int l = 0; l < 4; ++l) iters[l] += r.iterations[static_cast<size_t>(l)];
    }
  }
  const double sum = pre + pyr + align + kf;
  const auto& st = odo.stats();
  std::printf("| %-28s | %5d | %4d | %4d | %6.2f | %8.4f | %8.4f | %6.3f | %6.3f | %6.0f | %2.0f/%2.0f/%2.0f/%2.0f | "
              "%4.1f/%4.1f/%4.1f/%4.1f |\n",
              seq.name.c_str(), st.frames, st.keyframes, st.lost_frames, path, ate_se3, ate_sim3, eval::percentile(total, 0.5),
              eval::percentile(total, 0.9), 1000.0 / eval::percentile(total, 0.5), 100 * pre / sum, 100 * pyr / sum, 100 * align / sum,
              100 * kf / sum, iters[3] / std::max(1, tracked), iters[2] / std::max(1, tracked),
              iters[1] / std::max(1, tracked), iters[0] / std::max(1, tracked));
  std::fflush(stdout);
}
}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  fs::path shared = "../shared";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) quick = true;
    else if (!std::strcmp(argv[i], "--shared") && i + 1 < argc) shared = argv[++i];
  }
  std::printf("RGB-D mode (key-frame depth from the sensor / renderer), 320x240, 4 levels, frame loop on 1 thread.\n");
  std::printf("ATE in metres (SE3 = rigid alignment, as evaluate_ate.py); times per frame in ms; time split: "
              "preprocess/pyramid/align/key-frame %%; GN iterations per level coarse..fine.\n\n");
  std::printf("| sequence | frames | kf | lost | path m | ATE SE3 | ATE Sim3 | med ms | p90 ms | fps | time split %% | "
              "iterations L3/L2/L1/L0 |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  const int frames = quick ? 90 : 360;
  const std::vector<uint64_t> seeds = quick ? std::vector<uint64_t>{1} : std::vector<uint64_t>{1, 2, 3};
  for (uint64_t seed : seeds) {
    runAndPrint(renderSynthetic("synth handheld 3m seed " + std::to_string(seed), synth::MotionKind::Handheld, seed,
                                frames, quick ? 0.75 : 3.0, 1.0));
    runAndPrint(renderSynthetic("synth rotation seed " + std::to_string(seed), synth::MotionKind::Rotation, seed,
                                frames, 0, 1.0));
    runAndPrint(renderSynthetic("synth mixed seed " + std::to_string(seed), synth::MotionKind::Mixed, seed, frames,
                                0, 1.0));
    runAndPrint(renderSynthetic("synth handheld half-plain " + std::to_string(seed), synth::MotionKind::Handheld,
                                seed, frames, quick ? 0.75 : 3.0, 0.5));
  }
  const fs::path seven = shared / "data/7scenes-redkitchen-a";
  if (fs::exists(seven)) {
    auto ds = io::openDataset(seven);
    Sequence s{"7-Scenes redkitchen 0-599", ds->camera(), {}};
    const size_t n = quick ? 150 : ds->size();
    for (size_t i = 0; i < n; ++i) s.frames.push_back(ds->frame(i));
    runAndPrint(s);
  } else {
    std::printf("(7-Scenes skipped: %s not found)\n", seven.string().c_str());
  }
  return 0;
}
