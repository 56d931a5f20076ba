// Dynamic lock-in is detected and flagged (firmware/include/rlg/fw/dynamic_lockin.hpp):
// without noise injection a gyro whose input lies in a lock zone of the
// dither (W_L |J_n(W_d / w_d)| wide) has a frozen output; its records carry
// dynamic_lockin within 2 s, and no noise-injected gyro raises it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "disturbed_capture.hpp"
#include "fw_sim_harness.hpp"
#include "rlg/fw/dynamic_lockin.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg;
namespace sb = rlg::fw::status_bits;

namespace {

constexpr double kCounts = 16777216.0;
constexpr double kTwo32 = 4294967296.0;

/// Feed `n` crossings, alternating direction, whose phase moves by
/// `step(k)` fringes per cycle; the verdict after the last.
template <typename Step>
bool feed(fw::DynamicLockinState& st, int n, Step step) {
  double phase[2] = {0.25, 0.7};
  bool locked = false;
  for (int k = 0; k < n; ++k) {
    const int d = k % 2;
    phase[d] += step(k);
    locked = fw::dynamic_lockin_take(st, static_cast<fw::fringes_q32>(std::llround(phase[d] * kTwo32)), d ? +1 : -1);
  }
  return locked;
}

sim::Scenario frozen(double lockin_deg_per_h, double noise_percent, double seconds) {
  sim::Scenario s = sim::load_scenario("paper-noisy");
  s.lockin_deg_per_h = lockin_deg_per_h;
  s.noise_injection_percent = noise_percent;
  s.duration_s = seconds;
  return s;
}

}  // namespace

// The statistic on made-up crossings: a phase that repeats every cycle (to
// 1e-3 fringe of noise), or gains a whole fringe a cycle (the n = 1 zone),
// is locked; a steady drift of the input's 7.5e-3 fringe a cycle, or steps
// spread over the fringe (noise injection), are not; a verdict takes a few
// hundred crossings to form and to clear.
TEST(DynamicLockin, RepeatingCrossingPhasesAreLockedDriftingOrSpreadOnesAreNot) {
  std::mt19937 g(3);
  std::normal_distribution<double> jitter(0.0, 1e-3);
  std::uniform_real_distribution<double> spread(-0.5, 0.5);
  fw::DynamicLockinState st;
  fw::dynamic_lockin_init(st);
  EXPECT_FALSE(feed(st, 200, [&](int) { return jitter(g); }));  // too soon: the spread starts uniform
  EXPECT_TRUE(feed(st, 400, [&](int) { return jitter(g); }));
  EXPECT_TRUE(feed(st, 600, [&](int) { return 1.0 + jitter(g); }));   // a fringe a cycle: the n = 1 zone
  EXPECT_FALSE(feed(st, 600, [&](int) { return 7.5e-3 + jitter(g); }));  // Earth rate outside the zone
  fw::dynamic_lockin_init(st);
  for (int k = 0; k < 20; ++k) EXPECT_FALSE(feed(st, 1000, [&](int) { return spread(g); })) << k;
  // Noise injection as weak as 0.1 % of the amplitude (0.4 rad a half cycle): still spread.
  std::normal_distribution<double> weak(0.0, 0.42 / 6.283185307179586 * std::sqrt(2.0));
  for (int k = 0; k < 20; ++k) EXPECT_FALSE(feed(st, 1000, [&](int) { return 7.5e-3 + weak(g); })) << k;
}

