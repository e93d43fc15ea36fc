#include "cnnslam/synth/sequence_writer.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/synth/renderer.h"
#include "cnnslam/synth/texture.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::synth {
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDepthScale = 5000.0;  // TUM RGB-D: depth PNG units per metre

std::string stamp(double t) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f", t);
  return buf;
}

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", x);
  return buf;
}

void requireRange(double value, double lo, double hi, const std::string& what) {
  if (!(value >= lo && value <= hi))
    throw Error("synth: " + what + " must be in [" + num(lo) + ", " + num(hi) + "], got " + num(value));
}

// Gaussian noise from a counter-based hash (Box-Muller), so it is identical however rows are scheduled.
void addNoise(cv::Mat& bgr_f, double sigma, uint64_t seed) {
  tbb::parallel_for(tbb::blocked_range<int>(0, bgr_f.rows, 8), [&](const tbb::blocked_range<int>& rows) {
    for (int v = rows.begin(); v != rows.end(); ++v) {
      auto* row = bgr_f.ptr<float>(v);
      const int n = bgr_f.cols * 3;
      for (int i = 0; i < n; ++i) {
        const uint64_t h = hashCombine(seed, v, i);
        const double u1 = (static_cast<double>(h >> 11) + 1.0) * (1.0 / 9007199254740993.0);  // (0, 1]
        const double u2 = hashUnit(hashMix(h));
        row[i] += static_cast<float>(sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2));
      }
    }
  });
}

cv::Mat depthToPng(const cv::Mat& depth_m) {
  cv::Mat out(depth_m.size(), CV_16UC1);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* d = depth_m.ptr<float>(v);
    uint16_t* o = out.ptr<uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const double x = d[u] > 0.0f ? std::round(d[u] * kDepthScale) : 0.0;
      o[u] = static_cast<uint16_t>(std::min(x, 65535.0));
    }
  }
  return out;
}

nlohmann::json describe(const SynthOptions& o, const Scene& scene, const camera::PinholeCamera& cam,
                        double path_length_m) {
  nlohmann::json j;
  j["generator"] = "cnnslam synth";
  j["format_version"] = 1;
  j["seed"] = o.seed;
  j["num_frames"] = o.num_frames;
  j["fps"] = o.fps;
  j["t0_s"] = o.t0_s;
  j["width"] = cam.width();
  j["height"] = cam.height();
  j["fx"] = cam.fx();
  j["fy"] = cam.fy();
  j["cx"] = cam.cx();
  j["cy"] = cam.cy();
  j["motion"] = toString(o.motion);
  j["speed_mps"] = o.motion_options.speed_mps;
  j["path_length_m"] = o.motion_options.path_length_m;
  j["max_angular_speed_dps"] = o.motion_options.max_angular_speed_dps;
  j["min_clearance_m"] = o.motion_options.min_clearance_m;
  j["textured_fraction"] = o.textured_fraction;
  j["supersample"] = o.supersample;
  j["noise_sigma"] = o.noise_sigma;
  j["motion_blur"] = o.motion_blur;
  j["shutter_fraction"] = o.shutter_fraction;
  j["exposure_change"] = o.exposure_change;
  j["depth_scale"] = kDepthScale;
  j["ground_truth_path_length_m"] = path_length_m;
  nlohmann::json s;
  const Eigen::Vector3d lo = scene.roomMin(), hi = scene.roomMax();
  s["world_frame"] = "z up, floor at z = 0";
  s["room_min"] = {lo.x(), lo.y(), lo.z()};
  s["room_max"] = {hi.x(), hi.y(), hi.z()};
  s["boxes"] = nlohmann::json::array();
  for (const Box& b : scene.boxes())
    s["boxes"].push_back({{"centre", {b.centre.x(), b.centre.y(), b.centre.z()}},
                          {"half_size", {b.half_size.x(), b.half_size.y(), b.half_size.z()}},
                          {"yaw_rad", b.yaw_rad},
                          {"textured", b.material.textured}});
  s["surfaces"] = nlohmann::json::array();
  for (int id = 0; id < scene.numSurfaces(); ++id)
    s["surfaces"].push_back({{"id", id}, {"name", scene.surfaceName(id)}, {"textured", scene.material(id).textured}});
  j["scene"] = s;
  return j;
}

}  // namespace

