#include "cnnslam/synth/trajectory_gen.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <random>

#include "cnnslam/synth/texture.h"
#include "cnnslam/util/error.h"

namespace cnnslam::synth {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kDeg = kPi / 180.0;
// The motion is defined this far beyond both ends (motion blur samples around the first and last frame).
constexpr double kTableMarginS = 1.0;

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", x);
  return buf;
}

struct Rng {
  std::mt19937_64 engine;
  explicit Rng(uint64_t seed) : engine(seed) {}
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(engine() >> 11) * (1.0 / 9007199254740992.0));
  }
  int integer(int lo, int hi) { return lo + static_cast<int>(engine() % static_cast<uint64_t>(hi - lo + 1)); }
  double sign() { return (engine() & 1u) ? 1.0 : -1.0; }
};

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Rotation with optical axis along `forward`, image x horizontal (world z up, camera y down), then rolled.
Eigen::Matrix3d lookDirection(const Eigen::Vector3d& forward, double roll_rad) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return r * Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Eigen::Vector3d directionFromAngles(double yaw, double pitch) {
  return {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
}

double rayDistance(const Scene& scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  Hit hit;
  return scene.intersectGeometry(o, d.normalized(), hit) ? hit.t : 0.0;
}

}  // namespace

std::string toString(MotionKind kind) {
  switch (kind) {
    case MotionKind::Handheld: return "handheld";
    case MotionKind::Orbit: return "orbit";
    case MotionKind::Rotation: return "rotation";
    case MotionKind::Mixed: return "mixed";
  }
  return "unknown";
}

MotionKind parseMotionKind(const std::string& name) {
  std::string s = name;
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (s == "handheld") return MotionKind::Handheld;
  if (s == "orbit") return MotionKind::Orbit;
  if (s == "rotation") return MotionKind::Rotation;
  if (s == "mixed") return MotionKind::Mixed;
  throw Error("synth: unknown motion '" + name + "' (expected handheld, orbit, rotation or mixed)");
}

double sequenceDurationS(int num_frames, double fps) { return num_frames > 1 ? (num_frames - 1) / fps : 0.0; }

Eigen::Vector3d CameraMotion::loopPoint(double theta) const {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const double c = std::cos((k + 1) * theta), s = std::sin((k + 1) * theta);
    p += loop_cos_.col(k) * c + loop_sin_.col(k) * s;
  }
  return centre_ + loop_scale_.cwiseProduct(p);
}

Eigen::Vector3d CameraMotion::loopTangent(double theta) const {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const double c = std::cos((k + 1) * theta), s = std::sin((k + 1) * theta);
    d += (k + 1) * (-loop_cos_.col(k) * s + loop_sin_.col(k) * c);
  }
  return loop_scale_.cwiseProduct(d);
}

double CameraMotion::moveEnvelope(double t) const {
  if (kind_ != MotionKind::Mixed || segments_.empty()) return kind_ == MotionKind::Rotation ? 0.0 : 1.0;
  auto level = [&](size_t k) { return segments_[k].kind == MotionKind::Rotation ? 0.0 : 1.0; };
  size_t k = 0;
  while (k + 1 < segments_.size() && t >= segments_[k].t1) ++k;
  const Segment& s = segments_[k];
  const double blend = std::min(0.8, 0.25 * (s.t1 - s.t0));
  double env = level(k);
  if (k > 0 && t - s.t0 < 0.5 * blend)
    env = level(k - 1) + (level(k) - level(k - 1)) * smoothstep(0.5 + (t - s.t0) / blend);
  else if (k + 1 < segments_.size() && s.t1 - t < 0.5 * blend)
    env = level(k) + (level(k + 1) - level(k)) * smoothstep(0.5 + (t - s.t1) / blend);
  return env;
}

