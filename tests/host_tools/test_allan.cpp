#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "allan.hpp"

using namespace rlg::host;

TEST(Allan, WhiteRateNoiseFallsAsOneOverRootTauAndGivesItsArw) {
  // White rate noise: sigma per 1 s sample -> adev(tau) = sigma / sqrt(tau), ARW = sigma sqrt(1 s) in deg/sqrt(h) = sigma/60.
  const double sigma = 0.1;  // deg/h per 1 s
  std::mt19937 g(11);
  std::normal_distribution<double> n(0, sigma);
  std::vector<double> y(20000);
  for (auto& v : y) v = n(g);
  const auto ad = overlapping_adev(y, 1.0);
  ASSERT_GE(ad.size(), 12u);
  for (const auto& p : ad) {
    if (p.m > 512) break;
    EXPECT_NEAR(p.adev / (sigma / std::sqrt(p.tau_s)), 1.0, 4.0 * (p.hi - p.lo) / 2 / p.adev) << p.tau_s;
  }
  const auto arw = fit_arw(ad);
  ASSERT_TRUE(arw);
  EXPECT_NEAR(arw->arw / (sigma / 60.0), 1.0, 0.03);
  EXPECT_GE(arw->points, 8u);
  EXPECT_DOUBLE_EQ(arw->tau_min_s, 1.0);
}

TEST(Allan, ConfidenceIntervalsCoverTheTruthAboutTwoThirdsOfTheTime) {
  const double sigma = 1.0;
  int covered = 0, total = 0;
  for (std::uint32_t seed = 1; seed <= 300; ++seed) {
    std::mt19937 g(seed);
    std::normal_distribution<double> n(0, sigma);
    std::vector<double> y(600);
    for (auto& v : y) v = n(g);
    for (const auto& p : overlapping_adev(y, 1.0, {4, 32})) {
      const double truth = sigma / std::sqrt(p.tau_s);
      covered += p.lo <= truth && truth <= p.hi;
      ++total;
    }
  }
  EXPECT_NEAR(static_cast<double>(covered) / total, 0.683, 0.06);
}

TEST(Allan, RateRandomWalkIsNotTakenForAngleRandomWalk) {
  // A random walk of the rate (slope +1/2) after a short white segment: the
  // fit stops where the slope leaves -1/2.
  std::mt19937 g(12);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> y(8192);
  double walk = 0;
  for (auto& v : y) {
    walk += 0.02 * n(g);
    v = 0.5 * n(g) + walk;
  }
  const auto ad = overlapping_adev(y, 1.0);
  const auto arw = fit_arw(ad);
  ASSERT_TRUE(arw);
  EXPECT_LT(arw->tau_max_s, 200.0);
  EXPECT_NEAR(arw->arw / (0.5 / 60.0), 1.0, 0.15);
}

TEST(Allan, MatchesTheDefinitionOnASmallSeries) {
  // Hand-computed: y = 1, 3, 2, 6, 4 (tau0 = 1): x = 0, 1, 4, 6, 12, 16.
  // m = 1, 4 terms: (4-2+0)^2 + (6-8+1)^2 + (12-12+4)^2 + (16-24+6)^2 = 4 + 1 + 16 + 4 = 25 -> avar = 25 / (2 * 4) = 3.125.
  // m = 2, 2 terms: (12-8+0)^2 + (16-12+1)^2 = 16 + 25 = 41 -> avar = 41 / (2 * 2^2 * 2) = 2.5625.
  const auto ad = overlapping_adev({1, 3, 2, 6, 4}, 1.0, {1, 2});
  ASSERT_EQ(ad.size(), 2u);
  EXPECT_DOUBLE_EQ(ad[0].adev, std::sqrt(3.125));
  EXPECT_DOUBLE_EQ(ad[1].adev, std::sqrt(2.5625));
}

TEST(Allan, ArwRegionIsFoundBehindWhiteAngleNoise) {
  // White angle noise (slope -1) owns the short taus, white rate noise the long ones.
  std::mt19937 g(13);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> y(16384);
  double prev = 0;
  for (auto& v : y) {
    const double angle = 0.3 * n(g);  // crosses over to the white rate near tau = 100 s
    v = 0.05 * n(g) + (angle - prev);  // rate = white + derivative of white angle
    prev = angle;
  }
  const auto ad = overlapping_adev(y, 1.0);
  const auto arw = fit_arw(ad);
  ASSERT_TRUE(arw);
  EXPECT_GT(arw->tau_min_s, 100.0);
  EXPECT_NEAR(arw->arw / (0.05 / 60.0), 1.0, 0.3);
}

TEST(Allan, QuantizationNoiseFromTheSlopeMinusOneRegion) {
  // Rate = difference of white angle noise of rms q: adev = sqrt(3) q / tau.
  std::mt19937 g(14);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> y(8192);
  double prev = 0;
  for (auto& v : y) {
    const double angle = 0.4 * n(g);
    v = angle - prev;
    prev = angle;
  }
  const auto q = quantization_noise(overlapping_adev(y, 1.0));
  ASSERT_TRUE(q);
  EXPECT_NEAR(*q / 0.4, 1.0, 0.1);
  EXPECT_FALSE(quantization_noise(overlapping_adev(std::vector<double>(4096, 1.0), 1.0)));
}
