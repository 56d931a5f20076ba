// Acceptance of the calibration issue on 30 min simulations (labelled slow:
// in the release test run, not in the sanitizer preset).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include "../firmware/fw_sim_harness.hpp"
#include "allan.hpp"
#include "calibration.hpp"
#include "fw_record.hpp"
#include "rlg/sim/scenario.hpp"

using namespace rlg;

namespace {

struct SimRun {
  std::vector<host::Record> records;
  double fs;
  double arcsec_per_count;
};

SimRun simulate(const std::string& scenario, double duration, bool estimate, double drift_percent = 0, double drift_deg = 0) {
  sim::Scenario s = sim::load_scenario(scenario);
  s.duration_s = duration;
  s.lockin_drift_percent = drift_percent;
  s.lockin_phase_drift_deg = drift_deg;
  auto cfg = test::config_for(s);
  if (estimate) {
    cfg.estimator.enabled = true;
    // A 5 min window sliding every 30 s: short enough to follow a lock-in that
    // drifts by 1 %/min, long enough for a 0.2 % estimate.
    cfg.estimator.sub_records = 30;
    cfg.estimator.sub_windows = 10;
  }
  const auto h = test::run_firmware(s, cfg);
  SimRun r{{}, h.fs, h.derived.fringe_arcsec / 4};
  for (const auto& o : h.records) {
    r.records.push_back(host::from_firmware(o, h.fs));
  }
  return r;
}

/// ARW (deg/sqrt(h)) of a per-second series in counts.
double arw(const std::vector<double>& counts, double arcsec_per_count) {
  std::vector<double> deg_h;
  for (double c : counts) deg_h.push_back(c * arcsec_per_count);  // arcsec per s = deg/h
  const auto f = host::fit_arw(host::overlapping_adev(deg_h, 1.0));
  return f ? f->arw : std::nan("");
}

double adev_at(const std::vector<double>& counts, double arcsec_per_count, std::size_t m) {
  std::vector<double> deg_h;
  for (double c : counts) deg_h.push_back(c * arcsec_per_count);
  return host::overlapping_adev(deg_h, 1.0, {m}).at(0).adev;
}

host::CalibrationOptions options(const SimRun& r) {
  host::CalibrationOptions o;
  o.sample_rate_hz = r.fs;
  o.arcsec_per_count = r.arcsec_per_count;
  return o;
}

}  // namespace

TEST(Acceptance, PaperNoisyThirtyMinutesAndDriftTracking) {
  // paper-noisy, 30 min: ARW before within +-30 % of 1.9e-3, after <= 3.3e-4,
  // lock-in within 1 % of 109 deg/h, offset angle within 1 deg.
  const SimRun run = simulate("paper-noisy", 1800, true);
  const host::Calibration cal = host::calibrate(run.records, options(run));  // flagged (estimating) left out
  std::vector<double> x, g;
  for (const auto& r : run.records) {
    if ((r.status & ~fw::status_bits::kEstimating) != 0) continue;
    x.push_back(r.x_counts);
    g.push_back(r.x_counts - cal.a * r.y_samples - cal.b * r.z_samples);
  }
  const double before = arw(x, run.arcsec_per_count), after = arw(g, run.arcsec_per_count);
  std::printf("paper-noisy 30 min: ARW before %.3e, after %.3e deg/sqrt(h), ratio %.2f; lock-in %.3f deg/h, offset %.3f deg\n",
              before, after, before / after, *cal.lockin_deg_per_h, cal.offset_angle_deg);
  EXPECT_NEAR(before / 1.9e-3, 1.0, 0.30);
  EXPECT_LE(after, 3.3e-4);
  EXPECT_NEAR(*cal.lockin_deg_per_h / 109.0, 1.0, 0.01);
  EXPECT_NEAR(cal.offset_angle_deg, 30.0, 1.0);

  // The same gyro with its lock-in drifting by 30 % and 30 deg over the run:
  // the firmware's tracking estimate keeps it compensated (ARW after at most
  // 1.2 x the steady case, both on the records after the first solve), a
  // fixed calibration from the first 10 minutes does measurably worse.
  auto tracked_arw = [](const SimRun& r) {
    std::vector<double> gg;
    for (const auto& rec : r.records) {
      if (rec.status == 0) gg.push_back(rec.g_counts);
    }
    return arw(gg, r.arcsec_per_count);
  };
  const double steady = tracked_arw(run);
  const SimRun drift = simulate("paper-noisy", 1800, true, 30.0, 30.0);
  const double tracking = tracked_arw(drift);
  std::vector<host::Record> first10;
  for (auto r : drift.records) {
    r.status &= ~fw::status_bits::kEstimating;  // the firmware's own estimate was still filling: fine for rlg-calib
    if (r.t_end_s <= 601.0) first10.push_back(r);
  }
  const host::Calibration fixed = host::calibrate(first10, options(drift));
  std::vector<double> gf;
  for (const auto& r : drift.records) {
    if (r.status == 0) gf.push_back(r.x_counts - fixed.a * r.y_samples - fixed.b * r.z_samples);
  }
  const double fixed_arw = arw(gf, drift.arcsec_per_count);
  std::printf("drifting lock-in: tracking ARW after %.3e (steady %.3e, x%.2f), fixed first-10-min calibration %.3e\n",
              tracking, steady, tracking / steady, fixed_arw);
  EXPECT_LE(tracking, 1.2 * steady);
  EXPECT_GT(fixed_arw, 1.3 * tracking);
}

TEST(Acceptance, DefaultScenarioThirtyMinutes) {
  // No intrinsic noise: the Allan deviation of G at tau = 100 s at least 50x
  // below that of X, and the lock-in within 0.2 % of the truth.
  const SimRun run = simulate("paper", 1800, false);
  const host::Calibration cal = host::calibrate(run.records, options(run));
  std::vector<double> x, g;
  for (const auto& r : run.records) {
    if (r.status != 0) continue;
    x.push_back(r.x_counts);
    g.push_back(r.x_counts - cal.a * r.y_samples - cal.b * r.z_samples);
  }
  const double ax = adev_at(x, run.arcsec_per_count, 100), ag = adev_at(g, run.arcsec_per_count, 100);
  std::printf("paper 30 min: adev(100 s) X %.3e, G %.3e deg/h (x%.0f); lock-in %.3f deg/h\n", ax, ag, ax / ag,
              *cal.lockin_deg_per_h);
  EXPECT_GE(ax / ag, 50.0);
  EXPECT_NEAR(*cal.lockin_deg_per_h / 109.0, 1.0, 0.002);
}
