#include "cnnslam/depth/depth_correction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cnnslam/util/error.h"

namespace cnnslam::depth {
namespace {

// A scene 2-4 m away whose network depth is off by a smooth factor (tilted and bent, up to about 50%).
double trueDepth(double u, double v) { return 2.0 + 2.0 * u + 0.5 * std::sin(3.0 * v); }
double errorFactor(double u, double v) { return std::exp(0.4 * u - 0.3 * v + 0.3 * (u - 0.5) * (u - 0.5)); }

double shareWithin10(const cv::Mat& depth) {
  int good = 0;
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const double t = trueDepth((x + 0.5) / depth.cols, (y + 0.5) / depth.rows);
      good += std::abs(depth.at<float>(y, x) - t) / t < 0.1;
    }
  return static_cast<double>(good) / depth.total();
}

TEST(DepthCorrection, ASmoothErrorOfTheNetworkIsRemovedByAFewHundredSamplesWithOutliers) {
  cv::Mat network(60, 80, CV_32FC1);
  for (int y = 0; y < network.rows; ++y)
    for (int x = 0; x < network.cols; ++x) {
      const double u = (x + 0.5) / network.cols, v = (y + 0.5) / network.rows;
      network.at<float>(y, x) = static_cast<float>(trueDepth(u, v) * errorFactor(u, v));
    }
  network.at<float>(5, 5) = 0;  // unknown stays unknown
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.03);
  std::vector<DepthSample> samples;
  for (int i = 0; i < 300; ++i) {
    const double u = uni(rng), v = uni(rng);
    DepthSample s;
    s.uv = Eigen::Vector2f(static_cast<float>(u), static_cast<float>(v));
    s.base_depth = static_cast<float>(trueDepth(u, v) * errorFactor(u, v));
    // One in ten a wrong match: anywhere between half and twice the depth.
    const double wrong = i % 10 == 0 ? std::exp(uni(rng) * 1.4 - 0.7) : 1.0;
    s.depth = static_cast<float>(trueDepth(u, v) * std::exp(noise(rng)) * wrong);
    samples.push_back(s);
  }
  const auto c = fitDepthCorrection(samples);
  ASSERT_TRUE(c.has_value());
  cv::Mat corrected = c->apply(network);
  EXPECT_EQ(corrected.at<float>(5, 5), 0.0f);
  network.at<float>(5, 5) = corrected.at<float>(5, 5) = static_cast<float>(trueDepth(5.5 / 80, 5.5 / 60));
  const double before = shareWithin10(network), after = shareWithin10(corrected);
  EXPECT_LT(before, 0.5);
  EXPECT_GT(after, 0.97);
}

TEST(DepthCorrection, TooFewSamplesGiveNone) {
  std::vector<DepthSample> samples(30, DepthSample{Eigen::Vector2f(0.5f, 0.5f), 1.0f, 1.1f});
  EXPECT_FALSE(fitDepthCorrection(samples).has_value());
  samples.resize(60, DepthSample{Eigen::Vector2f(0.2f, 0.7f), 1.0f, std::nanf("")});  // NaNs do not count
  EXPECT_FALSE(fitDepthCorrection(samples).has_value());
}

TEST(DepthCorrection, ThePullTowardsNoCorrectionIsSmallAndTheClampHolds) {
  // Every sample says twice the depth: the field follows up to its clamp.
  std::vector<DepthSample> samples;
  for (int i = 0; i < 100; ++i)
    samples.push_back({Eigen::Vector2f((i % 10 + 0.5f) / 10, (i / 10 + 0.5f) / 10), 1.0f, 1.3f});
  const auto c = fitDepthCorrection(samples);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(std::exp(c->logRatio(0.5f, 0.5f)), 1.3, 0.01);
  for (auto& s : samples) s.depth = 5.0f;
  EXPECT_NEAR(fitDepthCorrection(samples)->logRatio(0.3f, 0.6f), DepthCorrectionSettings{}.max_log_correction, 1e-9);
  DepthCorrectionSettings bad;
  bad.grid_x = 0;
  EXPECT_THROW(fitDepthCorrection(samples, bad), Error);
}

