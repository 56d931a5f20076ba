// The physics of the simulator against theory and against an independent
// integration.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <vector>

#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"
#include "rlg/sim/units.hpp"
#include "rlg/sim/validation.hpp"
#include "sim_test_util.hpp"

using namespace rlg::sim;

namespace {

Scenario paper(double duration_s) {
  Scenario s = load_scenario("paper");
  s.duration_s = duration_s;
  return s;
}

/// Run a whole scenario; return its truth.
TruthCollector run(const Scenario& s, std::vector<double>* phase = nullptr, std::vector<std::int16_t>* codes = nullptr) {
  Simulator sim(s);
  TruthCollector truth;
  sim.set_truth_sink(&truth);
  const auto n = static_cast<std::size_t>(sim.total_samples());
  std::vector<std::int16_t> local;
  std::vector<std::int16_t>& buf = codes ? *codes : local;
  buf.assign(2 * n, 0);
  if (phase) {
    phase->assign(n, 0.0);
    sim.set_phase_probe(*phase);
  }
  sim.generate(buf);
  return truth;
}

/// Static input (no dither): psi' = W + W_L cos(psi). Mean beat rate from the
/// time between the first and last full turn of psi.
double mean_beat_rad_per_s(double w_over_wl) {
  Scenario s = paper(4.0);
  s.dither_peak_beat_hz = 0.0;
  s.noise_injection_percent = 0.0;
  s.sample_rate_hz = 100e3;
  s.input_kind = InputKind::Constant;
  const double wl = derive(s).lockin_beat_rad_per_s;
  const double K = derive(s).scale_factor_fringes_per_rad;
  s.constant_rate_deg_per_h = rad_per_s_to_deg_per_h(w_over_wl * wl / (kTwoPi * K));
  std::vector<double> psi;
  run(s, &psi);
  // Skip the first 0.5 s (a locked gyro settles), then time whole turns.
  const std::size_t start = 50000;
  const double p0 = psi[start];
  std::size_t first = 0, last = 0;
  double turns_first = 0, turns_last = 0;
  for (std::size_t i = start + 1; i < psi.size(); ++i) {
    // Turn boundaries half a turn away from the start, so a locked phase never flickers across one.
    const double a = std::floor((psi[i - 1] - p0) / kTwoPi + 0.5);
    const double b = std::floor((psi[i] - p0) / kTwoPi + 0.5);
    if (a != b) {
      if (first == 0) {
        first = i;
        turns_first = b;
      }
      last = i;
      turns_last = b;
    }
  }
  if (first == 0 || last == first) return (psi.back() - p0) / ((psi.size() - 1 - start) / s.sample_rate_hz);
  return (turns_last - turns_first) * kTwoPi / ((last - first) / s.sample_rate_hz);
}

}  // namespace

TEST(BeatPhysics, MeanBeatFollowsAdlersLawAboveLockIn) {
  const double wl = derive(paper(1)).lockin_beat_rad_per_s;
  for (double ratio : {1.2, 2.0, 5.0}) {
    const double expected = wl * std::sqrt(ratio * ratio - 1.0);
    const double measured = mean_beat_rad_per_s(ratio);
    EXPECT_NEAR(measured / expected, 1.0, 0.005) << "W/W_L = " << ratio;
  }
}

TEST(BeatPhysics, GyroLocksInsideTheZone) {
  const double wl = derive(paper(1)).lockin_beat_rad_per_s;
  for (double ratio : {0.3, 0.9}) {
    EXPECT_LT(std::fabs(mean_beat_rad_per_s(ratio)), 1e-3 * wl) << "W/W_L = " << ratio;
  }
}

