#include "cnnslam/loop/loop_detector.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>

namespace cnnslam::loop {

LoopDetector::Features LoopDetector::extract(const cv::Mat& gray8, const cv::Mat& depth,
                                             const camera::PinholeCamera& camera) const {
  CV_Assert(gray8.type() == CV_8UC1 && depth.type() == CV_32FC1 && depth.size() == gray8.size());
  std::vector<cv::KeyPoint> keypoints;
  Features f;
  // ORB is deterministic for a given image.
  cv::ORB::create(settings_.features)->detectAndCompute(gray8, cv::noArray(), keypoints, f.descriptors);
  for (const cv::KeyPoint& kp : keypoints) {
    f.pixels.push_back(kp.pt);
    const int x = static_cast<int>(std::lround(kp.pt.x)), y = static_cast<int>(std::lround(kp.pt.y));
    float d = 0;
    if (x >= 0 && y >= 0 && x < depth.cols && y < depth.rows) d = depth.at<float>(y, x);
    Eigen::Vector3f X = Eigen::Vector3f::Zero();
    if (d > 0 && std::isfinite(d)) X = camera.unproject(Eigen::Vector2d(kp.pt.x, kp.pt.y), d).cast<float>();
    f.points.push_back(X);
  }
  return f;
}

std::vector<LoopCandidate> LoopDetector::query(const Features& query, const camera::PinholeCamera& camera,
                                               int max_id) const {
  std::vector<LoopCandidate> out;
  if (query.descriptors.rows < settings_.min_matches) return out;
  const cv::Matx33d K(camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  struct Matches {
    int id;
    std::vector<cv::Point2f> from_candidate, in_query;
    std::vector<int> train;
  };
  std::vector<Matches> matched;
  for (const auto& [id, e] : entries_) {
    if (id > max_id) break;
    if (e.descriptors.rows < settings_.min_matches) continue;
    std::vector<std::vector<cv::DMatch>> knn;
    matcher.knnMatch(query.descriptors, e.descriptors, knn, 2);
    Matches m{id, {}, {}, {}};
    for (const auto& k : knn) {
      if (k.size() < 2 || k[0].distance >= settings_.ratio * k[1].distance) continue;
      m.from_candidate.push_back(e.pixels[static_cast<std::size_t>(k[0].trainIdx)]);
      m.in_query.push_back(query.pixels[static_cast<std::size_t>(k[0].queryIdx)]);
      m.train.push_back(k[0].trainIdx);
    }
    if (static_cast<int>(m.in_query.size()) >= settings_.min_matches) matched.push_back(std::move(m));
  }
  // The geometric check is the expensive part: only for the key-frames with the most matches.
  std::stable_sort(matched.begin(), matched.end(),
                   [](const Matches& a, const Matches& b) { return a.in_query.size() > b.in_query.size(); });
  if (static_cast<int>(matched.size()) > settings_.max_verified) matched.resize(static_cast<std::size_t>(settings_.max_verified));
  for (const Matches& m : matched) {
    const Entry& e = entries_.at(m.id);
    const int id = m.id;
    const auto& from_candidate = m.from_candidate;
    const auto& in_query = m.in_query;
    const auto& train = m.train;
    // OpenCV's RANSAC uses a fixed-seed generator: the same images give the same answer.
    cv::Mat mask;
    const cv::Mat E = cv::findEssentialMat(from_candidate, in_query, K, cv::RANSAC, 0.999, settings_.max_epipolar_px,
                                           settings_.ransac_iterations, mask);
    if (E.rows != 3 || E.cols != 3) continue;  // none, or several solutions stacked: ambiguous
    cv::Mat R_cv, t_cv;
    const int inliers = cv::recoverPose(E, from_candidate, in_query, K, R_cv, t_cv, mask);
    if (inliers < settings_.min_inliers) continue;
    Eigen::Matrix3d R;
    Eigen::Vector3d t_dir;
    cv::cv2eigen(R_cv, R);
    cv::cv2eigen(t_cv, t_dir);
    // Translation length from the candidate's 3D points, rotation and direction fixed: each inlier's bearing
    // b in the query must be parallel to R X + lambda t_dir, a length per point (least squares on
    // b x (R X + lambda t_dir) = 0); their median, since a corner's depth may be the background's.
    const Eigen::Vector3d t_unit = t_dir.normalized();
    std::vector<double> lengths;
    for (std::size_t i = 0; i < in_query.size(); ++i) {
      if (!mask.at<uchar>(static_cast<int>(i))) continue;
      const Eigen::Vector3f& X = e.points[static_cast<std::size_t>(train[i])];
      if (X.z() <= 0) continue;
      const Eigen::Vector3d b((in_query[i].x - camera.cx()) / camera.fx(), (in_query[i].y - camera.cy()) / camera.fy(), 1.0);
      const Eigen::Vector3d bt = b.normalized().cross(t_unit);
      if (bt.squaredNorm() < 0.01) continue;  // a bearing along the translation says nothing of its length
      const Eigen::Vector3d bx = b.normalized().cross(R * X.cast<double>());
      lengths.push_back(-bt.dot(bx) / bt.squaredNorm());
    }
    if (static_cast<int>(lengths.size()) < settings_.min_inliers / 2) continue;
    std::nth_element(lengths.begin(), lengths.begin() + static_cast<long>(lengths.size() / 2), lengths.end());
    const double length = lengths[lengths.size() / 2];
    if (!(length > 0) || !std::isfinite(length)) continue;
    const Eigen::Vector3d t = length * t_unit;
    LoopCandidate c;
    c.id = id;
    c.T_query_candidate = geometry::SE3(geometry::SO3::fromMatrix(R), t);
    c.matches = static_cast<int>(in_query.size());
    c.inliers = inliers;
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(), [](const LoopCandidate& a, const LoopCandidate& b) {
    return a.inliers != b.inliers ? a.inliers > b.inliers : a.id < b.id;
  });
  if (static_cast<int>(out.size()) > settings_.max_candidates) out.resize(static_cast<std::size_t>(settings_.max_candidates));
  return out;
}

}  // namespace cnnslam::loop
