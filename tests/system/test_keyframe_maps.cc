// KeyframeMaps' depth correction on the base each correction names, with the maps kept in the key-frame
// store and read back from their PNGs (where the store kept none).
#include "cnnslam/system/keyframe_maps.h"

#include <gtest/gtest.h>

#include <cmath>

#include "cnnslam/io/image_io.h"
#include "test_support.h"

namespace cnnslam::system {
namespace {

publish::KeyframeReport report(int id) {
  publish::KeyframeReport r;
  r.id = id;
  r.final = true;
  r.frame_index = 10 + id;
  r.depth_m = cv::Mat(30, 40, CV_32FC1, cv::Scalar(2.0f));         // refined
  r.network_depth_m = cv::Mat(30, 40, CV_32FC1, cv::Scalar(1.0f)); // the network's own
  r.depth_var_m2 = cv::Mat(30, 40, CV_32FC1, cv::Scalar(0.01f));
  return r;
}

depth::ChosenCorrection uniform(double factor, depth::CorrectionBase base) {
  const int gx = 4, gy = 3;
  return {depth::DepthCorrection(gx, gy, Eigen::VectorXd::Constant((gx + 1) * (gy + 1), std::log(factor))), base, 0, 0};
}

TEST(KeyframeMaps, CorrectsTheDepthEachCorrectionNamesKeptOrReadBack) {
  for (const bool keep : {true, false}) {
    test::TempDir dir;
    // As the system wires them: the store first. Not keeping the maps (a run without ground truth), it
    // still holds a network key-frame's, but corrects none: the files are corrected from themselves.
    KeyframeStore store(KeyframeStoreRetention{keep, false});
    KeyframeMaps outputs(dir / "keyframes", 5000.0, store);
    for (const int id : {1, 2}) {
      store.onKeyframe(report(id));
      outputs.onKeyframe(report(id));
    }
    const std::map<int, depth::ChosenCorrection> corrections = {{1, uniform(1.5, depth::CorrectionBase::Network)},
                                                                {2, uniform(1.5, depth::CorrectionBase::Refined)}};
    store.applyDepthCorrections(corrections);
    outputs.applyDepthCorrections(corrections);
    auto at = [&](const std::string& name) {
      return io::readDepthImage(dir / "keyframes" / name, 5000.0).at<float>(15, 20);
    };
    EXPECT_NEAR(at("kf_000001_depth.png"), 1.5f, 1e-3) << "the network's 1.0 x 1.5, keep " << keep;
    EXPECT_NEAR(at("kf_000002_depth.png"), 3.0f, 1e-3) << "the refined 2.0 x 1.5, keep " << keep;
    EXPECT_NEAR(at("kf_000001_refined.png"), 2.0f, 1e-3) << "the refined depth stays beside it";
    EXPECT_NEAR(at("kf_000001_network.png"), 1.0f, 1e-3);
    EXPECT_EQ(store.find(1)->depth_corrected, keep);
    if (keep) {
      EXPECT_NEAR(store.find(1)->final_depth_m.at<float>(15, 20), 1.5f, 1e-5) << "the store's final depth";
    }
  }
}

TEST(KeyframeMaps, ANetworkCorrectionWithoutNetworkDepthLeavesTheKeyframeAsRefined) {
  for (const bool keep : {true, false}) {
    test::TempDir dir;
    KeyframeStore store(KeyframeStoreRetention{keep, false});
    KeyframeMaps outputs(dir / "keyframes", 5000.0, store);
    publish::KeyframeReport r = report(4);
    r.network_depth_m.release();  // a depth sensor's key-frame, say
    store.onKeyframe(r);
    outputs.onKeyframe(r);
    const std::map<int, depth::ChosenCorrection> corrections = {{4, uniform(1.5, depth::CorrectionBase::Network)}};
    store.applyDepthCorrections(corrections);
    outputs.applyDepthCorrections(corrections);
    EXPECT_NEAR(io::readDepthImage(dir / "keyframes" / "kf_000004_depth.png", 5000.0).at<float>(3, 3), 2.0f, 1e-3);
    EXPECT_FALSE(store.find(4)->depth_corrected);
    EXPECT_EQ(store.find(4)->refined_depth_m.empty(), !keep) << "a sensor key-frame's maps kept only when asked";
  }
}

}  // namespace
}  // namespace cnnslam::system