TEST(BeatPhysics, MatchesAnIndependentRk4IntegrationOfTheBeatEquation) {
  // 20 ms of the paper gyro (14 crossings) integrated the plain way: RK4 on
  // psi' = W(t) + W_L cos(psi + phi_L) with a step 40x finer than the ADC.
  Scenario s = paper(0.02);
  s.lockin_phase_deg = 40.0;
  std::vector<double> psi;
  Simulator sim(s);
  TruthCollector truth;
  sim.set_truth_sink(&truth);
  const auto n = static_cast<std::size_t>(sim.total_samples());
  std::vector<std::int16_t> codes(2 * n);
  psi.resize(n);
  sim.set_phase_probe(psi);
  sim.generate(codes);

  Simulator ref_model(s);  // its closed-form W(t) only
  const double wl = ref_model.lockin_rad_per_s(0.0);
  const double pl = ref_model.lockin_phase_rad(0.0);
  const int sub = 40;
  const double h = 1.0 / (s.sample_rate_hz * sub);
  double y = ref_model.initial_phase_rad();
  double worst = 0;
  for (std::size_t i = 1; i < n; ++i) {
    for (int k = 0; k < sub; ++k) {
      const double t = ((i - 1) * sub + k) * h;
      auto f = [&](double tt, double yy) { return ref_model.unperturbed_beat_rate(tt) + wl * std::cos(yy + pl); };
      const double k1 = f(t, y);
      const double k2 = f(t + h / 2, y + h / 2 * k1);
      const double k3 = f(t + h / 2, y + h / 2 * k2);
      const double k4 = f(t + h, y + h * k3);
      y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    worst = std::max(worst, std::fabs((y - ref_model.initial_phase_rad()) - psi[i]));
  }
  // The crossings moved psi by ~0.3 rad in all; the two integrations agree far below that.
  EXPECT_LT(worst, 1e-7) << "rad";
  EXPECT_GE(truth.crossings.size(), 13u);
}

TEST(BeatPhysics, HalvingTheStepChangesPerSecondCountsByLessThan1e6Fringe) {
  Scenario a = paper(10.0);
  Scenario b = a;
  b.integrator_substeps = 2;
  const TruthCollector ta = run(a);
  const TruthCollector tb = run(b);
  ASSERT_EQ(ta.periods.size(), 10u);
  ASSERT_EQ(tb.periods.size(), 10u);
  double worst = 0;
  for (std::size_t i = 0; i < ta.periods.size(); ++i) {
    worst = std::max(worst, std::fabs(ta.periods[i].raw_fringes - tb.periods[i].raw_fringes));
  }
  EXPECT_LT(worst, 1e-6);
  RecordProperty("max_change_fringe", std::to_string(worst));
}

class StationaryPhase : public ::testing::TestWithParam<std::tuple<NoiseInjectionModel, double>> {};

TEST_P(StationaryPhase, PerCrossingErrorAgreesWithEq3) {
  Scenario s = paper(8.0);  // 5,744 crossings
  s.noise_model = std::get<0>(GetParam());
  s.lockin_phase_deg = std::get<1>(GetParam());
  Simulator sim(s);
  TruthCollector truth;
  sim.set_truth_sink(&truth);
  std::vector<std::int16_t> buf(2 * sim.total_samples());
  sim.generate(buf);
  const ValidationReport r = validate(sim, truth);
  EXPECT_GE(r.crossings_compared, 5000);
  EXPECT_GE(r.sp_correlation, 0.999);
  EXPECT_NEAR(r.sp_slope, 1.0, 0.01);
  // The sign convention has teeth: the other sign of pi/4 does not fit.
  double sxy = 0, sxx = 0, syy = 0;
  for (const auto& c : truth.crossings) {
    if (!std::isfinite(c.error_rad)) continue;
    CrossingTruth flipped = c;
    flipped.direction = -c.direction;
    const double p = stationary_phase_error_rad(flipped);
    sxy += p * c.error_rad;
    sxx += p * p;
    syy += c.error_rad * c.error_rad;
  }
  EXPECT_LT(std::fabs(sxy / std::sqrt(sxx * syy)), 0.1);
}

INSTANTIATE_TEST_SUITE_P(ModelsAndCouplingPhases, StationaryPhase,
                         ::testing::Combine(::testing::Values(NoiseInjectionModel::AngleEnvelope,
                                                              NoiseInjectionModel::RateEnvelope),
                                            ::testing::Values(0.0, 40.0)));

TEST(BeatPhysics, SampledBeatIsNotAliasedAt2MHz) {
  // Recover the phase from the two ADC channels sample by sample: it follows
  // the true beat phase without a single 2 pi slip only if no sample
  // advances the beat by pi or more.
  Scenario s = paper(0.2);
  std::vector<double> psi;
  std::vector<std::int16_t> codes;
  run(s, &psi, &codes);
  const double scale = std::ldexp(1.0, s.adc_bits - 1) / s.adc_full_scale_v;
  const double eps = s.quadrature_error_deg * kRadPerDeg;
  double unwrapped = 0, prev = 0, max_step = 0, offset = 0, max_dev = 0;
  for (std::size_t i = 0; i < psi.size(); ++i) {
    const double y1 = (codes[2 * i] / scale - s.ch1.offset_v) / s.ch1.amplitude_v;      // sin(psi_H1)
    const double y2 = (codes[2 * i + 1] / scale - s.ch2.offset_v) / s.ch2.amplitude_v;  // cos(psi_H1 + eps)
    const double ph = std::atan2(y1, (y2 + y1 * std::sin(eps)) / std::cos(eps));
    if (i == 0) {
      unwrapped = ph;
      offset = ph - psi[0];
    } else {
      const double step = std::remainder(ph - prev, kTwoPi);
      max_step = std::max(max_step, std::fabs(step));
      unwrapped += step;
    }
    prev = ph;
    // Deviation: photodiode lag (< 0.1 rad at 150 kHz and 2 MHz bandwidth) and noise.
    max_dev = std::max(max_dev, std::fabs(unwrapped - psi[i] - offset));
  }
  EXPECT_LT(max_step, 0.6);  // 150 kHz peak beat at 2 MHz: ~0.5 rad per sample at most
  EXPECT_LT(max_dev, 0.2);   // no slip over 0.2 s (about 19,000 fringes)
  double travelled = 0;
  for (std::size_t i = 1; i < psi.size(); ++i) travelled += std::fabs(psi[i] - psi[i - 1]);
  EXPECT_GT(travelled / kTwoPi, 15000.0);  // the test did see the dither beat
}

TEST(BeatPhysics, SameSeedSameBytesWhateverTheBlockSizes) {
  Scenario s = paper(0.05);
  auto make = [&](std::size_t block, std::uint64_t seed) {
    Scenario t = s;
    t.seed = seed;
    Simulator sim(t);
    std::vector<std::int16_t> all;
    std::vector<std::int16_t> buf(2 * block);
    for (std::int64_t done = 0; done < sim.total_samples(); done += static_cast<std::int64_t>(block)) {
      sim.generate(buf);
      all.insert(all.end(), buf.begin(), buf.end());
    }
    all.resize(static_cast<std::size_t>(2 * sim.total_samples()));
    return all;
  };
  const auto a = make(4096, 1);
  EXPECT_EQ(a, make(1, 1));
  EXPECT_EQ(a, make(777, 1));
  EXPECT_EQ(a, make(100000, 1));
  EXPECT_NE(a, make(4096, 2));
}

TEST(BeatPhysics, PipelinedSimulatorGivesTheSameBytesAndTruth) {
  // The integration in a worker thread, the readout in the caller's: the same
  // capture bytes and the same truth, event for event, as the plain
  // simulator, for any block sizes (with intrinsic and ADC noise on, so both
  // random streams are exercised; several chunks of 2048 samples).
  Scenario s = paper(0.4);
  s.intrinsic_arw_deg_per_rt_h = 3e-4;
  auto make = [&](bool pipelined, std::size_t block, TruthCollector& truth) {
    Simulator sim(s, SimulatorOptions{.pipelined = pipelined});
    sim.set_truth_sink(&truth);
    std::vector<std::int16_t> all;
    std::vector<std::int16_t> buf(2 * block);
    for (std::int64_t done = 0; done < sim.total_samples(); done += static_cast<std::int64_t>(block)) {
      sim.generate(buf);
      all.insert(all.end(), buf.begin(), buf.end());
    }
    all.resize(static_cast<std::size_t>(2 * sim.total_samples()));
    EXPECT_EQ(sim.stats().samples, static_cast<std::int64_t>((sim.total_samples() + block - 1) / block * block));
    return all;
  };
  // (The truth is compared with the plain simulator read in the same blocks:
  // both integrate the chunk a read past the duration reaches.)
  TruthCollector t0, t1, t2, t3;
  const auto a = make(false, 4096, t0);
  const auto b = make(true, 4096, t1);
  const auto c = make(true, 333, t2);
  const auto d = make(false, 333, t3);
  ASSERT_EQ(a.size(), 2U * 800000U);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  EXPECT_EQ(a, d);
  ASSERT_EQ(t3.crossings.size(), t2.crossings.size());
  for (std::size_t i = 0; i < t2.crossings.size(); ++i) EXPECT_EQ(t3.crossings[i].time_s, t2.crossings[i].time_s);
  ASSERT_GT(t0.crossings.size(), 250U);
  ASSERT_EQ(t0.crossings.size(), t1.crossings.size());
  for (std::size_t i = 0; i < t0.crossings.size(); ++i) {
    EXPECT_EQ(t0.crossings[i].time_s, t1.crossings[i].time_s);
    const bool both_nan = std::isnan(t0.crossings[i].error_rad) && std::isnan(t1.crossings[i].error_rad);
    if (!both_nan) {
      EXPECT_EQ(t0.crossings[i].error_rad, t1.crossings[i].error_rad);
    }
  }
  ASSERT_EQ(t0.periods.size(), t1.periods.size());
  for (std::size_t i = 0; i < t0.periods.size(); ++i) EXPECT_EQ(t0.periods[i].raw_fringes, t1.periods[i].raw_fringes);
  // The probe needs the integration's data: refused when pipelined.
  Simulator sim(s, SimulatorOptions{.pipelined = true});
  std::vector<double> probe(100);
  EXPECT_THROW(sim.set_phase_probe(probe), std::logic_error);
}

TEST(BeatPhysics, IntrinsicWhiteRateNoiseGivesItsAngleRandomWalk) {
  // No lock-in: the only random walk left is the intrinsic one.
  Scenario s = load_scenario("paper-noisy");
  s.duration_s = 400;
  s.lockin_deg_per_h = 0;
  s.sample_rate_hz = 500e3;
  s.dither_peak_beat_hz = 100e3;
  s.ch1.noise_v_rms = s.ch2.noise_v_rms = 0;
  const ValidationReport r = test_util::run_and_validate(s);
  EXPECT_NEAR(r.arw_deg_rt_h / 3.0e-4, 1.0, 0.12) << r.arw_deg_rt_h;
}

TEST(BeatPhysics, RateProfileInputIsIntegratedExactly) {
  // Input ramps from 0 to 1000 deg/h over 4 s, then holds: each period's
  // input count is K times the exact integral, and the counts identity holds.
  const auto dir = std::filesystem::temp_directory_path() / "rlg_profile_run";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "ramp.csv") << "time_s,rate_deg_per_h\n0,0\n4,1000\n";
  std::filesystem::path base;
  nlohmann::json doc = scenario_document("paper", &base);
  doc["input"] = {{"kind", "profile"}, {"file", "ramp.csv"}};
  doc["duration_s"] = 6;
  const Scenario s = parse_scenario(doc, dir);
  const TruthCollector truth = run(s);
  ASSERT_EQ(truth.periods.size(), 6u);
  const double K = derive(s).scale_factor_fringes_per_rad;
  auto angle_deg_h_s = [](double t) { return t <= 4 ? 125.0 * t * t : 2000.0 + 1000.0 * (t - 4); };  // int rate dt
  for (const auto& p : truth.periods) {
    const double expected = K * (angle_deg_h_s(p.t_end_s) - angle_deg_h_s(p.t_end_s - 1)) * kRadPerDeg / 3600.0;
    EXPECT_NEAR(p.input_fringes, expected, 1e-9) << p.index;
  }
  // 1000 deg/h is 0.66 fringe/s of input on this gyro.
  EXPECT_NEAR(truth.periods.back().input_fringes, K * 1000 * kRadPerDeg / 3600, 1e-9);
  const ValidationReport r = validate(Simulator(s), truth);
  EXPECT_EQ(r.identity_periods, 6);
}

