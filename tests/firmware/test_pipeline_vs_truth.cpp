// The firmware pipeline on the simulator's stream, against the simulator's
// truth: crossings, psi'', phase, Y/Z, X, and the fault flags.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "fw_sim_harness.hpp"
#include "rlg/sim/scenario.hpp"

using namespace rlg;

namespace {

constexpr double kTwoPi = 6.283185307179586;

struct Variant {
  std::string name;
  void (*apply)(sim::Scenario&);
};

sim::Scenario paper(double duration_s) {
  sim::Scenario s = sim::load_scenario("paper");
  s.duration_s = duration_s;
  return s;
}

double rate_for_beat_deg_per_h(const sim::Scenario& s, double beat_hz) {
  return sim::rad_per_s_to_deg_per_h(beat_hz / sim::derive(s).scale_factor_fringes_per_rad);
}

const std::vector<Variant>& variants() {
  static const std::vector<Variant> v = {
      {"paper", [](sim::Scenario&) {}},
      {"rate_envelope", [](sim::Scenario& s) { s.noise_model = sim::NoiseInjectionModel::RateEnvelope; }},
      {"adc12", [](sim::Scenario& s) { s.adc_bits = 12; }},
      {"quad2deg", [](sim::Scenario& s) { s.quadrature_error_deg = 2.0; }},
      {"bandwidth300k", [](sim::Scenario& s) { s.ch1.bandwidth_hz = s.ch2.bandwidth_hz = 300e3; }},
      {"bandwidth_mismatch", [](sim::Scenario& s) { s.ch1.bandwidth_hz = 300e3; s.ch2.bandwidth_hz = 250e3; }},
      {"fs1MHz", [](sim::Scenario& s) { s.sample_rate_hz = 1e6; }},
      {"near_bias", [](sim::Scenario& s) {
         s.input_kind = sim::InputKind::Constant;
         // Half the dither bias. Beyond ~60 % the crossings move into the
         // windows where noise injection changes the dither amplitude, and
         // the harmonic-dither assumption (angle = -psi''/w^2) no longer holds.
         s.constant_rate_deg_per_h = rate_for_beat_deg_per_h(s, 0.5 * 150e3);
       }},
  };
  return v;
}

class PipelineVsTruth : public ::testing::TestWithParam<std::size_t> {};

}  // namespace

