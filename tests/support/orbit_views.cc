#include "orbit_views.h"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "cnnslam/synth/renderer.h"
#include "cnnslam/synth/scene.h"
#include "cnnslam/synth/sequence_writer.h"

namespace cnnslam::test {

Orbit renderOrbit(int views, double sweep_deg, int width, int height, unsigned seed, int detail) {
  synth::SynthOptions o;
  o.seed = seed;
  o.width = width;
  o.height = height;
  const synth::Scene scene = synth::synthScene(o);
  Orbit orbit{synth::synthCamera(o), {}};
  const Eigen::Vector3d target = scene.boxes().at(static_cast<std::size_t>(scene.centrePieceIndex())).centre;
  double lift_m = 0.4;
  auto pose = [&](double radius, double angle) {
    const Eigen::Vector3d p = target + Eigen::Vector3d(radius * std::cos(angle), radius * std::sin(angle), lift_m);
    const Eigen::Vector3d z = (target - p).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();  // world z is up
    Eigen::Matrix3d R;
    R << x, z.cross(x), z;  // camera y points down
    return geometry::SE3(geometry::SO3::fromMatrix(R), p);
  };
  const double step = sweep_deg / 180.0 * 3.14159265358979323846 / std::max(1, views - 1);
  for (int attempt = 0; attempt < 60; ++attempt) {
    const double radius = 2.0 - 0.1 * (attempt % 15);
    lift_m = 0.3 + 0.2 * (attempt / 15);
    bool clear = true;
    for (int i = 0; i < views && clear; ++i) clear = scene.clearance(pose(radius, i * step).translation()) > 0.2;
    if (!clear) continue;
    for (int i = 0; i < views; ++i) {
      OrbitView v;
      v.T_w_c = pose(radius, i * step);
      synth::RenderOptions ro;
      ro.supersample = 2;
      const synth::RenderOutput r = synth::render(scene, orbit.camera, v.T_w_c, ro);
      v.bgr = r.bgr;
      v.depth_m = r.depth_m;
      if (detail > 1) {
        const synth::RenderOutput d =
            synth::render(scene, orbit.camera.scaled(width * detail, height * detail), v.T_w_c, synth::RenderOptions{});
        cv::cvtColor(d.bgr, v.gray8_detail, cv::COLOR_BGR2GRAY);
      }
      orbit.views.push_back(v);
    }
    return orbit;
  }
  throw std::runtime_error("renderOrbit: no clear circle around the centre piece");
}

}  // namespace cnnslam::test
