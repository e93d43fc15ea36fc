// Render speed of the synthetic renderer: one frame at several resolutions and supersampling factors, and the
// whole per-frame cost of writeSequence (render + PNG / TIFF encoding). Prints a table.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <tbb/info.h>

#include "cnnslam/synth/renderer.h"
#include "cnnslam/synth/sequence_writer.h"

namespace {
using Clock = std::chrono::steady_clock;

struct Timing {
  double wall_s, cpu_s;  // medians; CPU time summed over threads (robust when other jobs share the cores)
};

template <typename F>
Timing median(int reps, F&& f) {
  std::vector<double> wall, cpu;
  for (int i = 0; i < reps; ++i) {
    const auto start = Clock::now();
    const std::clock_t c0 = std::clock();
    f();
    cpu.push_back(static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    wall.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}
}  // namespace

int main() {
  using namespace cnnslam::synth;
  std::printf("synth renderer, %d threads (TBB default concurrency)\n\n", tbb::info::default_concurrency());
  std::printf("%-10s %-11s %14s %13s %18s\n", "size", "supersample", "wall ms/frame", "CPU ms/frame",
              "Mrays / CPU-s");
  const Scene scene = Scene::generate(1);
  const CameraMotion motion = CameraMotion::create(scene, MotionKind::Handheld, 10.0, 1);
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{320, 240}, {640, 480}}) {
    const cnnslam::camera::PinholeCamera cam(w, h, 525.0 * w / 640, 525.0 * w / 640, 0.5 * (w - 1), 0.5 * (h - 1));
    for (int ss : {1, 2, 3}) {
      RenderOptions ro;
      ro.supersample = ss;
      int k = 0;
      const Timing t = median(7, [&] { render(scene, cam, motion.poseAt(0.5 * k++), ro); });
      const double rays = static_cast<double>(w) * h * (ss * ss + 1);  // colour samples + the depth ray
      std::printf("%4dx%-5d %-11d %14.1f %13.1f %18.2f\n", w, h, ss, 1e3 * t.wall_s, 1e3 * t.cpu_s,
                  rays / t.cpu_s / 1e6);
    }
  }

  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "cnnslam_bench_synth";
  std::filesystem::remove_all(dir);
  SynthOptions o;
  o.num_frames = 20;
  const SequenceSummary summary = writeSequence(dir, o);
  std::printf("\nwriteSequence 640x480, supersample 2, %d frames: %.1f ms/frame (render + rgb/depth PNG + TIFF)\n",
              o.num_frames, 1e3 * summary.render_seconds / o.num_frames);
  std::filesystem::remove_all(dir);
  return 0;
}
