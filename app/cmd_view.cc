// `cnnslam view --ply map.ply --out shot.png`: a headless picture of a model file (no viewer needed).
#include <cstdio>

#include "cnnslam/map/model_ply.h"
#include "cnnslam/map/render_points.h"
#include "cnnslam/util/atomic_file.h"
#include "commands.h"

namespace cnnslam::app {

void registerView(CLI::App& root) {
  auto* cmd = root.add_subcommand("view", "Render a model (map.ply, map_semantic.ply) to a PNG, headless");
  struct Args {
    std::string ply, out;
    map::ViewSettings view;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--ply", args->ply, "Model file written by `cnnslam run`")->required();
  cmd->add_option("--out", args->out, "PNG to write")->required();
  cmd->add_option("--azimuth", args->view.azimuth_deg, "Degrees around the vertical")->capture_default_str();
  cmd->add_option("--elevation", args->view.elevation_deg, "Degrees above the horizontal")->capture_default_str();
  cmd->add_option("--distance", args->view.distance_factor, "Distance in model radii")->capture_default_str();
  cmd->add_option("--width", args->view.width, "Picture width")->check(CLI::Range(16, 8192))->capture_default_str();
  cmd->add_option("--height", args->view.height, "Picture height")->check(CLI::Range(16, 8192))->capture_default_str();
  cmd->add_option("--point-size", args->view.point_px, "Splat size (pixels)")->check(CLI::Range(1, 16))->capture_default_str();
  cmd->callback([args] {
    const auto points = map::readModelPly(args->ply);
    util::writeImageAtomic(args->out, map::renderPoints(points, args->view));
    std::printf("cnnslam view: %zu points -> %s\n", points.size(), args->out.c_str());
  });
}

}  // namespace cnnslam::app
