#pragma once
// Depth images against ground-truth depth images (`cnnslam eval depth`): one pair of files, or two folders
// whose files are paired by name; per pair the metrics of depth_metrics.h, and their sum.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "cnnslam/eval/depth_metrics.h"

namespace cnnslam::eval {

using DepthFilePair = std::pair<std::filesystem::path, std::filesystem::path>;  // ground truth, estimate

// Pairs each estimate in `est_dir` with the ground truth of the same stem, else of the same base name
// ("frame-000012" for "frame-000012.depth.png") when that is unique. Throws cnnslam::Error naming the file
// that has no (or no unique) partner, or a folder that does not exist or holds no depth images.
std::vector<DepthFilePair> matchDepthFolders(const std::filesystem::path& gt_dir,
                                             const std::filesystem::path& est_dir);

struct DepthFileEvaluation {
  std::vector<std::pair<std::string, DepthMetrics>> rows;  // by the estimate's file name
  DepthMetricsAccumulator total;
  nlohmann::json frames = nlohmann::json::array();  // per pair: the metrics and both files
  std::vector<std::string> warnings;                // ground-truth images with no valid depth
};

// `gt_scale` / `est_scale`: 16-bit PNG units per metre (float images are in metres).
DepthFileEvaluation evaluateDepthFiles(const std::vector<DepthFilePair>& pairs, const DepthMetricsOptions& options,
                                       double gt_scale, double est_scale);

}  // namespace cnnslam::eval
