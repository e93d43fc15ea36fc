// cnnslam synth: render a synthetic indoor sequence (TUM RGB-D layout) with exact depth and ground truth.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>

#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/util/error.h"
#include "commands.h"

namespace cnnslam::app {

void registerSynth(CLI::App& root) {
  struct Args {
    std::string out;
    std::string motion = "handheld";
    synth::SynthOptions options;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  synth::SynthOptions& o = args->options;
  CLI::App* sub = root.add_subcommand(
      "synth", "Render a synthetic indoor sequence (TUM RGB-D layout: rgb/, depth/, depth_exact/, groundtruth.txt, "
               "camera.yaml) with exact depth and ground-truth poses");
  sub->add_option("--out,-o", args->out, "Output folder (created if its parent exists)")->required();
  sub->add_option("--seed", o.seed, "Scene, trajectory and noise seed")->capture_default_str();
  sub->add_option("--frames,-n", o.num_frames, "Number of frames")->capture_default_str();
  sub->add_option("--fps", o.fps, "Frame rate (Hz)")->capture_default_str();
  sub->add_option("--motion", args->motion, "Camera motion: handheld, orbit, rotation or mixed")
      ->capture_default_str();
  sub->add_option("--width", o.width, "Image width (px)")->capture_default_str();
  sub->add_option("--height", o.height, "Image height (px)")->capture_default_str();
  sub->add_option("--fx", o.fx, "Focal length (px); default 525 * width / 640")->check(CLI::PositiveNumber);
  sub->add_option("--textured", o.textured_fraction,
                  "Fraction of surfaces that are textured: 1 all, 0 none (texture-less)")
      ->capture_default_str();
  sub->add_option("--noise", o.noise_sigma, "Gaussian image noise sigma (grey levels)")->capture_default_str();
  sub->add_option("--blur", o.motion_blur, "Motion blur: sub-frame renders across the shutter (0 = off)")
      ->capture_default_str();
  sub->add_option("--shutter", o.shutter_fraction, "Shutter time as a fraction of the frame interval (blur)")
      ->capture_default_str();
  sub->add_option("--exposure", o.exposure_change, "Amplitude of smooth per-frame gain/offset changes (0 = off)")
      ->capture_default_str();
  sub->add_option("--speed", o.motion_options.speed_mps, "Mean translation speed (m/s)")->capture_default_str();
  sub->add_option("--path-length", o.motion_options.path_length_m,
                  "Total path length (m); overrides --speed (handheld, orbit, mixed)");
  sub->add_option("--supersample", o.supersample, "Anti-aliasing: n x n colour samples per pixel")
      ->capture_default_str();
  sub->add_flag("--quiet,-q", args->quiet, "No progress output");

  sub->callback([args] {
    synth::SynthOptions opts = args->options;
    opts.motion = synth::parseMotionKind(args->motion);
    synth::validate(opts);
    const bool show = !args->quiet && ::isatty(::fileno(stderr));  // progress only for a person watching
    int last_percent = -1;
    auto progress = [&](int done, int total) {
      const int percent = 100 * done / total;
      if (show && percent / 10 != last_percent / 10) {
        std::fprintf(stderr, "\rrendering: %d / %d frames", done, total);
        std::fflush(stderr);
        last_percent = percent;
      }
    };
    const synth::SequenceSummary s = synth::writeSequence(args->out, opts, progress);
    if (show) std::fprintf(stderr, "\n");
    std::printf("wrote %d frames (%dx%d, %s motion, %.2f s, ground-truth path %.2f m) to %s in %.1f s\n",
                s.num_frames, opts.width, opts.height, synth::toString(opts.motion).c_str(), s.duration_s,
                s.path_length_m, s.out_dir.string().c_str(), s.render_seconds);
    std::printf("  rgb/ depth/ depth_exact/ rgb.txt depth.txt depth_exact.txt groundtruth.txt camera.yaml "
                "exposure.txt synth.json\n");
  });
}

}  // namespace cnnslam::app