void validate(const SynthOptions& o) {
  requireRange(o.num_frames, 1, 1000000, "the number of frames");
  requireRange(o.fps, 0.1, 1000.0, "fps");
  if (!std::isfinite(o.t0_s) || o.t0_s < 0) throw Error("synth: t0 must be a non-negative number of seconds");
  requireRange(o.width, 16, 8192, "width");
  requireRange(o.height, 16, 8192, "height");
  requireRange(o.fx, 0.0, 1e5, "fx");
  requireRange(o.fy, 0.0, 1e5, "fy");
  requireRange(o.textured_fraction, 0.0, 1.0, "the textured fraction");
  requireRange(o.supersample, 1, 8, "supersample");
  requireRange(o.noise_sigma, 0.0, 100.0, "the noise sigma");
  requireRange(o.motion_blur, 0, 64, "motion blur (sub-frames)");
  requireRange(o.shutter_fraction, 0.0, 1.0, "the shutter fraction");
  if (!(o.exposure_change >= 0.0 && o.exposure_change < 0.9))
    throw Error("synth: the exposure change must be in [0, 0.9), got " + num(o.exposure_change));
}

camera::PinholeCamera synthCamera(const SynthOptions& o) {
  const double fx = o.fx > 0 ? o.fx : 525.0 * o.width / 640.0;
  const double fy = o.fy > 0 ? o.fy : fx;
  const double cx = o.cx >= 0 ? o.cx : 0.5 * (o.width - 1);
  const double cy = o.cy >= 0 ? o.cy : 0.5 * (o.height - 1);
  return camera::PinholeCamera(o.width, o.height, fx, fy, cx, cy);
}

Scene synthScene(const SynthOptions& o) {
  SceneOptions so;
  so.textured_fraction = o.textured_fraction;
  return Scene::generate(o.seed, so);
}

CameraMotion synthMotion(const Scene& scene, const SynthOptions& o) {
  return CameraMotion::create(scene, o.motion, sequenceDurationS(o.num_frames, o.fps), o.seed, o.motion_options);
}

Exposure exposureAt(const SynthOptions& o, int i) {
  if (o.exposure_change <= 0) return {};
  const double t = i / o.fps;
  const uint64_t h = hashMix(o.seed ^ 0xe7905e7eULL);
  const double p1 = 2 * kPi * hashUnit(h), p2 = 2 * kPi * hashUnit(hashMix(h + 1)),
               p3 = 2 * kPi * hashUnit(hashMix(h + 2));
  // Slow auto-exposure drift plus a faster component; gain stays within 1 +- amplitude.
  Exposure e;
  e.gain = 1.0 + o.exposure_change * (0.6 * std::sin(2 * kPi * 0.11 * t + p1) + 0.4 * std::sin(2 * kPi * 0.37 * t + p2));
  e.offset = o.exposure_change * 40.0 * std::sin(2 * kPi * 0.07 * t + p3);
  return e;
}

std::vector<data::Frame> renderFrames(const SynthOptions& o) {
  validate(o);
  const Scene scene = synthScene(o);
  const CameraMotion motion = synthMotion(scene, o);
  std::vector<data::Frame> frames;
  frames.reserve(static_cast<size_t>(o.num_frames));
  for (int i = 0; i < o.num_frames; ++i) {
    FrameImages img = renderFrame(scene, motion, o, i);
    data::Frame f;
    f.index = i;
    f.timestamp_s = o.t0_s + i / o.fps;
    f.image_bgr = std::move(img.bgr);
    f.depth_m = std::move(img.depth_m);
    f.T_w_c_gt = motion.poseAt(i / o.fps);
    frames.push_back(std::move(f));
  }
  return frames;
}

FrameImages renderFrame(const Scene& scene, const CameraMotion& motion, const SynthOptions& o, int i) {
  const camera::PinholeCamera cam = synthCamera(o);
  const double t = i / o.fps;
  FrameImages out;
  cv::Mat colour;
  if (o.motion_blur <= 1) {
    RenderOptions ro;
    ro.supersample = o.supersample;
    ro.float_colour = true;
    RenderOutput r = render(scene, cam, motion.poseAt(t), ro);
    colour = r.bgr_f;
    out.depth_m = r.depth_m;
  } else {
    // The shutter is open over [t - e/2, t + e/2]; the ground truth (and depth) is the pose at its middle.
    const double exposure_s = o.shutter_fraction / o.fps;
    colour = cv::Mat::zeros(cam.height(), cam.width(), CV_32FC3);
    for (int k = 0; k < o.motion_blur; ++k) {
      const double tk = t + ((k + 0.5) / o.motion_blur - 0.5) * exposure_s;
      colour += renderColourF(scene, cam, motion.poseAt(tk), o.supersample);
    }
    colour *= 1.0 / o.motion_blur;
    out.depth_m = renderDepth(scene, cam, motion.poseAt(t));
  }
  const Exposure e = exposureAt(o, i);
  if (e.gain != 1.0 || e.offset != 0.0) colour.convertTo(colour, CV_32FC3, e.gain, e.offset);
  if (o.noise_sigma > 0) addNoise(colour, o.noise_sigma, hashCombine(o.seed ^ 0x401deULL, i));
  colour.convertTo(out.bgr, CV_8UC3);  // rounds and saturates
  return out;
}