TEST(BeatPhysics, LockInDriftFollowsItsRampAndCrossingsStillMatchEq3) {
  Scenario s = paper(8.0);
  s.lockin_drift_percent = 30.0;
  s.lockin_phase_drift_deg = 30.0;
  Simulator sim(s);
  TruthCollector truth;
  sim.set_truth_sink(&truth);
  std::vector<std::int16_t> buf(2 * sim.total_samples());
  sim.generate(buf);
  const double wl0 = derive(s).lockin_beat_rad_per_s;
  ASSERT_GT(truth.crossings.size(), 5000u);
  const auto& last = truth.crossings.back();
  // Magnitude ramps linearly (piecewise constant per 1 ms chunk).
  EXPECT_NEAR(last.lockin_rad_per_s / wl0, 1.0 + 0.3 * last.time_s / 8.0, 2e-4);
  const ValidationReport r = validate(sim, truth);
  EXPECT_GE(r.sp_correlation, 0.999);
  EXPECT_NEAR(r.sp_slope, 1.0, 0.01);
}

namespace {

/// A static beat (no dither, no lock-in, no noise) at `beat_hz`; returns the
/// ADC codes of channel 1 over 10 ms.
std::vector<double> static_beat_ch1(double beat_hz, double bandwidth_hz, std::vector<double>* psi) {
  Scenario s = paper(0.01);
  s.dither_peak_beat_hz = 0.0;
  s.noise_injection_percent = 0.0;
  s.lockin_deg_per_h = 0.0;
  s.input_kind = InputKind::Constant;
  s.constant_rate_deg_per_h = rad_per_s_to_deg_per_h(beat_hz / derive(s).scale_factor_fringes_per_rad);
  s.ch1.noise_v_rms = s.ch2.noise_v_rms = 0.0;
  s.ch1.offset_v = 0.0;
  s.ch1.bandwidth_hz = bandwidth_hz;
  s.adc_bits = 16;
  Simulator sim(s);
  const auto n = static_cast<std::size_t>(sim.total_samples());
  std::vector<std::int16_t> codes(2 * n);
  psi->assign(n, 0.0);
  sim.set_phase_probe(*psi);
  sim.generate(codes);
  for (auto& p : *psi) p += sim.initial_phase_rad();  // the probe gives psi - psi(0)
  std::vector<double> y;
  for (std::size_t i = 0; i < codes.size() / 2; ++i) y.push_back(codes[2 * i] / 32768.0 / s.ch1.amplitude_v);
  return y;
}

}  // namespace

