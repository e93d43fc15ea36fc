#pragma once
// Smooth camera motions inside a synth::Scene, as continuous functions of time (so motion blur can sample
// between frames) and as sampled TUM-style trajectories. Camera convention: x right, y down, z forward;
// poses are T_w_c (camera-to-world). Every motion keeps the camera at least `min_clearance_m` from every
// surface and looks into the room.
#include <cstdint>
#include <string>
#include <vector>

#include "cnnslam/data/trajectory.h"
#include "cnnslam/geometry/se3.h"
#include "cnnslam/synth/scene.h"

namespace cnnslam::synth {

enum class MotionKind {
  Handheld,  // translation along a smooth loop with small rotations (and a few mm of hand shake)
  Orbit,     // a circle around the centre piece, looking at it
  Rotation,  // fixed position, pan / tilt / a little roll only (the paper's pure-rotation case, Sec. 4.2)
  Mixed,     // segments of hand-held motion, pure rotation and fixation (orbit-like), joined smoothly
};

std::string toString(MotionKind kind);
// "handheld", "orbit", "rotation", "mixed" (case-insensitive); throws cnnslam::Error otherwise.
MotionKind parseMotionKind(const std::string& name);

struct MotionOptions {
  double speed_mps = 0.25;      // mean translation speed while moving
  double path_length_m = 0.0;   // > 0: overrides speed_mps so the whole sequence covers this path length
  double max_angular_speed_dps = 25.0;  // the designed bound on the rotation rate
  double min_clearance_m = 0.4;         // distance kept from every surface
};

class CameraMotion {
 public:
  // A motion of the given kind lasting `duration_s` (it is defined, smoothly, a little beyond both ends).
  // Deterministic in (scene, kind, duration, seed, options). Throws cnnslam::Error for bad options.
  static CameraMotion create(const Scene& scene, MotionKind kind, double duration_s, uint64_t seed,
                             const MotionOptions& options = {});

  // Camera-to-world pose at `time_s` seconds from the start.
  geometry::SE3 poseAt(double time_s) const;
  MotionKind kind() const { return kind_; }
  double durationS() const { return duration_s_; }

 private:
  struct Wave {
    double amplitude = 0, frequency_hz = 0, phase = 0;
  };
  struct Segment {
    double t0 = 0, t1 = 0;
    MotionKind kind = MotionKind::Handheld;
    Eigen::Vector3d fixation = Eigen::Vector3d::Zero();  // look-at point of a fixation segment
    double sweep_rad = 0;                                // extra pan of a rotation segment
  };

  Eigen::Vector3d loopPoint(double theta) const;
  Eigen::Vector3d loopTangent(double theta) const;
  double thetaAt(double t) const;
  double moveEnvelope(double t) const;
  Eigen::Vector3d position(double t) const;
  Eigen::Matrix3d freeLook(double t) const;
  void buildThetaTable(double speed_mps);

  MotionKind kind_ = MotionKind::Handheld;
  double duration_s_ = 0;
  // Loop-based motions.
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d loop_scale_ = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, 3> loop_cos_ = Eigen::Matrix3d::Zero(), loop_sin_ = Eigen::Matrix3d::Zero();  // axis x k
  double theta0_ = 0;
  double table_t0_ = 0, table_dt_ = 1e-3;
  std::vector<double> theta_table_;
  double shake_m_ = 0;
  std::vector<Wave> yaw_, pitch_, roll_;
  double yaw0_ = 0, pitch0_ = 0;
  std::vector<Segment> segments_;
  // Orbit.
  Eigen::Vector3d orbit_target_ = Eigen::Vector3d::Zero();
  double orbit_radius_ = 0, orbit_height_ = 0, orbit_phi0_ = 0, orbit_omega_ = 0;
  Wave orbit_bob_;
};

// Samples a motion at t0_s + i / fps, i = 0..num_frames-1 (motion time i / fps).
data::Trajectory sampleTrajectory(const CameraMotion& motion, int num_frames, double fps, double t0_s = 1000.0);

// CameraMotion::create for a sequence of num_frames at fps, then sampled; timestamps t0_s + i / fps.
data::Trajectory generateTrajectory(const Scene& scene, MotionKind kind, int num_frames, double fps, uint64_t seed,
                                    const MotionOptions& options = {}, double t0_s = 1000.0);

// Duration of a sequence: (num_frames - 1) / fps.
double sequenceDurationS(int num_frames, double fps);

}  // namespace cnnslam::synth
