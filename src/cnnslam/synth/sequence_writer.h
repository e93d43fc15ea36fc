#pragma once
// Renders a whole synthetic sequence and writes it in the TUM RGB-D layout:
//   rgb/<t>.png          colour, 8-bit BGR (after blur, exposure and noise)
//   depth/<t>.png        uint16, metres * 5000, 0 = invalid, clamped at 65535
//   depth_exact/<t>.tiff CV_32FC1 metres, the renderer's exact z-depth
//   rgb.txt, depth.txt   "timestamp filename" lists with TUM's three-line header
//   groundtruth.txt      TUM trajectory (camera-to-world)
//   camera.yaml          intrinsics (camera::saveCameraYaml)
//   exposure.txt         "timestamp gain offset" per frame (rgb = gain * rendered + offset, before noise)
//   synth.json           every option, the seed and a scene summary
// <t> is the timestamp "%.6f", t = t0 + i / fps.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/data/frame.h"
#include "cnnslam/synth/scene.h"
#include "cnnslam/synth/trajectory_gen.h"

namespace cnnslam::synth {

struct SynthOptions {
  uint64_t seed = 1;
  int num_frames = 300;
  double fps = 30.0;
  double t0_s = 1000.0;
  int width = 640;
  int height = 480;
  double fx = 0.0;  // 0: 525 * width / 640
  double fy = 0.0;  // 0: same as fx
  double cx = -1.0;  // < 0: image centre, (width - 1) / 2
  double cy = -1.0;  // < 0: (height - 1) / 2
  MotionKind motion = MotionKind::Handheld;
  MotionOptions motion_options;
  double textured_fraction = 1.0;
  int supersample = 2;
  double noise_sigma = 0.0;      // Gaussian image noise, grey levels (0 = off)
  int motion_blur = 0;           // sub-frame renders averaged across the shutter (0 or 1 = off)
  double shutter_fraction = 0.5; // exposure time as a fraction of the frame interval (motion blur only)
  double exposure_change = 0.0;  // amplitude of the smooth per-frame gain variation (0 = off, < 0.9); offset
                                 // varies by up to exposure_change * 40 grey levels
};

// Throws cnnslam::Error for out-of-range options.
void validate(const SynthOptions& options);
// The camera the options describe.
camera::PinholeCamera synthCamera(const SynthOptions& options);
// The scene the options describe (Scene::generate with the seed and textured fraction).
Scene synthScene(const SynthOptions& options);
// The motion the options describe, for num_frames at fps.
CameraMotion synthMotion(const Scene& scene, const SynthOptions& options);

struct Exposure {
  double gain = 1.0, offset = 0.0;
};
// The photometric change applied to frame i (identity when exposure_change is 0).
Exposure exposureAt(const SynthOptions& options, int frame_index);

struct FrameImages {
  cv::Mat bgr;      // CV_8UC3, what rgb/<t>.png holds
  cv::Mat depth_m;  // CV_32FC1 exact depth
};
// Frame i exactly as writeSequence writes it (blur, exposure, noise applied).
FrameImages renderFrame(const Scene& scene, const CameraMotion& motion, const SynthOptions& options,
                        int frame_index);

// The whole sequence in memory as dataset frames (image, exact depth, ground-truth pose, t0 + i / fps), for
// tests and benchmarks that need no files.
std::vector<data::Frame> renderFrames(const SynthOptions& options);

struct SequenceSummary {
  std::filesystem::path out_dir;
  int num_frames = 0;
  double duration_s = 0;
  double path_length_m = 0;  // of the ground truth, frame to frame
  double render_seconds = 0; // wall time of the whole write
};

// Creates out_dir if needed (its parent must exist: else cnnslam::Error naming out_dir); overwrites files of the
// same names. `progress(done, total)` is called after each frame when given.
SequenceSummary writeSequence(const std::filesystem::path& out_dir, const SynthOptions& options,
                              const std::function<void(int, int)>& progress = {});

}  // namespace cnnslam::synth