// The sweep's frozen cells (paper-noisy, 300 and 400 deg/h, no noise
// injection): every record from 2 s on carries dynamic_lockin; X is frozen
// while G, with the calibration of the same gyro, still follows the input
// to first order (the per-crossing errors that freeze X are what Y and Z
// measure), to within 1e-3 of the input over the run.
TEST(DynamicLockin, TheFrozenCellsAreFlaggedWithinTwoSeconds) {
  for (const double lockin : {300.0, 400.0}) {
    for (const double rate : {1.0, 10.0}) {
      SCOPED_TRACE(lockin);
      SCOPED_TRACE(rate);
      sim::Scenario s = frozen(lockin, 0, 20);
      s.truth_period_s = 1.0 / rate;
      fw::PipelineConfig cfg = test::config_for(s, rate);
      cfg.compensation = test::truth_calibration(s);
      std::vector<sim::PeriodTruth> truth;
      const test::FirmwareRun run = test::run_capture(test::disturb(s, test::simulate(s, &truth), {}), cfg);
      std::size_t late = 0, unflagged_late = 0;
      double first = -1, x = 0, g = 0, in = 0;
      for (const auto& r : run.records) {
        const double t = static_cast<double>(r.end_sample) / s.sample_rate_hz;
        if ((r.status & sb::kDynamicLockin) != 0 && first < 0) first = t;
        if (t - 1.0 / rate < 2.0) continue;  // periods that begin in the first 2 s
        ++late;
        unflagged_late += (r.status & sb::kDynamicLockin) == 0;
        const auto k = static_cast<std::size_t>(std::llround(t * rate)) - 1;
        x += r.x_q24 / kCounts;
        g += r.g_q24 / kCounts;
        in += 4 * (truth[k].input_fringes + truth[k].intrinsic_fringes);
      }
      std::printf("  %3.0f deg/h, no noise injection, %2.0f records/s: dynamic_lockin from %.2f s; after 2 s %zu records, "
                  "%zu unflagged; X %.4f, G %.4f, truth %.4f counts (G / truth - 1 = %+.1e)\n",
                  lockin, rate, first, late, unflagged_late, x, g, in, g / in - 1);
      EXPECT_GT(late, static_cast<std::size_t>(15 * rate));
      EXPECT_EQ(unflagged_late, 0u);
      EXPECT_LT(std::fabs(x), 0.01 * in);            // frozen
      EXPECT_LT(std::fabs(g / in - 1), 1e-3);        // G follows to first order
    }
  }
}

// A gyro without noise injection (300 deg/h of lock-in) whose input is
// ramped through the zone around zero (-30 to +30 deg/h and back over 40 s;
// the zone is W_L |J_0(418)| = 8.3 deg/h either side): the records whose X
// is frozen are flagged from 2 s after X froze, and the records that follow
// the input are not.
TEST(DynamicLockin, ARampIntoAndOutOfTheZoneIsFlaggedInsideItOnly) {
  sim::Scenario s = frozen(300, 0, 40);
  s.truth_period_s = 0.1;
  s.input_kind = sim::InputKind::Profile;
  s.profile = {{0, -30}, {20, 30}, {40, -30}};
  s.profile_file = "ramp.csv";  // in memory: the simulator reads s.profile
  const double zone_deg_per_h = 300.0 * std::fabs(std::cyl_bessel_j(0.0, 150e3 / 359.0));
  fw::PipelineConfig cfg = test::config_for(s, 10.0);
  std::vector<sim::PeriodTruth> truth;
  const test::FirmwareRun run = test::run_capture(test::disturb(s, test::simulate(s, &truth), {}), cfg);
  double frozen_since = -1, zone_in = 1e9, zone_out = -1;
  std::size_t frozen_records = 0, missed = 0, following = 0, false_alarms = 0;
  for (const auto& r : run.records) {
    const double t = static_cast<double>(r.end_sample) / s.sample_rate_hz;
    const auto k = static_cast<std::size_t>(std::llround(t * 10)) - 1;
    const double input = 4 * truth[k].input_fringes, x = r.x_q24 / kCounts;
    const bool is_frozen = std::fabs(x) < 0.1 && std::fabs(input) > 0.3;
    const bool flagged = (r.status & sb::kDynamicLockin) != 0;
    const double rate_deg_per_h = input * 10 * sim::derive(s).fringe_arcsec / 4;  // counts per 0.1 s -> arcsec/s = deg/h
    if (is_frozen) {
      if (frozen_since < 0) frozen_since = t;
      zone_in = std::min(zone_in, std::fabs(rate_deg_per_h));
      zone_out = std::max(zone_out, std::fabs(rate_deg_per_h));
      ++frozen_records;
      if (t - frozen_since > 2.0 && !flagged) ++missed;
    } else {
      frozen_since = -1;
    }
    if (std::fabs(x - input) < 0.2 * std::fabs(input) && std::fabs(input) > 1.0) {
      ++following;
      false_alarms += flagged;
    }
  }
  std::printf("  ramp through the zone: %zu records frozen (|input| up to %.1f deg/h; W_L |J0| = %.1f deg/h), %zu of them "
              "unflagged 2 s on; %zu records following the input, %zu flagged\n",
              frozen_records, zone_out, zone_deg_per_h, missed, following, false_alarms);
  EXPECT_GT(frozen_records, 50u);
  EXPECT_NEAR(zone_out, zone_deg_per_h, 0.25 * zone_deg_per_h);  // the zone is where the physics puts it
  EXPECT_EQ(missed, 0u);
  EXPECT_GT(following, 100u);
  EXPECT_EQ(false_alarms, 0u);
}

