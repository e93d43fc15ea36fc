// `cnnslam demo`: the embedded default. Renders a short synthetic sequence with exact ground truth into a
// temporary folder, runs the monocular pipeline on it, and prints what it did and where it wrote.
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "cnnslam/cnn/model_card.h"
#include "cnnslam/synth/sequence_writer.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "commands.h"
#include "run_pipeline.h"

namespace cnnslam::app {
namespace fs = std::filesystem;

void registerDemo(CLI::App& root) {
  auto* cmd = root.add_subcommand("demo", "Render a synthetic sequence and run cnnslam on it (no data needed)");
  struct Args {
    std::string out;
    int frames = 150;
    uint64_t seed = 1;
    std::string motion = "handheld";
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--out", args->out, "Folder for the sequence and the results (default: a new temporary folder)");
  cmd->add_option("--frames", args->frames, "Frames to render (30 per second)")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Scene and trajectory seed")->capture_default_str();
  cmd->add_option("--motion", args->motion, "handheld, orbit, rotation or mixed")->capture_default_str();
  cmd->callback([args] {
    const fs::path root_dir = args->out.empty() ? util::createTemporaryFolder("cnnslam_demo_") : fs::path(args->out);
    std::error_code ec;
    if (!fs::is_directory(fs::absolute(root_dir).parent_path(), ec))
      throw Error(root_dir, "parent folder does not exist");
    fs::create_directories(root_dir, ec);
    if (!fs::is_directory(root_dir, ec)) throw Error(root_dir, "cannot create the demo folder");

    synth::SynthOptions synth;
    synth.seed = args->seed;
    synth.num_frames = args->frames;
    // The processing resolution: rendering larger only to shrink it again would slow the demo down.
    synth.width = 320;
    synth.height = 240;
    synth.motion = synth::parseMotionKind(args->motion);
    const fs::path sequence = root_dir / "sequence";
    std::printf("cnnslam demo: rendering %d frames (%s motion, seed %llu) into %s\n", synth.num_frames,
                args->motion.c_str(), static_cast<unsigned long long>(synth.seed), sequence.string().c_str());
    std::fflush(stdout);
    const synth::SequenceSummary summary = synth::writeSequence(sequence, synth);
    std::printf("  rendered %.1f s of camera motion, %.2f m of path, in %.1f s\n", summary.duration_s,
                summary.path_length_m, summary.render_seconds);

    // The monocular pipeline: with the depth network when its weights are found, else with the simulated
    // network (the rendered depth, degraded as a real network errs), so the demo needs no data at all.
    RunArgs run;
    run.input.dataset = sequence.string();
    run.out = (root_dir / "run").string();
    run.config.depth_source = "simulated";
    try {
      cnn::loadModelCard(cnn::resolveModelCardPath(run.config.model));
      run.config.depth_source = "cnn";
    } catch (const Error&) {
    }
    run.anchor_to_gt = true;  // so the ATE without alignment is meaningful too
    run.overwrite = true;     // the demo's own folder: a second demo replaces the first
    run.no_progress = !::isatty(STDERR_FILENO);
    std::printf("cnnslam demo: monocular SLAM on it with %s\n",
                run.config.depth_source == "cnn" ? ("the depth network (" + run.config.model + ")").c_str()
                                          : "the simulated depth network (no network weights found)");
    std::fflush(stdout);
    const RunOutcome outcome = runPipeline(run);
    std::printf("cnnslam demo: done.\n  sequence (TUM RGB-D layout): %s\n  results: %s/{trajectory.txt, keyframes.txt, "
                "keyframes/, map.ply, run.json, eval.json, trajectory.svg}\n  picture of the model: cnnslam view "
                "--ply %s/map.ply --out model.png\n",
                sequence.string().c_str(), run.out.c_str(), run.out.c_str());
    if (outcome.has_ate)
      std::printf("  ATE %.4f m (SE(3) aligned), %.4f m (Sim(3)) over %d frames, %d key-frames, %d lost\n",
                  outcome.ate_se3_rmse_m, outcome.ate_sim3_rmse_m, outcome.frames, outcome.keyframes,
                  outcome.lost_frames);
  });
}

}  // namespace cnnslam::app