TEST(Readout, PhotodiodeBandwidthIsAFirstOrderLowPass) {
  // 150 kHz beat through a 300 kHz first-order stage: gain 1/sqrt(1 + 0.25), lag atan(0.5).
  std::vector<double> psi;
  const std::vector<double> y = static_beat_ch1(150e3, 300e3, &psi);
  const Scenario s = paper(0.01);
  const double beta = (s.lockin_phase_deg + s.offset_angle_deg) * kRadPerDeg;
  // Project onto sin/cos of the true readout phase: y = g sin(psi_H1 - lag).
  double ss = 0, sc = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    ss += y[i] * std::sin(psi[i] + beta);
    sc += y[i] * std::cos(psi[i] + beta);
  }
  const double n = static_cast<double>(y.size()) / 2.0;
  const double gain = std::hypot(ss, sc) / n;
  const double lag = std::atan2(-sc, ss);
  EXPECT_NEAR(gain, 1.0 / std::sqrt(1.25), 2e-4);
  EXPECT_NEAR(lag, std::atan(0.5), 2e-4);
}

TEST(Readout, AdcClipsAtItsRailsAndCountsIt) {
  Scenario s = paper(0.05);
  s.ch1.amplitude_v = 1.2;  // beyond the +-1 V input range
  std::vector<std::int16_t> codes;
  Simulator sim(s);
  codes.resize(2 * sim.total_samples());
  sim.generate(codes);
  int at_top = 0, at_bottom = 0, ch2_rail = 0;
  for (std::size_t i = 0; i < codes.size(); i += 2) {
    at_top += codes[i] == 8191;
    at_bottom += codes[i] == -8192;
    ch2_rail += codes[i + 1] == 8191 || codes[i + 1] == -8192;
    ASSERT_LE(codes[i], 8191);
    ASSERT_GE(codes[i], -8192);
  }
  EXPECT_GT(at_top, 1000);
  EXPECT_GT(at_bottom, 1000);
  EXPECT_EQ(ch2_rail, 0);
  EXPECT_EQ(sim.stats().clipped_samples, at_top + at_bottom);
}

