#include "cnnslam/eval/depth_files.h"

#include <algorithm>
#include <cctype>
#include <map>

#include "cnnslam/io/image_io.h"
#include "cnnslam/util/error.h"

namespace cnnslam::eval {
namespace fs = std::filesystem;

namespace {

bool isDepthFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".exr";
}

std::vector<fs::path> depthFilesIn(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir, "depth folder does not exist");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_regular_file() && isDepthFile(entry.path())) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

// "frame-000012" for "frame-000012.depth.png": estimates are often named without the dataset's infix.
std::string baseKey(const fs::path& p) {
  const std::string name = p.filename().string();
  return name.substr(0, name.find('.'));
}

}  // namespace

std::vector<DepthFilePair> matchDepthFolders(const fs::path& gt_dir, const fs::path& est_dir) {
  const auto gt_files = depthFilesIn(gt_dir);
  const auto est_files = depthFilesIn(est_dir);
  if (est_files.empty()) throw Error(est_dir, "no depth images (.png, .tif, .tiff, .exr) in folder");
  std::map<std::string, fs::path> by_stem;
  std::map<std::string, std::vector<fs::path>> by_base;
  for (const auto& g : gt_files) {
    by_stem[g.stem().string()] = g;
    by_base[baseKey(g)].push_back(g);
  }
  std::vector<DepthFilePair> pairs;
  for (const auto& e : est_files) {
    if (auto it = by_stem.find(e.stem().string()); it != by_stem.end()) {
      pairs.emplace_back(it->second, e);
      continue;
    }
    auto it = by_base.find(baseKey(e));
    if (it == by_base.end()) throw Error(e, "no ground-truth depth image of the same name in " + gt_dir.string());
    if (it->second.size() > 1)
      throw Error(e, "several ground-truth depth images in " + gt_dir.string() +
                         " match this name; name it exactly as one");
    pairs.emplace_back(it->second.front(), e);
  }
  return pairs;
}

DepthFileEvaluation evaluateDepthFiles(const std::vector<DepthFilePair>& pairs, const DepthMetricsOptions& options,
                                       double gt_scale, double est_scale) {
  if (!(gt_scale > 0) || !(est_scale > 0)) throw Error("depth evaluation: depth scales must be positive");
  DepthFileEvaluation out;
  for (const auto& [gt_path, est_path] : pairs) {
    const cv::Mat gt = io::readDepthImage(gt_path, gt_scale);
    const cv::Mat est = io::readDepthImage(est_path, est_scale);
    const DepthMetrics m = computeDepthMetrics(est, gt, options);
    if (m.valid_gt_pixels == 0) out.warnings.push_back(gt_path.string() + ": no valid ground-truth depth");
    out.total.add(m);
    out.rows.emplace_back(est_path.filename().string(), m);
    nlohmann::json f = m.toJson();
    f["gt"] = gt_path.string();
    f["est"] = est_path.string();
    out.frames.push_back(std::move(f));
  }
  return out;
}

}  // namespace cnnslam::eval
