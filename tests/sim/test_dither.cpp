#include <gtest/gtest.h>

#include <cmath>

#include "rlg/sim/physics.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/units.hpp"

using namespace rlg::sim;

namespace {

Scenario with_model(NoiseInjectionModel m, double sigma_percent = 3.0) {
  Scenario s = load_scenario("paper");
  s.noise_model = m;
  s.noise_injection_percent = sigma_percent;
  return s;
}

class DitherModels : public ::testing::TestWithParam<NoiseInjectionModel> {};

}  // namespace

TEST_P(DitherModels, RateAndAccelerationAreTheDerivativesOfTheAngle) {
  const Scenario s = with_model(GetParam(), 10.0);  // large steps make errors visible
  const double a0 = derive(s).dither_amplitude_rad;
  DitherModel m(s, a0);
  const double w = kTwoPi * s.dither_frequency_hz;
  const double h = 3e-8;
  double worst_rate = 0, worst_acc = 0;
  for (int i = 1; i < 20000; ++i) {
    const double t = i * 1.3e-6 + 0.01;  // many points in and out of the windows
    const auto p = m.at_time(t + h);
    const auto c = m.at_time(t);
    const auto q = m.at_time(t - h);
    const double rate_fd = (p.angle_rad - q.angle_rad) / (2 * h);
    const double acc_fd = (p.rate_rad_per_s - q.rate_rad_per_s) / (2 * h);
    worst_rate = std::max(worst_rate, std::fabs(rate_fd - c.rate_rad_per_s) / (a0 * w));
    worst_acc = std::max(worst_acc, std::fabs(acc_fd - c.accel_rad_per_s2) / (a0 * w * w));
  }
  EXPECT_LT(worst_rate, 1e-6);
  EXPECT_LT(worst_acc, 1e-4);
}

TEST_P(DitherModels, RateIsContinuousAtTheWindowEdges) {
  const Scenario s = with_model(GetParam(), 10.0);
  const double a0 = derive(s).dither_amplitude_rad;
  DitherModel m(s, a0);
  const double w = kTwoPi * s.dither_frequency_hz;
  double worst_rate = 0, worst_angle = 0;
  for (std::int64_t k = 1; k < 200; ++k) {
    for (double edge : {-kPi / 4, kPi / 4}) {
      const double eps = 1e-9;
      const auto a = m.eval(k, edge - eps, std::sin(edge - eps), std::cos(edge - eps));
      const auto b = m.eval(k, edge + eps, std::sin(edge + eps), std::cos(edge + eps));
      worst_rate = std::max(worst_rate, std::fabs(a.rate_rad_per_s - b.rate_rad_per_s) / (a0 * w));
      worst_angle = std::max(worst_angle, std::fabs(a.angle_rad - b.angle_rad) / a0);
    }
    // Consecutive half cycles meet at the turnaround (x = pi/2 of k, -pi/2 of k+1).
    const auto e = m.eval(k, kPi / 2, 1.0, 0.0);
    const auto f = m.eval(k + 1, -kPi / 2, -1.0, 0.0);
    worst_angle = std::max(worst_angle, std::fabs(e.angle_rad - f.angle_rad) / a0);
  }
  EXPECT_LT(worst_rate, 1e-7);
  EXPECT_LT(worst_angle, 1e-7);
}

TEST_P(DitherModels, AngleIsBoundedAndZeroMeanSoTheDitherAddsNoDrift) {
  const Scenario s = with_model(GetParam());
  const double a0 = derive(s).dither_amplitude_rad;
  DitherModel m(s, a0);
  double sum = 0, max_abs = 0, at_peaks = 0;
  const int n = 2000000;  // 100 s at 20 kHz
  for (int i = 0; i < n; ++i) {
    const auto d = m.at_time(i * 5e-5);
    sum += d.angle_rad;
    max_abs = std::max(max_abs, std::fabs(d.angle_rad));
  }
  DitherModel fresh(s, a0);  // amplitudes are drawn forward in time: a new model for the peaks
  for (int k = 1; k < 1000; ++k) at_peaks = std::max(at_peaks, std::fabs(fresh.eval(k, 0.0, 0.0, 1.0).angle_rad));
  EXPECT_LT(max_abs, 1.13 * a0);               // amplitudes are clipped to 1 +- 4 sigma
  EXPECT_GT(max_abs, 1.03 * a0);               // and they do vary (3 % sigma over 72,000 half cycles)
  EXPECT_LT(std::fabs(sum / n), 2e-3 * a0);    // no mean offset, so no drift of the case angle
  if (GetParam() == NoiseInjectionModel::AngleEnvelope) {
    EXPECT_EQ(at_peaks, 0.0);                  // angle envelope: exactly zero at the rate peaks
  } else {
    EXPECT_GT(at_peaks, 1e-3 * a0);            // rate envelope: not zero there
  }
}

TEST_P(DitherModels, AmplitudeVariesByTheNoiseInjectionSigma) {
  const Scenario s = with_model(GetParam());
  const double a0 = derive(s).dither_amplitude_rad;
  DitherModel m(s, a0);
  double s1 = 0, s2 = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double a = m.amplitude(k) / a0 - 1.0;
    s1 += a;
    s2 += a * a;
  }
  EXPECT_NEAR(std::sqrt(s2 / n - (s1 / n) * (s1 / n)), 0.03, 0.0015);
}

INSTANTIATE_TEST_SUITE_P(BothModels, DitherModels,
                         ::testing::Values(NoiseInjectionModel::AngleEnvelope, NoiseInjectionModel::RateEnvelope));

// A dither outage: the half cycles' amplitudes follow the ring-down from the
// outage's start and the build-up after its end (time constant tau), and
// the amplitudes outside it are the undisturbed ones (the same draws).
TEST(DitherOutage, AmplitudesRingDownAndBuildUpWithTheirTimeConstant) {
  Scenario s = with_model(NoiseInjectionModel::AngleEnvelope);
  const double a0 = derive(s).dither_amplitude_rad;
  DitherModel plain(s, a0);
  s.dither_outages = {DitherOutage{1.0, 0.3, 0.02}};
  DitherModel stopped(s, a0);
  const double f = s.dither_frequency_hz;
  double worst = 0;
  for (std::int64_t k = 0; k < static_cast<std::int64_t>(4 * f); ++k) {
    const double t = 0.5 * static_cast<double>(k) / f;  // rate peak k (dither phase 0 at t = 0)
    double e = 1.0;
    if (t >= 1.0 && t < 1.3) e = std::exp(-(t - 1.0) / 0.02);
    if (t >= 1.3) e = 1.0 - (1.0 - std::exp(-0.3 / 0.02)) * std::exp(-(t - 1.3) / 0.02);
    const double got = stopped.amplitude(k), want = plain.amplitude(k) * e;
    worst = std::max(worst, std::fabs(got - want) / a0);
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_LT(stopped.outage_envelope(1.29), 1e-6);  // stopped: e^-14.5
  EXPECT_NEAR(stopped.outage_envelope(1.3 + 0.02), 1.0 - std::exp(-1.0), 1e-6);
  EXPECT_EQ(stopped.outage_envelope(0.99), 1.0);
}
