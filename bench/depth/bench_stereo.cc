// bench_stereo: how much the frame-wise stereo refinement (paper Sec. 3.4, eq. 10-11) improves a key-frame's
// CNN depth on real images, with the ground-truth poses of 7-Scenes redkitchen, so the matching and its
// uncertainty are measured apart from tracking errors.
//   bench_stereo [--keyframes N] [--frames N] [--stride N] [--model CARD] [--pose-noise-mm X]
// For each key-frame (evenly spread over the sequence) the prior is PyDNet's depth brought to the Kinect's
// scale by its median ratio (the best case of a relative network), with a 20% relative sigma; the next
// --frames frames are matched against it and fused one by one. The table gives, per key-frame, the share of
// valid Kinect pixels within 10% for the prior and after fusion, and the quality of the stereo estimates
// themselves (within 10%, and the share of those the prior already had right).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>
#include <algorithm>
#include <random>
#include <string>

#include <opencv2/imgproc.hpp>

#include "cnnslam/camera/undistorter.h"
#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/depth/depth_warp.h"
#include "cnnslam/depth/epipolar_stereo.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/image/pyramid.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/util/error.h"

namespace fs = std::filesystem;
using namespace cnnslam;

namespace {
fs::path sharedDir() {
  if (const char* env = std::getenv("CNNSLAM_SHARED_DIR")) return env;
  return CNNSLAM_SHARED_DEFAULT;
}
cv::Mat toGrayFloat(const cv::Mat& bgr, const camera::Undistorter& u) {
  cv::Mat g, p, f;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  u.apply(g, p);
  p.convertTo(f, CV_32F);
  return f;
}
}  // namespace

int main(int argc, char** argv) try {
  int keyframes = 6, frames = 20, stride = 1;
  double pose_noise_mm = 0;
  std::string card = std::string(CNNSLAM_MODELS_DIR) + "/pydnet-matterport.yaml";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--keyframes")) keyframes = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--frames")) frames = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--stride")) stride = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--model")) card = argv[i + 1];
    else if (!std::strcmp(argv[i], "--pose-noise-mm")) pose_noise_mm = std::atof(argv[i + 1]);
  }
  const fs::path seq = sharedDir() / "data/7scenes-redkitchen-a";
  if (!fs::exists(seq)) {
    std::printf("bench_stereo: %s not found (set CNNSLAM_SHARED_DIR); nothing measured\n", seq.c_str());
    return 0;
  }
  auto dataset = io::openDataset(seq.string(), {});
  const auto to_proc = camera::Undistorter::toResolution(dataset->camera(), 320, 240);
  const camera::PinholeCamera& cam = to_proc.output();
  cnn::OnnxDepthPredictor net(cnn::loadModelCard(card), {});
  depth::StereoSettings st;
  st.stride = stride;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, pose_noise_mm * 1e-3);

  std::printf("stereo refinement with ground-truth poses%s, 7-Scenes redkitchen, 320x240, %d frames per key-frame\n",
              pose_noise_mm > 0 ? " (+ noise)" : "", frames);
  std::printf("kf frame | prior within 10%% | fused within 10%% | stereo est/frame | est within 10%% | prior right there\n");
  double sum_prior = 0, sum_fused = 0;
  const int n = static_cast<int>(dataset->size());
  for (int k = 0; k < keyframes; ++k) {
    const int kf_index = (n - frames - 1) * (2 * k + 1) / (2 * keyframes);
    const data::Frame kf = dataset->frame(static_cast<size_t>(kf_index));
    cv::Mat gt, bgr;
    to_proc.apply(kf.depth_m, gt, cv::INTER_NEAREST);
    to_proc.apply(kf.image_bgr, bgr);
    cv::Mat depth = net.predict(bgr, cam).depth_m;
    depth *= depth::medianDepthRatio(gt, depth);
    cv::Mat var = depth.mul(depth) * 0.04;
    const cv::Mat prior = depth.clone();
    const cv::Mat kf_gray = toGrayFloat(kf.image_bgr, to_proc);
    std::vector<float> ratios;
    long est = 0, est_right = 0, est_prior_right = 0, est_with_gt = 0, est_in2s = 0;
    cv::Mat sd, sv;
    for (int f = 1; f <= frames; ++f) {
      const data::Frame cur = dataset->frame(static_cast<size_t>(kf_index + f));
      geometry::SE3 T_cur_kf = cur.T_w_c_gt->inverse() * *kf.T_w_c_gt;
      if (pose_noise_mm > 0)
        T_cur_kf = geometry::SE3(T_cur_kf.so3(), T_cur_kf.translation() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
      const auto r = depth::epipolarStereo(kf_gray, depth, var, toGrayFloat(cur.image_bgr, to_proc), cam, T_cur_kf, st, sd, sv);
      if (!r.baseline_ok) continue;
      for (int y = 0; y < gt.rows; ++y)
        for (int x = 0; x < gt.cols; ++x) {
          const float g = gt.at<float>(y, x), s = sd.at<float>(y, x);
          if (!(s > 0)) continue;
          ++est;
          if (!(g > 0)) continue;
          ++est_with_gt;
          ratios.push_back(s / g);
          if (std::abs(s - g) <= 0.1f * g) ++est_right;
          if (std::abs(prior.at<float>(y, x) - g) <= 0.1f * g) ++est_prior_right;
          if (std::abs(s - g) <= 2 * std::sqrt(sv.at<float>(y, x))) ++est_in2s;
        }
      depth::fuseDepth(depth, var, sd, sv);
    }
    const double p = eval::computeDepthMetrics(prior, gt).correctShare();
    const double q = eval::computeDepthMetrics(depth, gt).correctShare();
    sum_prior += p;
    sum_fused += q;
    std::printf("%8d | %15.1f%% | %15.1f%% | %16.0f | %13.1f%% | %16.1f%%\n", kf_index, 100 * p, 100 * q,
                static_cast<double>(est) / frames, est_with_gt ? 100.0 * est_right / est_with_gt : 0.0,
                est_with_gt ? 100.0 * est_prior_right / est_with_gt : 0.0);
    std::sort(ratios.begin(), ratios.end());
    if (!ratios.empty())
      std::printf("         | stereo / Kinect p10 %.2f median %.2f p90 %.2f; within 2 sigma %.1f%%\n",
                  ratios[ratios.size() / 10], ratios[ratios.size() / 2], ratios[ratios.size() * 9 / 10],
                  100.0 * est_in2s / est_with_gt);
  }
  std::printf("mean     | %15.1f%% | %15.1f%% |\n", 100 * sum_prior / keyframes, 100 * sum_fused / keyframes);
  return 0;
} catch (const cnnslam::Error& e) {
  std::fprintf(stderr, "bench_stereo: %s\n", e.what());
  return 1;
}
