#pragma once
// Place recognition for loop closure (the paper has none; ORB-SLAM's idea, kept small): every key-frame's
// ORB features with their 3D points from its depth; a new key-frame is matched against the older ones
// (Hamming distance, ratio test) and a match is kept only if a relative pose explains it. The rotation and
// the direction of travel come from the essential matrix (five points, OpenCV's USAC), which needs no depth: on CNN
// depth PnP's rotation is 5-15 degrees off on 7-Scenes revisits, the essential matrix's about 1. The
// length of the translation then comes from the older key-frame's depth at the inliers (a robust median).
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/geometry/se3.h"

namespace cnnslam::loop {

struct LoopDetectorSettings {
  int features = 1500;             // ORB features per key-frame (the geometric check uses them all)
  int search_features = 500;       // the strongest of them, which rank the key-frames for the check
  float ratio = 0.8f;              // Lowe's ratio test on the two nearest descriptors
  int min_matches = 30;            // ratio-test matches with a 3D point before PnP is tried
  int min_inliers = 25;            // PnP inliers for a candidate
  float max_epipolar_px = 1.5f;    // the essential matrix's inlier threshold
  int ransac_iterations = 1000;
  int max_verified = 3;            // key-frames with the most matches that get the geometric check
  int max_candidates = 2;          // best candidates returned per query (by inliers)
};

struct LoopCandidate {
  int id = 0;                      // the older key-frame
  geometry::SE3 T_query_candidate; // maps the candidate's points into the query's frame (candidate's units)
  int matches = 0, inliers = 0;
};

// The essential matrix's inliers between a query and a stored key-frame: (query feature, stored feature).
struct FeatureMatches {
  LoopCandidate pose;
  std::vector<std::pair<int, int>> inliers;
};

class LoopDetector {
 public:
  explicit LoopDetector(LoopDetectorSettings settings = {}) : settings_(settings) {}

  // A key-frame's features: grey 8-bit image at `camera`'s size, and depth (CV_32F, 0 = unknown) of the same
  // view at that or another resolution (sampled at the feature's scaled position).
  struct Features {
    cv::Mat descriptors;                  // one row per feature
    std::vector<cv::Point2f> pixels;
    std::vector<Eigen::Vector3f> points;  // in the key-frame's frame and units; z = 0 where no depth
  };
  Features extract(const cv::Mat& gray8, const cv::Mat& depth, const camera::PinholeCamera& camera) const;
  // Adds (or replaces) a key-frame.
  void add(int id, Features features) { entries_[id] = std::move(features); }
  // Candidates among the stored key-frames with id <= max_id for a key-frame's features, best first, each
  // with its inlier matches (what inlierMatches() gives for that key-frame).
  std::vector<FeatureMatches> query(const Features& features, const camera::PinholeCamera& camera, int max_id) const;
  // The relative pose of a query and one stored key-frame (the same check as a loop's), if it holds.
  std::optional<LoopCandidate> relativePose(const Features& features, int id, const camera::PinholeCamera& camera) const;
  // The same, with the inlier matches (for a bundle adjustment over key-frames).
  std::optional<FeatureMatches> inlierMatches(const Features& features, int id,
                                              const camera::PinholeCamera& camera) const;
  // A stored key-frame's features, or nullptr.
  const Features* features(int id) const {
    const auto it = entries_.find(id);
    return it == entries_.end() ? nullptr : &it->second;
  }
  int size() const { return static_cast<int>(entries_.size()); }

 private:
  using Entry = Features;
  struct Matches {
    int id;
    std::vector<cv::Point2f> from_candidate, in_query;
    std::vector<int> train, query;  // the candidate's and the query's feature of each match
  };
  // Ratio-test matches of the first `rows` (strongest) features of each.
  Matches match(const Features& query, int id, const Entry& e, int rows) const;
  // The pose the matches' essential matrix gives, and (if inliers is not null) the indices of its inliers in m.
  std::optional<LoopCandidate> verify(const Matches& m, const Entry& e, const camera::PinholeCamera& camera,
                                      std::vector<int>* inliers = nullptr) const;
  LoopDetectorSettings settings_;
  std::map<int, Entry> entries_;
};

}  // namespace cnnslam::loop
