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
    orientation_take_record(st, r, cal);
  }
  return st;
}

}  // namespace

TEST(OrientationCheck, MirrorImagesOfTheCalibrationAreReversedRotationsAreNot) {
  for (const double rate : {1.0, 100.0}) {
    const CompensationConfig cal = calibration(30);
    for (int k = 0; k < 8; ++k) {
      SCOPED_TRACE("rate " + std::to_string(rate) + ", image " + std::to_string(k));
      // One calibration-health window: an orientation verdict every
      // kMinPoints points and one fit verdict at its end.
      const int points = OrientationCheckState::kFitPoints;
      const OrientationCheckState st = feed(cal, k, rate, static_cast<int>(points * (rate >= 2 ? rate : 1)));
      EXPECT_TRUE(st.active);
      EXPECT_GE(st.verdicts, 3u);  // one per kMinPoints points, unless a set was too noisy to call
      EXPECT_EQ(st.fit_verdicts, 1u);
      EXPECT_EQ(st.reversed, k >= 4);
      // Every wiring but the calibration's own also fails to fit it: G is
      // wrong there, rotations included (they turn (a, b) by 90 degrees).
      EXPECT_EQ(orientation_status_bits(st), (k >= 4 ? status_bits::kOrientationReversed : 0u) |
                                                 (k != 0 ? status_bits::kCalibrationMismatch : 0u));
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
    orientation_take_record(st, r, cal);
  }
  EXPECT_EQ(st.points.sums.n, 0);
  EXPECT_EQ(st.fit.sums.n, 0);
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

// Calibration health on made-up records whose lock-in vector is the gyro's
// (a, b) while the calibration in force is scaled by 0.5 or 2, turned by 30
// deg, or the right one to 2 %: mismatch for the first three, never for the
// last; a verdict every 32 points (seconds), and none beyond the estimate's
// own error (a moving gyro).
TEST(OrientationCheck, ACalibrationThatDoesNotFitTheGyroIsAMismatch) {
  const CompensationConfig truth = calibration(30);
  const double a = static_cast<double>(truth.a_q40), b = static_cast<double>(truth.b_q40);
  auto scaled = [&](double f, double turn_deg) {
    CompensationConfig c = truth;
    const double t = turn_deg * 3.14159265358979323846 / 180;
    c.a_q40 = std::llround(f * (a * std::cos(t) + b * std::sin(t)));
    c.b_q40 = std::llround(f * (-a * std::sin(t) + b * std::cos(t)));
    return c;
  };
  struct Case {
    const char* name;
    CompensationConfig in_force;
    bool mismatch;
  };
  for (const double rate : {1.0, 100.0}) {
    for (const Case& c : {Case{"scaled by 0.5", scaled(0.5, 0), true}, Case{"scaled by 2", scaled(2, 0), true},
                          Case{"turned 30 deg", scaled(1, 30), true}, Case{"2 % large", scaled(1.02, 0), false},
                          Case{"turned 3 deg", scaled(1, 3), false}, Case{"right", truth, false}}) {
      SCOPED_TRACE(std::string(c.name) + ", " + std::to_string(rate));
      OrientationCheckState st;
      orientation_init(st, c.in_force, static_cast<std::uint32_t>(rate * 1000));
      std::mt19937 g(9);
      std::normal_distribution<double> n(0, 1);
      const double ta = a / 1099511627776.0, tb = b / 1099511627776.0;
      const double yz_sigma = 5000 / std::sqrt(rate);
      double last_e = 0;
      std::uint32_t flagged_from = 0;
      for (int i = 0; i < static_cast<int>(60 * rate); ++i) {
        const double y = yz_sigma * n(g), z = yz_sigma * n(g), e = 0.01 * n(g);
        const double x = 11.7 / rate + ta * y + tb * z + e - last_e;
        last_e = e;
        OutputRecord r{static_cast<std::uint32_t>(i), 0, std::llround(x * 16777216.0), std::llround(y * 65536.0),
                       std::llround(z * 65536.0), 0, 0, 1};
        orientation_take_record(st, r, c.in_force);
        if (st.mismatch && flagged_from == 0) flagged_from = static_cast<std::uint32_t>(i + 1);
      }
      EXPECT_GT(st.fit_verdicts, 0u);
      EXPECT_EQ(st.mismatch, c.mismatch);
      EXPECT_EQ((orientation_status_bits(st) & status_bits::kCalibrationMismatch) != 0, c.mismatch);
      if (c.mismatch) {
        EXPECT_LE(flagged_from, static_cast<std::uint32_t>((OrientationCheckState::kFitPoints + 1) * rate));  // a window of points, a second each
      } else {
        EXPECT_EQ(flagged_from, 0u);
      }
    }
  }
  // A moving gyro: the input swamps the estimate, whose own error is then
  // too large to call even a calibration twice too large a mismatch.
  OrientationCheckState st = feed(scaled(2, 0), 0, 1.0, 64, 5.0);
  EXPECT_EQ(st.fit_verdicts, 2u);
  EXPECT_FALSE(st.mismatch);
}
