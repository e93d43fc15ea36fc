// `cnnslam view`: a finished run in the browser (`--serve PORT RUN_DIR`), or a headless picture of a model
// file (`--ply map.ply --out shot.png`).
#include <chrono>
#include <cstdio>
#include <thread>

#include "cnnslam/map/model_ply.h"
#include "cnnslam/map/render_points.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/stop_signals.h"
#include "cnnslam/viewer/viewer_state.h"
#include "cnnslam/viewer/web_server.h"
#include "commands.h"

namespace cnnslam::app {
void registerView(CLI::App& root) {
  auto* cmd = root.add_subcommand("view", "Show a finished run in the browser (--serve PORT RUN_DIR), or render a "
                                          "model (map.ply, map_semantic.ply) to a PNG, headless (--ply, --out)");
  struct Args {
    std::string ply, out, run_dir, address = "127.0.0.1";
    int port = -1;
    map::ViewSettings view;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("run_dir", args->run_dir, "A folder `cnnslam run` wrote (with --serve)");
  cmd->add_option("--serve", args->port, "Serve the run's viewer on this port until Ctrl-C (0: any free port)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--serve-address", args->address, "Address to bind (default: this machine only)")->capture_default_str();
  cmd->add_option("--ply", args->ply, "Model file written by `cnnslam run`");
  cmd->add_option("--out", args->out, "PNG to write");
  cmd->add_option("--azimuth", args->view.azimuth_deg, "Degrees around the vertical")->capture_default_str();
  cmd->add_option("--elevation", args->view.elevation_deg, "Degrees above the horizontal")->capture_default_str();
  cmd->add_option("--distance", args->view.distance_factor, "Distance in model radii")->capture_default_str();
  cmd->add_option("--width", args->view.width, "Picture width")->check(CLI::Range(16, 8192))->capture_default_str();
  cmd->add_option("--height", args->view.height, "Picture height")->check(CLI::Range(16, 8192))->capture_default_str();
  cmd->add_option("--point-size", args->view.point_px, "Splat size (pixels)")->check(CLI::Range(1, 16))->capture_default_str();
  cmd->callback([args] {
    if (args->port >= 0) {
      if (args->run_dir.empty()) throw Error("view --serve: name the run's folder (cnnslam view --serve PORT RUN_DIR)");
      const auto state = viewer::ViewerState::fromRunFolder(args->run_dir);
      viewer::WebServer server(*state, args->address, args->port);
      std::printf("cnnslam view: %s at %s (Ctrl-C stops)\n", args->run_dir.c_str(), server.url().c_str());
      std::fflush(stdout);
      const util::StopSignals stop("cnnslam view: stopping");  // Ctrl-C, SIGTERM or SIGHUP
      while (!util::StopSignals::requested()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      return;
    }
    if (args->ply.empty() || args->out.empty())
      throw Error("view: either --serve PORT RUN_DIR (the browser) or --ply FILE --out PNG (a picture)");
    util::requireOutputFile(args->out);
    const auto points = map::readModelPly(args->ply);
    util::writeImageAtomic(args->out, map::renderPoints(points, args->view));
    std::printf("cnnslam view: %zu points -> %s\n", points.size(), args->out.c_str());
  });
}

}  // namespace cnnslam::app
