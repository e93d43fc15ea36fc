#include "cnnslam/system/keyframe_maps.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/image/depth_colour.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/text.h"

namespace cnnslam::system {
namespace fs = std::filesystem;

KeyframeMaps::KeyframeMaps(fs::path dir, double depth_factor, const KeyframeStore& store)
    : dir_(std::move(dir)), depth_factor_(depth_factor), store_(store) {}

namespace {
// DIR/kf_NNNNNN: the stem of a key-frame's files.
fs::path keyframeBase(const fs::path& dir, int id) {
  char stem[32];
  std::snprintf(stem, sizeof stem, "kf_%06d", id);
  return dir / stem;
}

}  // namespace

void KeyframeMaps::onKeyframe(const publish::KeyframeReport& r) {
  if (!r.final || r.depth_m.empty() || dir_.empty()) return;
  std::error_code ec;
  fs::create_directories(dir_, ec);
  util::requireDirectory(dir_, "key-frame folder");
  const fs::path base = keyframeBase(dir_, r.id);
  if (!warned_clipping_) {
    // 16-bit PNGs hold at most 65535 / factor map units; a relative map's units may go beyond.
    const int clipped = cv::countNonZero(r.depth_m > 65535.0 / depth_factor_);
    if (clipped > 0) {
      spdlog::warn("key-frame {}: {} depths beyond {:.1f} map units are clipped in the 16-bit PNGs", r.id, clipped,
                   65535.0 / depth_factor_);
      warned_clipping_ = true;
    }
  }
  io::writeDepthPng(base.string() + "_depth.png", r.depth_m, depth_factor_);
  written_.insert(r.id);
  if (!r.depth_var_m2.empty()) {
    cv::Mat sigma;
    cv::sqrt(cv::max(r.depth_var_m2, 0.0f), sigma);
    io::writeDepthPng(base.string() + "_sigma.png", sigma, depth_factor_);
  }
  util::writeImageAtomic(base.string() + "_depth_color.png", image::colourDepth(r.depth_m));
  if (!r.network_depth_m.empty()) io::writeDepthPng(base.string() + "_network.png", r.network_depth_m, depth_factor_);
}

void KeyframeMaps::applyDepthCorrections(const std::map<int, depth::ChosenCorrection>& corrections) {
  for (const auto& [id, chosen] : corrections) {
    if (written_.count(id) == 0) continue;
    const fs::path base = keyframeBase(dir_, id);
    cv::Mat corrected;
    if (const auto kf = store_.find(id); kf && kf->depth_corrected) {
      corrected = kf->final_depth_m;
    } else {
      // The store kept no maps of it: the written file (16 bits: 0.2 mm at 5000 per unit).
      const fs::path png = base.string() + (chosen.base == depth::CorrectionBase::Network ? "_network.png" : "_depth.png");
      if (!fs::exists(png)) continue;  // a correction on the network's depth for a key-frame without one
      const cv::Mat dense = io::readDepthImage(png, depth_factor_);
      if (dense.empty()) continue;
      corrected = chosen.correction.apply(dense);
    }
    // The refined depth first (its file as written, copied: no second encoding), so that a failure between
    // the two leaves both.
    util::copyFileAtomic(base.string() + "_depth.png", base.string() + "_refined.png");
    io::writeDepthPng(base.string() + "_depth.png", corrected, depth_factor_);
    util::writeImageAtomic(base.string() + "_depth_color.png", image::colourDepth(corrected));
  }
}

nlohmann::json KeyframeMaps::evaluate(const std::map<int, cv::Mat>& gt_depth_by_frame, double map_to_metric,
                                         std::string* table) const {
  const std::vector<StoredKeyframe> keyframes = store_.all();
  const bool any = std::any_of(keyframes.begin(), keyframes.end(),
                               [](const StoredKeyframe& k) { return !k.refined_depth_m.empty(); });
  if (gt_depth_by_frame.empty() || !any) return {};
  eval::DepthMetricsAccumulator acc[3][2];  // [network, refined, final][run scale, per-key-frame median scale]
  for (const StoredKeyframe& m : keyframes) {
    if (m.refined_depth_m.empty()) continue;  // not final, or its maps not kept
    const int id = m.id;
    const auto found = gt_depth_by_frame.find(m.frame_index);
    if (found == gt_depth_by_frame.end()) continue;
    const cv::Mat& gt = found->second;
    const cv::Mat* est[3] = {&m.network_depth_m, &m.refined_depth_m, &m.final_depth_m};
    for (int e = 0; e < 3; ++e) {
      if (est[e]->empty()) continue;
      eval::DepthMetricsOptions o;
      const auto scale = keyframe_scales_.find(id);
      const double to_metric = map_to_metric * (scale != keyframe_scales_.end() ? scale->second : 1.0);
      acc[e][0].add(eval::computeDepthMetrics(*est[e] * to_metric, gt, o));
      o.median_scale = true;
      acc[e][1].add(eval::computeDepthMetrics(*est[e], gt, o));
    }
  }
  nlohmann::json j;
  j["map_to_metric_scale"] = map_to_metric;
  const char* names[3] = {"network", "refined", "final"};
  const char* scales[2] = {"run_scale", "keyframe_median_scale"};
  std::string t = "key-frame depth within 10% of ground truth (share of valid ground-truth pixels)\n"
                  "estimate    scale                    key-frames  correct  density  abs-rel\n";
  for (int e = 0; e < 3; ++e)
    for (int s = 0; s < 2; ++s) {
      if (acc[e][s].frames() == 0) continue;
      j[names[e]][scales[s]] = acc[e][s].toJson();
      util::appendf(t, "%-10s  %-23s  %10zu  %6.1f%%  %6.1f%%  %7.3f\n", names[e],
                    s == 0 ? "run (Sim3 fit)" : "per key-frame median", acc[e][s].frames(),
                    100 * acc[e][s].meanCorrectShare(), 100 * acc[e][s].meanDensity(), acc[e][s].meanAbsRel());
    }
  if (table) *table = t;
  return j;
}

}  // namespace cnnslam::system