SequenceSummary writeSequence(const fs::path& out_dir_in, const SynthOptions& o,
                              const std::function<void(int, int)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  validate(o);
  fs::path out_dir = out_dir_in.lexically_normal();
  if (out_dir.has_parent_path() && out_dir.filename().empty()) out_dir = out_dir.parent_path();  // "a/b/"
  if (out_dir.empty()) throw Error("synth: no output folder given");
  std::error_code ec;
  if (fs::exists(out_dir, ec)) {
    if (!fs::is_directory(out_dir, ec)) throw Error(out_dir, "exists and is not a folder");
  } else {
    const fs::path parent = out_dir.has_parent_path() ? out_dir.parent_path() : fs::path(".");
    if (!fs::is_directory(parent, ec))
      throw Error(out_dir, "cannot create the output folder: its parent " + parent.string() + " does not exist");
    if (!fs::create_directory(out_dir, ec) && !fs::is_directory(out_dir))
      throw Error(out_dir, "cannot create the output folder: " + ec.message());
  }
  for (const char* sub : {"rgb", "depth", "depth_exact"}) {
    fs::create_directories(out_dir / sub, ec);
    if (!fs::is_directory(out_dir / sub)) throw Error(out_dir / sub, "cannot create folder: " + ec.message());
  }

  const Scene scene = synthScene(o);
  const camera::PinholeCamera cam = synthCamera(o);
  const CameraMotion motion = synthMotion(scene, o);
  const data::Trajectory gt = sampleTrajectory(motion, o.num_frames, o.fps, o.t0_s);

  std::atomic<int> done{0};
  std::mutex progress_mutex;
  // Frames in parallel (each also renders its rows in parallel; TBB shares the cores between both levels).
  tbb::parallel_for(tbb::blocked_range<int>(0, o.num_frames, 1), [&](const tbb::blocked_range<int>& range) {
    for (int i = range.begin(); i != range.end(); ++i) {
      const FrameImages f = renderFrame(scene, motion, o, i);
      const std::string name = stamp(gt[static_cast<size_t>(i)].timestamp_s);
      util::writeImageAtomic(out_dir / "rgb" / (name + ".png"), f.bgr);
      util::writeImageAtomic(out_dir / "depth" / (name + ".png"), depthToPng(f.depth_m));
      util::writeImageAtomic(out_dir / "depth_exact" / (name + ".tiff"), f.depth_m);
      const int n = ++done;
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(n, o.num_frames);
      }
    }
  });

  std::string rgb_list = "# color images\n# generated by cnnslam synth (seed " + std::to_string(o.seed) +
                         ")\n# timestamp filename\n";
  std::string depth_list = "# depth maps\n# generated by cnnslam synth, uint16 metres * 5000\n# timestamp filename\n";
  std::string exact_list = "# exact depth maps\n# generated by cnnslam synth, float32 metres\n# timestamp filename\n";
  std::string exposure_list = "# per-frame exposure: rgb = gain * rendered + offset (before noise)\n"
                              "# timestamp gain offset\n";
  for (int i = 0; i < o.num_frames; ++i) {
    const std::string name = stamp(gt[static_cast<size_t>(i)].timestamp_s);
    rgb_list += name + " rgb/" + name + ".png\n";
    depth_list += name + " depth/" + name + ".png\n";
    exact_list += name + " depth_exact/" + name + ".tiff\n";
    const Exposure e = exposureAt(o, i);
    char buf[96];
    std::snprintf(buf, sizeof(buf), " %.6f %.4f\n", e.gain, e.offset);
    exposure_list += name + buf;
  }
  const double path = data::pathLength(gt);
  util::writeTextAtomic(out_dir / "rgb.txt", rgb_list);
  util::writeTextAtomic(out_dir / "depth.txt", depth_list);
  util::writeTextAtomic(out_dir / "depth_exact.txt", exact_list);
  util::writeTextAtomic(out_dir / "exposure.txt", exposure_list);
  io::writeTrajectoryTum(out_dir / "groundtruth.txt", gt,
                         "ground truth of cnnslam synth, seed " + std::to_string(o.seed) + ", motion " +
                             toString(o.motion));
  camera::saveCameraYaml(out_dir / "camera.yaml", cam);
  util::writeTextAtomic(out_dir / "synth.json", describe(o, scene, cam, path).dump(2) + "\n");

  SequenceSummary summary;
  summary.out_dir = out_dir;
  summary.num_frames = o.num_frames;
  summary.duration_s = sequenceDurationS(o.num_frames, o.fps);
  summary.path_length_m = path;
  summary.render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace cnnslam::synth
