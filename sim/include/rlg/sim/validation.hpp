// Checks of a simulation against theory, from its truth: used by the tests and
// printed by rlg-sim as its validation report. This is the only place the
// paper's stationary-phase formula (eq. 3) appears, and only as a check.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "rlg/sim/simulator.hpp"

namespace rlg::sim {

/// Collects the truth of a run in memory (a few MB per hour of simulation).
class TruthCollector : public TruthSink {
 public:
  void on_crossing(const CrossingTruth& c) override { crossings.push_back(c); }
  void on_period(const PeriodTruth& p) override { periods.push_back(p); }
  std::vector<CrossingTruth> crossings;
  std::vector<PeriodTruth> periods;
};

/// The per-crossing error the stationary-phase approximation predicts
/// (paper eq. 3 with psi'' in place of the printed psi'):
///   W_L sqrt(2 pi / |psi''|) cos(psi_lock + direction * pi/4),
/// direction +1 for a phase minimum (psi'' > 0), -1 for a maximum. The
/// paper's Delta E+ (cos(psi0 - pi/4)) is our direction -1.
double stationary_phase_error_rad(const CrossingTruth& c);

/// Overlapping Allan deviation of a rate series y (any unit) sampled every
/// tau0, at averaging factor m (tau = m tau0).
double overlapping_adev(const std::vector<double>& y, std::size_t m);

struct ValidationReport {
  double duration_s = 0;
  std::int64_t crossings = 0;
  double crossings_expected = 0;
  // stationary phase
  std::int64_t crossings_compared = 0;
  double sp_correlation = 0;
  double sp_slope = 0;
  double sp_residual_rms_rad = 0;
  double crossing_error_rms_rad = 0;
  // angle random walk of the dither-free counts
  double arw_deg_rt_h = 0;
  double arw_ci_fraction = 0;       // 1-sigma relative uncertainty of the estimate
  double arw_theory_deg_rt_h = 0;
  // counts identity: dither-free = input + sum of crossing errors
  double identity_max_residual_fringes = 0;
  std::int64_t identity_periods = 0;
  // aliasing margin
  double max_beat_hz = 0;
  double nyquist_hz = 0;
  nlohmann::json to_json() const;
};

/// Computes the report while the truth streams in: memory per period, not per
/// crossing, so a run of any length can be validated.
class Validator final : public TruthSink {
 public:
  explicit Validator(const Simulator& sim);
  void on_crossing(const CrossingTruth& c) override;
  void on_period(const PeriodTruth& p) override;
  /// The report over everything seen so far.
  ValidationReport report() const;

 private:
  struct OpenPeriod {
    PeriodTruth truth;
    double sum_error_rad = 0;
    bool complete = true;  // all its crossings had a known error
  };
  void close_periods_before(double t_s);
  void close(const OpenPeriod& p);

  const Simulator& sim_;
  std::int64_t crossings_ = 0;
  double sx_ = 0, sy_ = 0, sxx_ = 0, syy_ = 0, sxy_ = 0, srr_ = 0, n_ = 0;
  double sum_lockin_var_ = 0;  // sum of W_L^2 pi / |psi''| over crossings, rad^2
  std::vector<double> dither_free_rate_;  // fringes/s per period
  std::vector<OpenPeriod> open_;          // periods whose crossings may still arrive
  double last_crossing_time_s_ = -1;
  double pending_sum_rad_ = 0;    // errors of crossings after the last period end
  bool pending_complete_ = true;
  double identity_max_ = 0;
  std::int64_t identity_periods_ = 0;
};

ValidationReport validate(const Simulator& sim, const TruthCollector& truth);

}  // namespace rlg::sim