// Of two dense depths, the one with only a smooth error is chosen over one with fine errors (refinement
// noise, as the frame-wise stereo gives on 7-Scenes), and either wins when only it can be fitted.
TEST(DepthCorrection, TheBaseThePointsAgreeWithBetterIsChosen) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> fine(0.0, 0.15), noise(0.0, 0.02);
  std::vector<DepthSample> smooth, noisy;
  for (int i = 0; i < 400; ++i) {
    const double u = uni(rng), v = uni(rng);
    const float truth = static_cast<float>(trueDepth(u, v) * std::exp(noise(rng)));
    const Eigen::Vector2f uv(static_cast<float>(u), static_cast<float>(v));
    smooth.push_back({uv, static_cast<float>(trueDepth(u, v) * errorFactor(u, v)), truth});
    noisy.push_back({uv, static_cast<float>(trueDepth(u, v) * std::exp(fine(rng))), truth});
  }
  const auto chosen = fitDepthCorrectionOnBest(noisy, smooth);
  ASSERT_TRUE(chosen.has_value());
  EXPECT_EQ(chosen->base, CorrectionBase::Network);
  EXPECT_LT(chosen->residual_network, 0.03);
  EXPECT_GT(chosen->residual_refined, 0.07);
  const auto swapped = fitDepthCorrectionOnBest(smooth, noisy);
  ASSERT_TRUE(swapped.has_value());
  EXPECT_EQ(swapped->base, CorrectionBase::Refined) << "and the other way round";
  // No network depth (a sensor): never the network's; here the refined depth as it is (none) wins. (An
  // empty result dereferenced was undefined behaviour that only the ASan build showed.)
  const auto sensor = fitDepthCorrectionOnBest(noisy, {});
  EXPECT_TRUE(!sensor || sensor->base == CorrectionBase::Refined) << "no network depth (a sensor)";
  const auto network_only = fitDepthCorrectionOnBest({}, noisy);
  ASSERT_TRUE(network_only.has_value());
  EXPECT_EQ(network_only->base, CorrectionBase::Network);
  EXPECT_FALSE(fitDepthCorrectionOnBest({}, {}).has_value());
}

// A depth the points already meet is left as it is (a fit to their noise would only add it): judged on
// held-out points, no correction beats any; and where it is the network's, the network's as it is.
TEST(DepthCorrection, ADepthThePointsAlreadyMeetIsLeftAsItIs) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> fine(0.0, 0.15), noise(0.0, 0.05);
  std::vector<DepthSample> exact, noisy;
  for (int i = 0; i < 300; ++i) {
    const double u = uni(rng), v = uni(rng);
    const float truth = static_cast<float>(trueDepth(u, v));
    const Eigen::Vector2f uv(static_cast<float>(u), static_cast<float>(v));
    const float measured = static_cast<float>(truth * std::exp(noise(rng)));
    exact.push_back({uv, truth, measured});
    noisy.push_back({uv, static_cast<float>(truth * std::exp(fine(rng))), measured});
  }
  EXPECT_FALSE(fitDepthCorrectionOnBest(exact, {}).has_value()) << "the refined depth as it is";
  const auto c = fitDepthCorrectionOnBest(noisy, exact);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->base, CorrectionBase::Network);
  EXPECT_EQ(c->correction.logRatio(0.3f, 0.7f), 0.0) << "the network's depth as it is";
}

// Two depths the points meet equally well: the refined depth (nearly exact) and the network's (off by a smooth
// factor that a fit removes). Which one's held-out median is smaller is then the luck of the noise, about
// half the time the fitted network's; the refined depth is kept unless the points prefer the other beyond
// chance (on a texture-poor render such a coin flip put a correction of the network's depth, 38% within 10%,
// in place of a refined depth 87% within 10%).
TEST(DepthCorrection, APreferenceWithinChanceKeepsTheRefinedDepth) {
  int replaced = 0;
  for (int seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(static_cast<unsigned>(seed));
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    std::normal_distribution<double> slight(0.0, 0.01), noise(0.0, 0.03);
    std::vector<DepthSample> refined, network;
    for (int i = 0; i < 300; ++i) {
      const double u = uni(rng), v = uni(rng);
      const double truth = trueDepth(u, v);
      const Eigen::Vector2f uv(static_cast<float>(u), static_cast<float>(v));
      const float measured = static_cast<float>(truth * std::exp(noise(rng)));
      refined.push_back({uv, static_cast<float>(truth * std::exp(slight(rng))), measured});
      network.push_back({uv, static_cast<float>(truth * errorFactor(u, v)), measured});
    }
    replaced += fitDepthCorrectionOnBest(refined, network).has_value();
  }
  EXPECT_LE(replaced, 2) << "of 20 draws, the refined depth replaced";
}

}  // namespace
}  // namespace cnnslam::depth