void CameraMotion::buildThetaTable(double speed_mps) {
  table_t0_ = -kTableMarginS;
  const double t_end = duration_s_ + kTableMarginS;
  const auto n = static_cast<size_t>(std::ceil((t_end - table_t0_) / table_dt_)) + 2;
  theta_table_.assign(n, theta0_);
  // Arc-length parametrisation: d theta / dt = v(t) / |dL/d theta| (midpoint rule).
  auto rate = [&](double t, double theta) {
    const double speed = loopTangent(theta).norm();
    return speed > 1e-9 ? speed_mps * moveEnvelope(t) / speed : 0.0;
  };
  // Integrate from t = 0 both ways so theta(0) = theta0 whatever the margin.
  const auto i0 = static_cast<size_t>(std::llround(-table_t0_ / table_dt_));
  theta_table_[i0] = theta0_;
  for (size_t i = i0; i + 1 < n; ++i) {
    const double t = table_t0_ + i * table_dt_;
    const double th = theta_table_[i];
    const double mid = th + 0.5 * table_dt_ * rate(t, th);
    theta_table_[i + 1] = th + table_dt_ * rate(t + 0.5 * table_dt_, mid);
  }
  for (size_t i = i0; i > 0; --i) {
    const double t = table_t0_ + i * table_dt_;
    const double th = theta_table_[i];
    const double mid = th - 0.5 * table_dt_ * rate(t, th);
    theta_table_[i - 1] = th - table_dt_ * rate(t - 0.5 * table_dt_, mid);
  }
}

double CameraMotion::thetaAt(double t) const {
  if (theta_table_.empty()) return theta0_;
  const double x = std::clamp((t - table_t0_) / table_dt_, 0.0, static_cast<double>(theta_table_.size() - 1));
  const auto i = std::min(static_cast<size_t>(x), theta_table_.size() - 2);
  const double f = x - static_cast<double>(i);
  return theta_table_[i] + f * (theta_table_[i + 1] - theta_table_[i]);
}

Eigen::Vector3d CameraMotion::position(double t) const {
  if (kind_ == MotionKind::Rotation) return centre_;  // exactly, every frame
  return loopPoint(thetaAt(t));
}

Eigen::Matrix3d CameraMotion::freeLook(double t) const {
  auto sum = [t](const std::vector<Wave>& waves) {
    double s = 0;
    for (const Wave& w : waves) s += w.amplitude * std::sin(kTwoPi * w.frequency_hz * t + w.phase);
    return s;
  };
  double yaw = yaw0_ + sum(yaw_);
  for (const Segment& s : segments_)
    if (s.kind == MotionKind::Rotation && t > s.t0 && t < s.t1)
      yaw += s.sweep_rad * 0.5 * (1.0 - std::cos(kTwoPi * (t - s.t0) / (s.t1 - s.t0)));
  return lookDirection(directionFromAngles(yaw, pitch0_ + sum(pitch_)), sum(roll_));
}