TEST_P(PipelineVsTruth, CrossingsPsiDdPhaseXYZ) {
  const Variant& v = variants()[GetParam()];
  sim::Scenario s = paper(12.0);
  v.apply(s);
  const auto cfg = test::config_for(s);
  const auto h = test::run_firmware(s, cfg);
  ASSERT_EQ(h.init_status, fw::Status::Ok);
  std::size_t unmatched_fw = 0, unmatched_truth = 0;
  const auto m = test::match(h, &unmatched_fw, &unmatched_truth);
  // Every crossing after the front end's start-up (0.26 s at 2 MHz, 0.52 s at 1 MHz) is found; none invented.
  std::size_t startup = 0;
  for (const auto& c : h.truth_crossings) startup += c.time_s < 0.6 ? 1 : 0;
  EXPECT_EQ(unmatched_fw, 0u) << v.name;
  EXPECT_LE(unmatched_truth, startup) << v.name;
  std::size_t late_missed = 0;
  {
    std::size_t k = 0;
    for (const auto& c : h.truth_crossings) {
      if (c.time_s < 0.6 || c.time_s > s.duration_s - 0.01) continue;
      while (k < m.size() && m[k].truth->time_s < c.time_s) ++k;
      if (k >= m.size() || m[k].truth != &c) ++late_missed;
    }
  }
  EXPECT_EQ(late_missed, 0u) << v.name;

  double st = 0, sdd = 0, sph = 0, mph = 0;
  for (const auto& x : m) {
    const double t = x.fw->t0_q16 / 65536.0 / h.fs;
    st += std::pow((t - x.truth->time_s) * h.fs, 2);
    const double dd = kTwoPi * (static_cast<double>(x.fw->dd_q48) / 281474976710656.0) * h.fs * h.fs;
    sdd += std::pow(dd / x.truth->psi_dd_rad_per_s2 - 1.0, 2);
    mph += std::remainder(x.fw->phase_q32 / 4294967296.0 * kTwoPi - x.truth->psi_h1_rad, kTwoPi);
    EXPECT_EQ(x.fw->direction, x.truth->direction);
  }
  const double n = static_cast<double>(m.size());
  mph /= n;
  for (const auto& x : m) {
    sph += std::pow(std::remainder(x.fw->phase_q32 / 4294967296.0 * kTwoPi - x.truth->psi_h1_rad, kTwoPi) - mph, 2);
  }
  const double rms_t = std::sqrt(st / n), rms_dd = std::sqrt(sdd / n), rms_ph = std::sqrt(sph / n);
  RecordProperty("timing_rms_samples", std::to_string(rms_t));
  RecordProperty("psi_dd_rms_relative", std::to_string(rms_dd));
  RecordProperty("phase_rms_rad", std::to_string(rms_ph));
  std::printf("[%s] crossings %zu, t0 %.3f samples rms, psi'' %.2e rms, phase %.2e rad rms (mean %.1e)\n", v.name.c_str(),
              m.size(), rms_t, rms_dd, rms_ph, mph);
  // The zero-rate instant: the unperturbed W = 0 instant of the truth, while
  // the phase's own extreme moves with the lock-in term by up to W_L / psi'' (~0.3 sample).
  // The photodiode stage delays the signal by 1/(2 pi B): the instant moves by that.
  const double delay = s.sample_rate_hz / (6.283185307179586 * std::min(s.ch1.bandwidth_hz, s.ch2.bandwidth_hz));
  EXPECT_LT(rms_t, 0.5 + delay) << v.name;
  EXPECT_LT(rms_dd, 1e-3) << v.name;  // the bound: 0.1 %
  if (s.adc_bits == 14 && s.sample_rate_hz == 2e6) {
    EXPECT_LT(rms_ph, 1e-3) << v.name;
  }
  // The mean phase offset is what the photodiode bandwidth delays (lag at zero rate is zero).
  EXPECT_LT(std::fabs(mph), 2e-3) << v.name;

  // Y and Z per second against P1, P2 built from the truth, with the same sign convention.
  std::vector<double> ty, tz, fy, fz, tx, fx;
  std::size_t ci = 0;
  for (const auto& r : h.records) {
    const std::size_t p = static_cast<std::size_t>(r.end_sample / static_cast<std::uint64_t>(h.fs)) - 1;
    if (p >= h.truth_periods.size() || r.status != 0) continue;
    const double t_end = h.truth_periods[p].t_end_s, t_start = t_end - 1.0;
    double y = 0, z = 0;
    while (ci < h.truth_crossings.size() && h.truth_crossings[ci].time_s <= t_end) {
      const auto& c = h.truth_crossings[ci++];
      if (c.time_s <= t_start) continue;
      const double S = std::sqrt(kTwoPi / std::fabs(c.psi_dd_rad_per_s2)) * h.fs;
      const double s1 = std::sin(c.psi_h1_rad), s2 = std::cos(c.psi_h1_rad);
      if (c.direction < 0) { y += S * s1; z += S * s2; } else { y += S * s2; z -= S * s1; }
    }
    ty.push_back(y);
    tz.push_back(z);
    fy.push_back(r.y_q16 / 65536.0);
    fz.push_back(r.z_q16 / 65536.0);
    tx.push_back(4 * h.truth_periods[p].dither_free_fringes);
    fx.push_back(r.x_q24 / 16777216.0);
  }
  ASSERT_GE(ty.size(), 9u) << v.name;
  auto corr = [](const std::vector<double>& a, const std::vector<double>& b) {
    double ma = 0, mb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) { ma += a[i]; mb += b[i]; }
    ma /= a.size();
    mb /= b.size();
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      sab += (a[i] - ma) * (b[i] - mb);
      saa += (a[i] - ma) * (a[i] - ma);
      sbb += (b[i] - mb) * (b[i] - mb);
    }
    return sab / std::sqrt(saa * sbb);
  };
  const double cy = corr(ty, fy), cz = corr(tz, fz);
  double se = 0;
  for (std::size_t i = 0; i < tx.size(); ++i) se += (fx[i] - tx[i]) * (fx[i] - tx[i]);
  const double x_rms = std::sqrt(se / tx.size());
  std::printf("[%s] Y corr %.6f, Z corr %.6f, X - truth %.4f count rms over %zu s\n", v.name.c_str(), cy, cz, x_rms, tx.size());
  RecordProperty("x_rms_counts", std::to_string(x_rms));
  EXPECT_GE(cy, 0.999) << v.name;
  EXPECT_GE(cz, 0.999) << v.name;
  // 0.01 count at 14 bits and 2 MHz with matched channels. Looser where the
  // physics limits it: 12 bits, 1 MHz; a bandwidth mismatch between the
  // channels (a quadrature error that grows with the beat rate); half the
  // dither bias (the crossings move towards the noise-injection windows).
  const bool nominal = s.adc_bits == 14 && s.sample_rate_hz == 2e6 && s.ch1.bandwidth_hz == s.ch2.bandwidth_hz &&
                       s.input_kind != sim::InputKind::Constant;
  EXPECT_LT(x_rms, nominal ? 0.01 : 0.05) << v.name;
}