// The truth's intrinsic_fringes is the intrinsic noise's own phase: without
// lock-in it is all the case angle holds besides the input (to the
// integration's rounding), and its increments have the white rate noise's
// variance D T per period (D = (2 pi K ARW)^2).
TEST(BeatPhysics, TruthIntrinsicFringesIsTheIntrinsicNoisePhase) {
  Scenario s = load_scenario("paper-noisy");
  s.duration_s = 4;
  s.truth_period_s = 0.01;
  s.lockin_deg_per_h = 0;
  s.sample_rate_hz = 500e3;
  s.dither_peak_beat_hz = 100e3;
  s.ch1.noise_v_rms = s.ch2.noise_v_rms = 0;
  const TruthCollector truth = run(s);
  ASSERT_GT(truth.periods.size(), 300u);
  const double D = std::pow(derive(s).intrinsic_beat_rad_per_rt_s, 2);
  double worst = 0, ss = 0;
  for (const auto& p : truth.periods) {
    worst = std::max(worst, std::fabs(p.dither_free_fringes - p.input_fringes - p.intrinsic_fringes));
    ss += p.intrinsic_fringes * p.intrinsic_fringes;
  }
  const double rms = std::sqrt(ss / static_cast<double>(truth.periods.size()));
  const double expected = std::sqrt(D * s.truth_period_s) / kTwoPi;
  EXPECT_LT(worst, 1e-3 * expected) << "fringes";
  EXPECT_NEAR(rms / expected, 1.0, 0.12);
  // Without intrinsic noise the field is zero.
  s.intrinsic_arw_deg_per_rt_h = 0;
  s.duration_s = 0.5;
  for (const auto& p : run(s).periods) ASSERT_EQ(p.intrinsic_fringes, 0.0);
}