// No false alarm where noise injection works: the lock-in x noise slice's
// noise-injected cells (1 % and 3 % at 109, 300 and 400 deg/h) and the input
// rate slice (up to 0.6 of the dither bias, where crossings are analysed),
// 20 s each, not one record flagged dynamic_lockin.
TEST(DynamicLockin, NoNoiseInjectedGyroRaisesIt) {
  std::size_t records = 0, flagged = 0;
  for (const double lockin : {109.0, 300.0, 400.0}) {
    for (const double noise : {1.0, 3.0}) {
      const test::FirmwareRun run = test::run_capture(
          test::disturb(frozen(lockin, noise, 20), test::simulate(frozen(lockin, noise, 20)), {}),
          test::config_for(frozen(lockin, noise, 20), 10.0));
      for (const auto& r : run.records) flagged += (r.status & sb::kDynamicLockin) != 0;
      records += run.records.size();
    }
  }
  for (const double over_bias : {0.1, 0.3, 0.5, 0.6}) {
    sim::Scenario s = frozen(109, 3, 20);
    s.input_kind = sim::InputKind::Constant;
    s.constant_rate_deg_per_h = sim::rad_per_s_to_deg_per_h(over_bias * 150e3 / sim::derive(s).scale_factor_fringes_per_rad);
    const test::FirmwareRun run = test::run_capture(test::disturb(s, test::simulate(s), {}), test::config_for(s, 10.0));
    for (const auto& r : run.records) flagged += (r.status & sb::kDynamicLockin) != 0;
    records += run.records.size();
  }
  std::printf("  noise-injected cells: %zu records, %zu flagged dynamic_lockin\n", records, flagged);
  EXPECT_GT(records, 1900u);
  EXPECT_EQ(flagged, 0u);
}

// Calibration inside the frozen state: the on-device estimator takes only
// unflagged records, so it never solves (every record says estimating) and
// G stays X; rlg-calib's refusal is tested with the tools
// (tests/host_tools/test_calibration.cpp).
TEST(DynamicLockin, TheOnDeviceEstimatorNeverSolvesInTheFrozenState) {
  const sim::Scenario s = frozen(300, 0, 12);
  fw::PipelineConfig cfg = test::config_for(s, 10.0);
  cfg.estimator.enabled = true;
  cfg.estimator.sub_windows = 4;
  cfg.estimator.sub_records = 10;
  const test::FirmwareRun run = test::run_capture(test::disturb(s, test::simulate(s), {}), cfg);
  std::size_t late = 0, estimating = 0;
  for (const auto& r : run.records) {
    if (r.end_sample < 3 * s.sample_rate_hz) continue;
    ++late;
    estimating += (r.status & sb::kEstimating) != 0 && r.g_q24 == r.x_q24;
  }
  EXPECT_GT(late, 80u);
  EXPECT_EQ(estimating, late);
}
