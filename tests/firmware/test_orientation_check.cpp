// The orientation check on records made to order: X = input + a' Y + b' Z
// + noise, with (a', b') each of the eight images of the calibration's (a, b)
// that the channel wirings give. Reversed exactly for the mirror images;
// never for (a, b) or a rotation; no verdict from a moving gyro; blind (and
// silent) where a mirror image coincides with a rotation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rlg/fw/orientation_check.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg::fw;

namespace {

CompensationConfig calibration(double beta_deg) {
  const double k = 9e-5, g = (beta_deg + 45) * M_PI / 180;  // |(a, b)| ~ the paper gyro's
  CompensationConfig c;
  c.a_q40 = std::llround(k * std::sin(g) * 1099511627776.0);
  c.b_q40 = std::llround(k * std::cos(g) * 1099511627776.0);
  c.enabled = true;
  return c;
}

/// Feed `records` records at `rate_hz` whose lock-in vector is image `k` of
/// the calibration (0-3 rotations, 4-7 mirror images, the check's order);
/// `input_sigma` counts of input change per record (a moving gyro).
OrientationCheckState feed(const CompensationConfig& cal, int k, double rate_hz, int records, double input_sigma = 0,
                           double noise_counts = 0.01, std::uint32_t seed = 1) {
  OrientationCheckState st;
  orientation_init(st, cal, static_cast<std::uint32_t>(rate_hz * 1000));
  const double a = static_cast<double>(cal.a_q40) / 1099511627776.0, b = static_cast<double>(cal.b_q40) / 1099511627776.0;
  const double img[8][2] = {{a, b}, {b, -a}, {-a, -b}, {-b, a}, {b, a}, {-a, b}, {-b, -a}, {a, -b}};
  std::mt19937 g(seed);
  std::normal_distribution<double> n(0, 1);
  const double yz_sigma = 5000 / std::sqrt(rate_hz);  // sums of P terms: a random walk over the crossings
  double angle_noise = 0;  // X's noise is an angle difference (the turnaround sampling): it telescopes in sums
  for (int i = 0; i < records; ++i) {
    const double y = yz_sigma * n(g), z = yz_sigma * n(g);
    const double e = noise_counts * n(g);
    const double x = 11.7 / rate_hz + input_sigma * n(g) + img[k][0] * y + img[k][1] * z + e - angle_noise;
    angle_noise = e;
    OutputRecord r{static_cast<std::uint32_t>(i), 0, std::llround(x * 16777216.0), std::llround(y * 65536.0),
                   std::llround(z * 65536.0), 0, 0, 1};
    orientation_take_record(st, r);
  }
  return st;
}

}  // namespace

TEST(OrientationCheck, MirrorImagesOfTheCalibrationAreReversedRotationsAreNot) {
  for (const double rate : {1.0, 100.0}) {
    const CompensationConfig cal = calibration(30);
    for (int k = 0; k < 8; ++k) {
      SCOPED_TRACE("rate " + std::to_string(rate) + ", image " + std::to_string(k));
      const int points = OrientationCheckState::kMinPoints;
      const OrientationCheckState st = feed(cal, k, rate, static_cast<int>(points * (rate >= 2 ? rate : 1)));
      EXPECT_TRUE(st.active);
      EXPECT_EQ(st.verdicts, 1u);  // after kMinPoints seconds
      EXPECT_EQ(st.reversed, k >= 4);
      EXPECT_EQ(orientation_status_bits(st), k >= 4 ? status_bits::kOrientationReversed : 0u);
    }
  }
}

TEST(OrientationCheck, AMovingGyroGivesNoVerdictAndFlaggedSecondsAreLeftOut) {
  const CompensationConfig cal = calibration(30);
  // The input changing by 5 counts per second swamps the lock-in signature: no verdict in 64 s.
  OrientationCheckState st = feed(cal, 5, 1.0, 64, 5.0);
  EXPECT_EQ(st.verdicts, 0u);
  EXPECT_FALSE(st.reversed);
  EXPECT_GT(st.rel_error, OrientationCheckState::kMaxRelError);
  // Flagged records never enter: 16 flagged seconds make no point.
  orientation_init(st, cal, 1000);
  for (int i = 0; i < 16; ++i) {
    OutputRecord r{static_cast<std::uint32_t>(i), 0, 1 << 24, 1 << 28, -(1 << 28), 0, status_bits::kCounterSkip, 1};
    orientation_take_record(st, r);
  }
  EXPECT_EQ(st.points.n, 0);
  // No calibration: inactive.
  CompensationConfig none = cal;
  none.enabled = false;
  orientation_init(st, none, 1000);
  EXPECT_FALSE(st.active);
}

TEST(OrientationCheck, BlindWhereAMirrorImageIsARotation) {
  // beta = 0 (a = b): every mirror image is a rotation of (a, b); the check
  // cannot tell and never says reversed.
  const CompensationConfig cal = calibration(0);
  for (int k = 0; k < 8; ++k) {
    SCOPED_TRACE(k);
    const OrientationCheckState st = feed(cal, k, 1.0, 16);
    EXPECT_FALSE(st.reversed);
  }
  // ch2 inverted, (b, a), lies 2 beta from (a, b): told at beta = 12 deg
  // (24 deg apart), not at 8 deg (16 deg: under the 20 required).
  EXPECT_TRUE(feed(calibration(12), 4, 1.0, 8, 0, 0.001).reversed);
  EXPECT_FALSE(feed(calibration(12), 0, 1.0, 8, 0, 0.001).reversed);
  EXPECT_FALSE(feed(calibration(8), 4, 1.0, 8, 0, 0.001).reversed);
}