CameraMotion CameraMotion::create(const Scene& scene, MotionKind kind, double duration_s, uint64_t seed,
                                  const MotionOptions& options) {
  if (!(std::isfinite(duration_s) && duration_s >= 0.0))
    throw Error("synth: motion duration must be a non-negative number of seconds");
  if (!(options.speed_mps >= 0.0 && options.speed_mps <= 5.0))
    throw Error("synth: speed must be in [0, 5] m/s, got " + num(options.speed_mps));
  if (!(options.path_length_m >= 0.0 && std::isfinite(options.path_length_m)))
    throw Error("synth: path length must be >= 0 m, got " + num(options.path_length_m));
  if (!(options.max_angular_speed_dps > 0.0 && options.max_angular_speed_dps <= 360.0))
    throw Error("synth: max angular speed must be in (0, 360] deg/s");
  if (!(options.min_clearance_m >= 0.0 && options.min_clearance_m < 1.0))
    throw Error("synth: min clearance must be in [0, 1) m");

  CameraMotion m;
  m.kind_ = kind;
  m.duration_s_ = duration_s;
  Rng rng(hashMix(seed * 0x9e3779b97f4a7c15ULL + static_cast<uint64_t>(kind) + 17 * scene.seed()));
  const double clear = options.min_clearance_m;
  const double max_rate = options.max_angular_speed_dps * kDeg;
  const double duration_for_speed = std::max(duration_s, 1e-6);

  if (kind == MotionKind::Orbit) {
    // Around the centre piece's top, on the largest circle (then the highest) that keeps its clearance.
    const Eigen::Vector3d room_hi = scene.roomMax();
    std::vector<Eigen::Vector3d> targets;
    if (scene.centrePieceIndex() >= 0) {
      const Box& b = scene.boxes()[static_cast<size_t>(scene.centrePieceIndex())];
      targets.emplace_back(b.centre.x(), b.centre.y(), b.centre.z() + b.half_size.z());
    }
    targets.emplace_back(0.0, 0.0, 0.5);
    m.orbit_bob_ = {0.04, rng.uniform(0.05, 0.12), rng.uniform(0, kTwoPi)};
    const double bob = m.orbit_bob_.amplitude;
    bool found = false;
    for (double r = 1.7; r > 0.55 && !found; r -= 0.1) {
      for (double z = std::min(1.6, room_hi.z() - clear - 0.1); z >= 1.1 && !found; z -= 0.1) {
        for (const Eigen::Vector3d& q : targets) {
          bool ok = true;
          for (int i = 0; i < 360 && ok; ++i) {
            const double phi = kTwoPi * i / 360.0;
            for (double dz : {-bob, bob}) {
              const Eigen::Vector3d p(q.x() + r * std::cos(phi), q.y() + r * std::sin(phi), z + dz);
              ok = ok && scene.insideRoom(p) && scene.clearance(p) >= clear + 0.02;
            }
          }
          if (ok) {
            m.orbit_target_ = q;
            m.orbit_radius_ = r;
            m.orbit_height_ = z;
            found = true;
            break;
          }
        }
      }
    }
    if (!found) throw Error("synth: no circle in this scene keeps the orbit " + num(clear) +
                            " m from every surface");
    const double v = options.path_length_m > 0 ? options.path_length_m / duration_for_speed : options.speed_mps;
    m.orbit_omega_ = rng.sign() * std::min(v / m.orbit_radius_, 0.6 * max_rate);
    m.orbit_phi0_ = rng.uniform(0, kTwoPi);
    // Gaze wobble around the target (stored as yaw_/pitch_/roll_ = x/y/z offsets in metres) and a little roll.
    for (auto* w : {&m.yaw_, &m.pitch_})
      w->push_back({rng.uniform(0.03, 0.08), rng.uniform(0.05, 0.15), rng.uniform(0, kTwoPi)});
    m.roll_.push_back({rng.uniform(0.5, 2.0) * kDeg, rng.uniform(0.05, 0.15), rng.uniform(0, kTwoPi)});
    return m;
  }

  // Loop-based motions: a centre with room around it, chosen among the freest points at camera heights.
  {
    const Eigen::Vector3d lo = scene.roomMin(), hi = scene.roomMax();
    struct Candidate {
      Eigen::Vector3d p;
      double clearance;
    };
    std::vector<Candidate> cands;
    double best = -1;
    for (double z : {1.3, 1.5, 1.7}) {
      if (z > hi.z() - clear - 0.2) continue;
      for (double x = lo.x() + 0.5; x <= hi.x() - 0.5 + 1e-9; x += 0.25)
        for (double y = lo.y() + 0.5; y <= hi.y() - 0.5 + 1e-9; y += 0.25) {
          const Eigen::Vector3d p(x, y, z);
          const double c = scene.clearance(p);
          cands.push_back({p, c});
          best = std::max(best, c);
        }
    }
    if (best < clear + 0.05) throw Error("synth: no point in this scene is " + num(clear) +
                                         " m from every surface");
    std::vector<Eigen::Vector3d> good;
    for (const auto& c : cands)
      if (c.clearance >= 0.85 * best) good.push_back(c.p);
    m.centre_ = good[static_cast<size_t>(rng.integer(0, static_cast<int>(good.size()) - 1))];
  }

  // Gaze: a little downward, along one of the directions that see deepest into the room.
  m.pitch0_ = -rng.uniform(0.1, 0.35);
  {
    std::vector<double> dist(36);
    double best = 0;
    for (int i = 0; i < 36; ++i) {
      dist[i] = rayDistance(scene, m.centre_, directionFromAngles(kTwoPi * i / 36.0, m.pitch0_));
      best = std::max(best, dist[i]);
    }
    std::vector<int> good;
    for (int i = 0; i < 36; ++i)
      if (dist[i] >= 0.8 * best) good.push_back(i);
    m.yaw0_ = kTwoPi * good[static_cast<size_t>(rng.integer(0, static_cast<int>(good.size()) - 1))] / 36.0 +
              rng.uniform(-0.05, 0.05);
  }

  // Angle waves: amplitude budgets by kind, frequencies scaled down so the summed rate stays in budget.
  double yaw_amp = 0.35, pitch_amp = 0.12, roll_amp = 0.04, rate_share = 0.8;
  if (kind == MotionKind::Rotation) yaw_amp = 0.9, pitch_amp = 0.25, roll_amp = 0.05;
  if (kind == MotionKind::Mixed) rate_share = 0.45;  // the rest is for sweeps and fixation blends
  auto waves = [&](std::vector<Wave>& out, double total, int count) {
    std::vector<double> wts(static_cast<size_t>(count));
    double sum = 0;
    for (double& w : wts) sum += (w = rng.uniform(0.3, 1.0));
    for (double w : wts) out.push_back({total * w / sum, rng.uniform(0.03, 0.18), rng.uniform(0, kTwoPi)});
  };
  waves(m.yaw_, yaw_amp, 3);
  waves(m.pitch_, pitch_amp, 2);
  waves(m.roll_, roll_amp, 2);
  double rate = 0;
  for (const auto* ws : {&m.yaw_, &m.pitch_, &m.roll_})
    for (const Wave& w : *ws) rate += std::abs(w.amplitude) * kTwoPi * w.frequency_hz;
  if (rate > rate_share * max_rate)
    for (auto* ws : {&m.yaw_, &m.pitch_, &m.roll_})
      for (Wave& w : *ws) w.frequency_hz *= rate_share * max_rate / rate;

  if (kind == MotionKind::Rotation) return m;

  // The loop: three harmonics per axis, the first dominating horizontally (an irregular closed curve), each
  // axis normalised to a peak of 1, then shrunk until the whole loop keeps its clearance.
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < 3; ++k) {
      // Weak higher harmonics keep |dL/d theta| well away from 0: no cusps, bounded curvature.
      const double decay = k == 0 ? 1.0 : (k == 1 ? 0.15 : 0.06);
      m.loop_cos_(a, k) = rng.uniform(-1, 1) * decay;
      m.loop_sin_(a, k) = rng.uniform(-1, 1) * decay;
    }
  m.loop_cos_(0, 0) = 1.0;
  m.loop_sin_(0, 0) = 0.2 * m.loop_sin_(0, 0);
  m.loop_cos_(1, 0) = 0.2 * m.loop_cos_(1, 0);
  m.loop_sin_(1, 0) = rng.sign();
  m.loop_scale_ = Eigen::Vector3d::Ones();
  {
    const Eigen::Vector3d centre = m.centre_;
    m.centre_.setZero();
    Eigen::Vector3d peak = Eigen::Vector3d::Zero();
    for (int i = 0; i < 720; ++i) peak = peak.cwiseMax(m.loopPoint(kTwoPi * i / 720.0).cwiseAbs());
    m.centre_ = centre;
    m.loop_scale_ = Eigen::Vector3d(1.2 / peak.x(), 1.0 / peak.y(), 0.15 / std::max(peak.z(), 1e-9));
  }
  m.shake_m_ = kind == MotionKind::Handheld ? 0.002 : 0.0;
  for (int iter = 0; iter < 60; ++iter) {
    bool ok = true;
    for (int i = 0; i < 720 && ok; ++i) {
      const Eigen::Vector3d p = m.loopPoint(kTwoPi * i / 720.0);
      ok = scene.insideRoom(p) && scene.clearance(p) >= clear + m.shake_m_ + 0.02;
    }
    if (ok) break;
    m.loop_scale_ *= 0.9;
    if (iter == 59) m.loop_scale_.setZero();  // the centre itself is clear
  }
  m.theta0_ = rng.uniform(0, kTwoPi);

  if (kind == MotionKind::Mixed) {
    // Segments of about 3.5 s cycling through the three behaviours in a seed-dependent order.
    const int n = std::max(1, static_cast<int>(std::lround(duration_s / 3.5)));
    MotionKind order[3] = {MotionKind::Handheld, MotionKind::Rotation, MotionKind::Orbit};
    std::rotate(order, order + rng.integer(0, 2), order + 3);
    const double len = duration_s / n;
    for (int k = 0; k < n; ++k) {
      Segment s;
      s.t0 = k * len;
      s.t1 = (k + 1) * len;
      s.kind = order[k % 3];
      // A pan whose rate peaks at about 40 % of the budget: sweep * pi / len.
      if (s.kind == MotionKind::Rotation) s.sweep_rad = rng.sign() * std::min(0.7, 0.4 * max_rate * len / kPi);
      m.segments_.push_back(s);
    }
    if (n == 1) m.segments_[0].kind = MotionKind::Handheld;
  }

  double moving_time = duration_s;
  if (kind == MotionKind::Mixed) {
    moving_time = 0;
    for (double t = 0; t < duration_s; t += 1e-3) moving_time += 1e-3 * m.moveEnvelope(t);
  }
  const double v = options.path_length_m > 0 ? options.path_length_m / std::max(moving_time, 1e-6)
                                             : options.speed_mps;
  if (m.loop_scale_.squaredNorm() > 0) m.buildThetaTable(v);

  // Fixation targets: where the free gaze points at the segment's middle, so the blend starts small.
  for (Segment& s : m.segments_) {
    if (s.kind != MotionKind::Orbit) continue;
    const double tm = 0.5 * (s.t0 + s.t1);
    const Eigen::Vector3d p = m.position(tm);
    const Eigen::Vector3d f = m.freeLook(tm).col(2);
    const double d = std::clamp(0.8 * rayDistance(scene, p, f), 0.8, 2.0);
    s.fixation = p + d * f;
  }
  return m;
}