INSTANTIATE_TEST_SUITE_P(Variants, PipelineVsTruth, ::testing::Range<std::size_t>(0, 8),
                         [](const ::testing::TestParamInfo<std::size_t>& p) { return variants()[p.param].name; });

TEST(PipelineVsTruth, FirmwareP1P2TermsGiveEachCrossingsErrorWithThePapersAandB) {
  // Eq. 4-5 with our sign convention: over crossings, the error in beat phase
  // is a P1 + b P2 with a = W_L sin(beta + pi/4), b = W_L cos(beta + pi/4),
  // beta the offset angle (readout phase minus lock-in phase). Here each
  // crossing's own term (its part of P1, P2) must predict its error.
  sim::Scenario s = paper(6.0);
  const auto h = test::run_firmware(s, test::config_for(s));
  const auto m = test::match(h, nullptr, nullptr);
  const double beta = s.offset_angle_deg * M_PI / 180.0;
  const double wl = h.derived.lockin_beat_rad_per_s;
  const double a = wl * std::sin(beta + M_PI / 4), b = wl * std::cos(beta + M_PI / 4);
  double sxy = 0, sxx = 0, syy = 0, sxe = 0;
  int n = 0;
  for (const auto& x : m) {
    if (!std::isfinite(x.truth->error_rad)) continue;
    // P terms are in samples: divide by fs for seconds.
    const double pred = (a * x.fw->p1_q16 + b * x.fw->p2_q16) / 65536.0 / h.fs;
    const double e = x.truth->error_rad;
    sxy += pred * e;
    sxx += pred * pred;
    syy += e * e;
    sxe += (e - pred) * (e - pred);
    ++n;
  }
  ASSERT_GT(n, 4000);
  const double corr = sxy / std::sqrt(sxx * syy);
  const double slope = sxy / sxx;
  std::printf("per-crossing error vs a P1 + b P2 from the firmware: correlation %.6f, slope %.5f, residual %.2e rad rms\n",
              corr, slope, std::sqrt(sxe / n));
  EXPECT_GE(corr, 0.999);
  EXPECT_NEAR(slope, 1.0, 0.01);
}
