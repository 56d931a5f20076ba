#include "rlg/sim/validation.hpp"

#include <cmath>
#include <limits>

#include "rlg/sim/units.hpp"

namespace rlg::sim {

double stationary_phase_error_rad(const CrossingTruth& c) {
  return c.lockin_rad_per_s * std::sqrt(kTwoPi / std::fabs(c.psi_dd_rad_per_s2)) *
         std::cos(c.psi_lock_rad + c.direction * 0.25 * kPi);
}

double overlapping_adev(const std::vector<double>& y, std::size_t m) {
  // Phase (integrated) form: x_k = sum of y up to k; avar = sum (x_{k+2m} - 2x_{k+m} + x_k)^2 / (2 m^2 (N - 2m)).
  const std::size_t n = y.size();
  if (m == 0 || n < 2 * m + 1) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> x(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) x[i + 1] = x[i] + y[i];
  double s = 0;
  const std::size_t terms = n + 1 - 2 * m;
  for (std::size_t k = 0; k < terms; ++k) {
    const double d = x[k + 2 * m] - 2 * x[k + m] + x[k];
    s += d * d;
  }
  return std::sqrt(s / (2.0 * static_cast<double>(m * m) * static_cast<double>(terms)));
}

Validator::Validator(const Simulator& sim) : sim_(sim) {}

void Validator::on_crossing(const CrossingTruth& c) {
  ++crossings_;
  sum_lockin_var_ += c.lockin_rad_per_s * c.lockin_rad_per_s * kPi / std::fabs(c.psi_dd_rad_per_s2);
  // Periods that ended before this crossing are complete now (crossings come in time order).
  close_periods_before(c.time_s);
  // The crossing belongs to the first open period that ends after it, or to
  // a period not yet ended.
  bool placed = false;
  for (auto& p : open_) {
    if (c.time_s <= p.truth.t_end_s) {
      p.sum_error_rad += c.error_rad;
      p.complete = p.complete && std::isfinite(c.error_rad);
      placed = true;
      break;
    }
  }
  if (!placed) {
    pending_sum_rad_ += c.error_rad;
    pending_complete_ = pending_complete_ && std::isfinite(c.error_rad);
  }
  last_crossing_time_s_ = c.time_s;
  if (!std::isfinite(c.error_rad)) return;
  const double p = stationary_phase_error_rad(c);
  const double e = c.error_rad;
  sx_ += p;
  sy_ += e;
  sxx_ += p * p;
  syy_ += e * e;
  sxy_ += p * e;
  srr_ += (e - p) * (e - p);
  n_ += 1;
}

void Validator::on_period(const PeriodTruth& p) {
  dither_free_rate_.push_back(p.dither_free_fringes / sim_.scenario().truth_period_s);
  // Crossings of this period that arrived before it ended were kept as pending.
  OpenPeriod op{p, pending_sum_rad_, pending_complete_};
  pending_sum_rad_ = 0;
  pending_complete_ = true;
  open_.push_back(op);
  close_periods_before(last_crossing_time_s_);
}

void Validator::close_periods_before(double t_s) {
  std::size_t n = 0;
  while (n < open_.size() && open_[n].truth.t_end_s < t_s) close(open_[n++]);
  open_.erase(open_.begin(), open_.begin() + static_cast<std::ptrdiff_t>(n));
}

void Validator::close(const OpenPeriod& p) {
  if (!p.complete) return;
  const double resid = p.truth.dither_free_fringes - p.truth.input_fringes - p.sum_error_rad / kTwoPi;
  identity_max_ = std::max(identity_max_, std::fabs(resid));
  ++identity_periods_;
}

ValidationReport Validator::report() const {
  const auto& sc = sim_.scenario();
  const auto& d = sim_.derived();
  ValidationReport r;
  r.duration_s = static_cast<double>(sim_.stats().samples) / sc.sample_rate_hz;
  r.crossings = crossings_;
  r.crossings_expected = 2.0 * sc.dither_frequency_hz * r.duration_s;
  r.max_beat_hz = d.max_beat_hz;
  r.nyquist_hz = 0.5 * sc.sample_rate_hz;
  r.crossings_compared = static_cast<std::int64_t>(n_);
  if (n_ > 2) {
    const double cxx = sxx_ / n_ - (sx_ / n_) * (sx_ / n_);
    const double cyy = syy_ / n_ - (sy_ / n_) * (sy_ / n_);
    const double cxy = sxy_ / n_ - (sx_ / n_) * (sy_ / n_);
    r.sp_correlation = cxy / std::sqrt(cxx * cyy);
    r.sp_slope = cxy / cxx;
    r.sp_residual_rms_rad = std::sqrt(srr_ / n_);
    r.crossing_error_rms_rad = std::sqrt(syy_ / n_);
  }
  const double tau0 = sc.truth_period_s;
  const double deg_per_fringe = d.fringe_arcsec / 3600.0;
  r.arw_deg_rt_h = overlapping_adev(dither_free_rate_, 1) * std::sqrt(tau0) * deg_per_fringe * 60.0;
  r.arw_ci_fraction =
      dither_free_rate_.size() > 2 ? 1.0 / std::sqrt(2.0 * static_cast<double>(dither_free_rate_.size() - 2)) : 1.0;
  // Theory: independent crossings, each with variance W_L^2 (2 pi/|psi''|)/2 (random phase).
  if (crossings_ > 0 && r.duration_s > 0) {
    const double lockin_arw = std::sqrt(sum_lockin_var_ / r.duration_s) / kTwoPi * deg_per_fringe * 60.0;
    r.arw_theory_deg_rt_h =
        std::sqrt(lockin_arw * lockin_arw + sc.intrinsic_arw_deg_per_rt_h * sc.intrinsic_arw_deg_per_rt_h);
  }
  // Periods still open at the end: their crossings have all arrived.
  double imax = identity_max_;
  std::int64_t iper = identity_periods_;
  for (const auto& p : open_) {
    if (!p.complete) continue;
    imax = std::max(imax, std::fabs(p.truth.dither_free_fringes - p.truth.input_fringes - p.sum_error_rad / kTwoPi));
    ++iper;
  }
  r.identity_max_residual_fringes = imax;
  r.identity_periods = iper;
  return r;
}

ValidationReport validate(const Simulator& sim, const TruthCollector& truth) {
  // Replay the collected truth in the order the simulator emits it.
  Validator v(sim);
  std::size_t ci = 0;
  for (const auto& p : truth.periods) {
    while (ci < truth.crossings.size() && truth.crossings[ci].time_s <= p.t_end_s) v.on_crossing(truth.crossings[ci++]);
    v.on_period(p);
  }
  while (ci < truth.crossings.size()) v.on_crossing(truth.crossings[ci++]);
  return v.report();
}

nlohmann::json ValidationReport::to_json() const {
  return {{"duration_s", duration_s},
          {"crossings", crossings},
          {"crossings_expected", crossings_expected},
          {"stationary_phase",
           {{"crossings_compared", crossings_compared},
            {"correlation", sp_correlation},
            {"slope", sp_slope},
            {"residual_rms_rad", sp_residual_rms_rad},
            {"crossing_error_rms_rad", crossing_error_rms_rad}}},
          {"arw",
           {{"measured_deg_rt_h", arw_deg_rt_h},
            {"relative_uncertainty", arw_ci_fraction},
            {"theory_deg_rt_h", arw_theory_deg_rt_h}}},
          {"counts_identity", {{"max_residual_fringes", identity_max_residual_fringes}, {"periods", identity_periods}}},
          {"aliasing", {{"max_beat_hz", max_beat_hz}, {"nyquist_hz", nyquist_hz}}}};
}

}  // namespace rlg::sim
