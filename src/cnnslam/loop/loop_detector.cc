#include "cnnslam/loop/loop_detector.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>

#include "cnnslam/loop/hamming_matcher.h"

namespace cnnslam::loop {

LoopDetector::Features LoopDetector::extract(const cv::Mat& gray8, const cv::Mat& depth,
                                             const camera::PinholeCamera& camera) const {
  CV_Assert(gray8.type() == CV_8UC1 && depth.type() == CV_32FC1 && !depth.empty() && gray8.cols == camera.width() &&
            gray8.rows == camera.height());
  const float sx = static_cast<float>(depth.cols) / gray8.cols, sy = static_cast<float>(depth.rows) / gray8.rows;
  std::vector<cv::KeyPoint> keypoints;
  Features f;
  // ORB is deterministic for a given image.
  cv::Mat descriptors;
  cv::ORB::create(settings_.features)->detectAndCompute(gray8, cv::noArray(), keypoints, descriptors);
  // Strongest first: the first search_features rows are the ones that rank candidates.
  std::vector<int> order(keypoints.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return keypoints[static_cast<std::size_t>(a)].response > keypoints[static_cast<std::size_t>(b)].response;
  });
  f.descriptors.create(descriptors.rows, descriptors.cols, descriptors.type());
  for (std::size_t r = 0; r < order.size(); ++r) {
    const int i = order[r];
    descriptors.row(i).copyTo(f.descriptors.row(static_cast<int>(r)));
    const cv::KeyPoint& kp = keypoints[static_cast<std::size_t>(i)];
    f.pixels.push_back(kp.pt);
    // Pixel centres: x_depth + 0.5 = (x + 0.5) * sx.
    const int x = static_cast<int>(std::lround((kp.pt.x + 0.5f) * sx - 0.5f));
    const int y = static_cast<int>(std::lround((kp.pt.y + 0.5f) * sy - 0.5f));
    float d = 0;
    if (x >= 0 && y >= 0 && x < depth.cols && y < depth.rows) d = depth.at<float>(y, x);
    Eigen::Vector3f X = Eigen::Vector3f::Zero();
    if (d > 0 && std::isfinite(d)) X = camera.unproject(Eigen::Vector2d(kp.pt.x, kp.pt.y), d).cast<float>();
    f.points.push_back(X);
  }
  return f;
}

