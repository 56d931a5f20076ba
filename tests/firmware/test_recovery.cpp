// Recovery is flagged: after any disturbance (a clip, a dead channel, the
// dither stopping and starting again) the records stay flagged until every
// estimate the disturbance touched is right again, and at start-up until the
// estimates have converged. Judged against the undisturbed run and the
// simulator's truth, not against a figure of our own: no unflagged record
// may be further from them than 3x the undisturbed record-to-record scatter.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "disturbed_capture.hpp"
#include "fw_sim_harness.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg;
using test::Fault;

namespace {

constexpr double kCounts = 16777216.0;  // Q.24

/// std of G_i - G_{i-1} over consecutive unflagged records (1 s on, past
/// the start-up): the record-to-record scatter.
double record_scatter(const std::vector<fw::OutputRecord>& r, double fs) {
  double s = 0;
  int n = 0;
  for (std::size_t i = 1; i < r.size(); ++i) {
    if (r[i].status != 0 || r[i - 1].status != 0 || r[i].end_sample < fs) continue;
    const double d = (r[i].g_q24 - r[i - 1].g_q24) / kCounts;
    s += d * d;
    ++n;
  }
  return n > 1 ? std::sqrt(s / n) : 0.0;
}

/// The truth of each record's G: the input angle increment over its period
/// (plus the intrinsic noise's), in counts. The scenario's truth period must
/// be the output period.
double truth_g(const fw::OutputRecord& r, const std::vector<sim::PeriodTruth>& truth, double fs, double rate) {
  const auto k = static_cast<std::size_t>(std::llround(static_cast<double>(r.end_sample) / fs * rate)) - 1;
  return k < truth.size() ? 4 * (truth[k].input_fringes + truth[k].intrinsic_fringes) : NAN;
}

struct Case {
  std::string name;
  std::vector<Fault> faults;
};

std::vector<Case> sample_faults(double t0) {
  std::vector<Case> c;
  for (int ch : {1, 2}) {
    for (double ms : {1.0, 10.0, 100.0}) {
      c.push_back({"ch" + std::to_string(ch) + " at the rail " + std::to_string(static_cast<int>(ms)) + " ms",
                   {Fault{Fault::Kind::Rail, ch, t0, ms / 1000}}});
    }
    c.push_back({"ch" + std::to_string(ch) + " dead 50 ms", {Fault{Fault::Kind::Dead, ch, t0, 0.05}}});
  }
  return c;
}

}  // namespace

TEST(Recovery, NoUnflaggedRecordAfterAClipOrADeadChannelIsOffTheUndisturbedRun) {
  for (const double rate : {1.0, 100.0}) {
    SCOPED_TRACE(rate);
    sim::Scenario s = sim::load_scenario("paper");
    s.duration_s = rate >= 10 ? 8.0 : 20.0;
    const double t0 = rate >= 10 ? 4.0 : 8.3;
    fw::PipelineConfig cfg = test::config_for(s, rate);
    cfg.compensation = test::truth_calibration(s);
    const std::vector<std::int16_t> codes = test::simulate(s);
    const test::FirmwareRun clean = test::run_capture(test::disturb(s, codes, {}), cfg);
    const double scatter = record_scatter(clean.records, s.sample_rate_hz);
    ASSERT_GT(scatter, 0.0);
    for (const Case& c : sample_faults(t0)) {
      SCOPED_TRACE(c.name);
      const test::FirmwareRun run = test::run_capture(test::disturb(s, codes, c.faults), cfg);
      ASSERT_EQ(run.records.size(), clean.records.size());
      double worst = 0;
      std::size_t flagged_after = 0;
      bool fault_flagged = false;
      const auto onset = static_cast<std::uint64_t>(t0 * s.sample_rate_hz);
      for (std::size_t i = 0; i < run.records.size(); ++i) {
        const fw::OutputRecord& r = run.records[i];
        if (r.end_sample > onset && r.end_sample - static_cast<std::uint64_t>(cfg.sample_rate_hz * 1000.0 / cfg.output_rate_millihz) <= onset) {
          fault_flagged = r.status != 0;  // the record that holds the onset
        }
        if (r.status != 0) {
          flagged_after += r.end_sample > onset;
          continue;
        }
        worst = std::max(worst, std::fabs(r.g_q24 - clean.records[i].g_q24) / kCounts);
      }
      std::printf("  %5.0f records/s, %-22s %3zu records flagged from the onset; worst unflagged |G - undisturbed| "
                  "%.2e count = %.3f x the record-to-record scatter (%.2e)\n",
                  rate, c.name.c_str(), flagged_after, worst, worst / scatter, scatter);
      EXPECT_TRUE(fault_flagged);
      EXPECT_LE(worst, 3 * scatter);
    }
  }
}

