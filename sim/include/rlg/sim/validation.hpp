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

ValidationReport validate(const Simulator& sim, const TruthCollector& truth);

}  // namespace rlg::sim