namespace {
cv::Matx33d intrinsics(const camera::PinholeCamera& camera) {
  return cv::Matx33d(camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
}
}  // namespace

LoopDetector::Matches LoopDetector::match(const Features& query, int id, const Entry& e, int rows) const {
  Matches m{id, {}, {}, {}, {}};
  if (e.descriptors.rows < settings_.min_matches || query.descriptors.rows < settings_.min_matches) return m;
  const int nq = std::min(rows, query.descriptors.rows), nt = std::min(rows, e.descriptors.rows);
  const std::vector<NearestTwo> knn = nearestTwoHamming(query.descriptors, nq, e.descriptors, nt);
  for (int qi = 0; qi < nq; ++qi) {
    const NearestTwo& k = knn[static_cast<std::size_t>(qi)];
    if (k.second < 0 || k.best_distance >= settings_.ratio * static_cast<float>(k.second_distance)) continue;
    m.from_candidate.push_back(e.pixels[static_cast<std::size_t>(k.best)]);
    m.in_query.push_back(query.pixels[static_cast<std::size_t>(qi)]);
    m.train.push_back(k.best);
    m.query.push_back(qi);
  }
  return m;
}

std::optional<LoopCandidate> LoopDetector::verify(const Matches& m, const Entry& e,
                                                  const camera::PinholeCamera& camera,
                                                  std::vector<int>* inlier_rows) const {
  if (static_cast<int>(m.in_query.size()) < settings_.min_matches) return std::nullopt;
  const cv::Matx33d K = intrinsics(camera);
  // USAC (SPRT's early rejection of bad models, local optimisation of good ones) with its fixed seed: the
  // same images give the same answer. On 7-Scenes it halved the check's time against plain RANSAC (2.2 s
  // against 4.9 s of a 600-frame run) and lowered ATE (five key-frame spacings, --sequential: 0.077 -> 0.068 m).
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(m.from_candidate, m.in_query, K, cv::USAC_FAST, 0.999, settings_.max_epipolar_px,
                                         settings_.ransac_iterations, mask);
  if (E.rows != 3 || E.cols != 3) return std::nullopt;  // none, or several solutions stacked: ambiguous
  cv::Mat R_cv, t_cv;
  const int inliers = cv::recoverPose(E, m.from_candidate, m.in_query, K, R_cv, t_cv, mask);
  if (inliers < settings_.min_inliers) return std::nullopt;
  Eigen::Matrix3d R;
  Eigen::Vector3d t_dir;
  cv::cv2eigen(R_cv, R);
  cv::cv2eigen(t_cv, t_dir);
  // Translation length from the candidate's 3D points, rotation and direction fixed: each inlier's bearing
  // b in the query must be parallel to R X + lambda t_dir, a length per point (least squares on
  // b x (R X + lambda t_dir) = 0); their median, since a corner's depth may be the background's.
  const Eigen::Vector3d t_unit = t_dir.normalized();
  std::vector<double> lengths;
  for (std::size_t i = 0; i < m.in_query.size(); ++i) {
    if (!mask.at<uchar>(static_cast<int>(i))) continue;
    const Eigen::Vector3f& X = e.points[static_cast<std::size_t>(m.train[i])];
    if (X.z() <= 0) continue;
    const Eigen::Vector3d b((m.in_query[i].x - camera.cx()) / camera.fx(),
                            (m.in_query[i].y - camera.cy()) / camera.fy(), 1.0);
    const Eigen::Vector3d bt = b.normalized().cross(t_unit);
    if (bt.squaredNorm() < 0.01) continue;  // a bearing along the translation says nothing of its length
    const Eigen::Vector3d bx = b.normalized().cross(R * X.cast<double>());
    lengths.push_back(-bt.dot(bx) / bt.squaredNorm());
  }
  if (static_cast<int>(lengths.size()) < settings_.min_inliers / 2) return std::nullopt;
  std::nth_element(lengths.begin(), lengths.begin() + static_cast<long>(lengths.size() / 2), lengths.end());
  const double length = lengths[lengths.size() / 2];
  if (!(length > 0) || !std::isfinite(length)) return std::nullopt;
  LoopCandidate c;
  c.id = m.id;
  c.T_query_candidate = geometry::SE3(geometry::SO3::fromMatrix(R), length * t_unit);
  c.matches = static_cast<int>(m.in_query.size());
  c.inliers = inliers;
  if (inlier_rows) {
    inlier_rows->clear();
    for (int i = 0; i < mask.rows; ++i)
      if (mask.at<uchar>(i)) inlier_rows->push_back(i);
  }
  return c;
}

std::optional<LoopCandidate> LoopDetector::relativePose(const Features& query, int id,
                                                        const camera::PinholeCamera& camera) const {
  const std::optional<FeatureMatches> m = inlierMatches(query, id, camera);
  if (!m) return std::nullopt;
  return m->pose;
}

std::optional<FeatureMatches> LoopDetector::inlierMatches(const Features& query, int id,
                                                         const camera::PinholeCamera& camera) const {
  const auto it = entries_.find(id);
  if (it == entries_.end()) return std::nullopt;
  const Matches m = match(query, id, it->second, settings_.features);
  std::vector<int> rows;
  const std::optional<LoopCandidate> c = verify(m, it->second, camera, &rows);
  if (!c) return std::nullopt;
  FeatureMatches out;
  out.pose = *c;
  out.inliers.reserve(rows.size());
  for (const int i : rows)
    out.inliers.push_back({m.query[static_cast<std::size_t>(i)], m.train[static_cast<std::size_t>(i)]});
  return out;
}

std::vector<FeatureMatches> LoopDetector::query(const Features& query, const camera::PinholeCamera& camera,
                                                int max_id) const {
  std::vector<FeatureMatches> out;
  if (query.descriptors.rows < settings_.min_matches) return out;
  // Rank the stored key-frames by matches of the strongest features (brute force: cheap at a few hundred),
  // then match all features and check the geometry for the best few only.
  std::vector<std::pair<std::size_t, int>> ranked;  // (matches, id)
  for (const auto& [id, e] : entries_) {
    if (id > max_id) break;
    const std::size_t n = match(query, id, e, settings_.search_features).in_query.size();
    if (static_cast<int>(n) >= settings_.min_matches) ranked.push_back({n, id});
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  if (static_cast<int>(ranked.size()) > settings_.max_verified) ranked.resize(static_cast<std::size_t>(settings_.max_verified));
  for (const auto& [n, id] : ranked)
    if (auto m = inlierMatches(query, id, camera)) out.push_back(std::move(*m));
  std::sort(out.begin(), out.end(), [](const FeatureMatches& a, const FeatureMatches& b) {
    return a.pose.inliers != b.pose.inliers ? a.pose.inliers > b.pose.inliers : a.pose.id < b.pose.id;
  });
  if (static_cast<int>(out.size()) > settings_.max_candidates) out.resize(static_cast<std::size_t>(settings_.max_candidates));
  return out;
}

}  // namespace cnnslam::loop