geometry::SE3 CameraMotion::poseAt(double t) const {
  Eigen::Vector3d p = centre_;
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  auto wave = [t](const Wave& w) { return w.amplitude * std::sin(kTwoPi * w.frequency_hz * t + w.phase); };
  switch (kind_) {
    case MotionKind::Orbit: {
      const double phi = orbit_phi0_ + orbit_omega_ * t;
      p = orbit_target_ + Eigen::Vector3d(orbit_radius_ * std::cos(phi), orbit_radius_ * std::sin(phi), 0.0);
      p.z() = orbit_height_ + wave(orbit_bob_);
      const Eigen::Vector3d gaze = orbit_target_ + Eigen::Vector3d(wave(yaw_[0]), wave(pitch_[0]), 0.0);
      r = lookDirection(gaze - p, wave(roll_[0]));
      break;
    }
    case MotionKind::Rotation:
      p = centre_;
      r = freeLook(t);
      break;
    case MotionKind::Handheld: {
      p = position(t);
      // Hand shake: a few millimetres and a few tenths of a degree at 1-2 Hz.
      p += shake_m_ * Eigen::Vector3d(std::sin(kTwoPi * 1.3 * t + 0.4), std::sin(kTwoPi * 1.7 * t + 1.9),
                                      std::sin(kTwoPi * 1.1 * t + 3.1));
      r = freeLook(t) * Eigen::AngleAxisd(0.003 * std::sin(kTwoPi * 1.2 * t), Eigen::Vector3d::UnitX())
                            .toRotationMatrix();
      break;
    }
    case MotionKind::Mixed: {
      p = position(t);
      r = freeLook(t);
      for (const Segment& s : segments_) {
        if (s.kind != MotionKind::Orbit || t <= s.t0 || t >= s.t1) continue;
        const double w = std::pow(std::sin(kPi * (t - s.t0) / (s.t1 - s.t0)), 2);
        const Eigen::Quaterniond q_free(r);
        const Eigen::Quaterniond q_fix(lookDirection(s.fixation - p, 0.0));
        r = q_free.slerp(w, q_fix).toRotationMatrix();
      }
      break;
    }
  }
  return geometry::SE3(Eigen::Quaterniond(r), p);
}

data::Trajectory sampleTrajectory(const CameraMotion& motion, int num_frames, double fps, double t0_s) {
  if (num_frames < 1) throw Error("synth: the number of frames must be >= 1, got " + std::to_string(num_frames));
  if (!(fps > 0.0 && std::isfinite(fps))) throw Error("synth: fps must be positive");
  data::Trajectory out;
  out.reserve(static_cast<size_t>(num_frames));
  for (int i = 0; i < num_frames; ++i) out.push_back({t0_s + i / fps, motion.poseAt(i / fps)});
  return out;
}

data::Trajectory generateTrajectory(const Scene& scene, MotionKind kind, int num_frames, double fps, uint64_t seed,
                                    const MotionOptions& options, double t0_s) {
  if (num_frames < 1) throw Error("synth: the number of frames must be >= 1, got " + std::to_string(num_frames));
  if (!(fps > 0.0 && std::isfinite(fps))) throw Error("synth: fps must be positive");
  const CameraMotion motion = CameraMotion::create(scene, kind, sequenceDurationS(num_frames, fps), seed, options);
  return sampleTrajectory(motion, num_frames, fps, t0_s);
}

}  // namespace cnnslam::synth