// The dither stops for 1 s (ringing down and building up again with 50 ms):
// the records while it rings down, while it stands and while it builds up
// are flagged, and every unflagged one is as right as the undisturbed run's
// (the samples after the stop are another noise realisation, so both are
// judged against the truth).
TEST(Recovery, NoUnflaggedRecordAroundADitherStopIsOffTheTruth) {
  for (const double rate : {1.0, 100.0}) {
    SCOPED_TRACE(rate);
    sim::Scenario s = sim::load_scenario("paper");
    s.duration_s = rate >= 10 ? 8.0 : 20.0;
    s.truth_period_s = 1.0 / rate;
    const double t0 = rate >= 10 ? 4.0 : 8.3;
    fw::PipelineConfig cfg = test::config_for(s, rate);
    cfg.compensation = test::truth_calibration(s);
    std::vector<sim::PeriodTruth> truth;
    const test::FirmwareRun clean = test::run_capture(test::disturb(s, test::simulate(s, &truth), {}), cfg);
    const double scatter = record_scatter(clean.records, s.sample_rate_hz);
    double clean_worst = 0;
    for (const auto& r : clean.records) {
      if (r.status == 0 && r.end_sample >= s.sample_rate_hz) {
        clean_worst = std::max(clean_worst, std::fabs(r.g_q24 / kCounts - truth_g(r, truth, s.sample_rate_hz, rate)));
      }
    }
    sim::Scenario stopped = s;
    stopped.dither_outages = {sim::DitherOutage{t0, 1.0, 0.05}};
    const test::FirmwareRun run =
        test::run_capture(test::disturb(stopped, test::simulate(stopped, &truth), {}), cfg);
    double worst = 0;
    std::size_t flagged = 0, standing = 0;
    for (const auto& r : run.records) {
      const double t = static_cast<double>(r.end_sample) / s.sample_rate_hz;
      if (t > t0 + 0.25 && t <= t0 + 1.0) standing += r.status != 0;  // rung down: the dither stands
      if (r.status != 0) {
        flagged += t > t0;
        continue;
      }
      if (t < 1.0) continue;
      worst = std::max(worst, std::fabs(r.g_q24 / kCounts - truth_g(r, truth, s.sample_rate_hz, rate)));
    }
    std::printf("  %5.0f records/s: %zu records flagged from the stop; worst unflagged |G - truth| %.2e count "
                "(undisturbed %.2e) = %.3f x the record-to-record scatter (%.2e)\n",
                rate, flagged, worst, clean_worst, worst / scatter, scatter);
    EXPECT_EQ(standing, static_cast<std::size_t>(std::llround(0.75 * rate)));
    EXPECT_LE(worst, 3 * scatter);
  }
}

// Start-up: the records made before the front end, the half period and the
// turnaround sync have converged are flagged; the first unflagged record's
// X is within the steady-state bound of the test that checks X
// (test_pipeline_vs_truth: 0.01 count at 14 bit and 2 MHz, 0.05 at 12 bit
// or 1 MHz) and within 3x this run's own steady-state X error.
TEST(StartUp, TheFirstUnflaggedRecordIsAsRightAsTheSteadyState) {
  struct Gyro {
    const char* name;
    const char* scenario;
    int bits;
  };
  for (const Gyro g : {Gyro{"paper", "paper", 14}, Gyro{"paper-noisy", "paper-noisy", 14}, Gyro{"12 bit", "paper", 12}}) {
    for (const double fs : {2e6, 1e6}) {
      for (const double rate : {100.0, 1.0}) {
        sim::Scenario s = sim::load_scenario(g.scenario);
        s.adc_bits = g.bits;
        s.sample_rate_hz = fs;
        s.duration_s = rate >= 10 ? 4.0 : 12.0;
        s.truth_period_s = 1.0 / rate;
        const std::string name = std::string(g.name) + ", " + std::to_string(static_cast<int>(fs / 1e6)) + " MHz, " +
                                 std::to_string(static_cast<int>(rate)) + " records/s";
        SCOPED_TRACE(name);
        std::vector<sim::PeriodTruth> truth;
        const test::FirmwareRun run =
            test::run_capture(test::disturb(s, test::simulate(s, &truth), {}), test::config_for(s, rate));
        auto x_error = [&](const fw::OutputRecord& r) {
          const auto k = static_cast<std::size_t>(std::llround(static_cast<double>(r.end_sample) / fs * rate)) - 1;
          return r.x_q24 / kCounts - 4 * truth[k].dither_free_fringes;
        };
        double first = NAN, t_first = 0, ss = 0;
        int n = 0;
        for (const auto& r : run.records) {
          if (r.status != 0) continue;
          const double t = static_cast<double>(r.end_sample) / fs;
          if (std::isnan(first)) {
            first = x_error(r);
            t_first = t;
          } else if (t > 2.0) {
            ss += x_error(r) * x_error(r);
            ++n;
          }
        }
        ASSERT_FALSE(std::isnan(first));
        ASSERT_GT(n, 3);
        const double steady = std::sqrt(ss / n);
        const double bound = g.bits == 14 && fs == 2e6 ? 0.01 : 0.05;
        std::printf("  %-34s first unflagged record at %.2f s: X - truth %+.5f count (steady state %.5f rms)\n",
                    name.c_str(), t_first, first, steady);
        EXPECT_LE(std::fabs(first), bound);
        EXPECT_LE(std::fabs(first), 3 * steady);
      }
    }
  }
}
