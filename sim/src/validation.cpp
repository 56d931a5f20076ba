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

ValidationReport validate(const Simulator& sim, const TruthCollector& truth) {
  const auto& sc = sim.scenario();
  const auto& d = sim.derived();
  ValidationReport r;
  r.duration_s = static_cast<double>(sim.stats().samples) / sc.sample_rate_hz;
  r.crossings = static_cast<std::int64_t>(truth.crossings.size());
  r.crossings_expected = 2.0 * sc.dither_frequency_hz * r.duration_s;
  r.max_beat_hz = d.max_beat_hz;
  r.nyquist_hz = 0.5 * sc.sample_rate_hz;

  // Stationary phase against the integration.
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, srr = 0, n = 0;
  double sum_inv_dd = 0;
  for (const auto& c : truth.crossings) {
    sum_inv_dd += c.lockin_rad_per_s * c.lockin_rad_per_s * kPi / std::fabs(c.psi_dd_rad_per_s2);
    if (!std::isfinite(c.error_rad)) continue;
    const double p = stationary_phase_error_rad(c);
    const double e = c.error_rad;
    sx += p;
    sy += e;
    sxx += p * p;
    syy += e * e;
    sxy += p * e;
    srr += (e - p) * (e - p);
    n += 1;
  }
  r.crossings_compared = static_cast<std::int64_t>(n);
  if (n > 2) {
    const double cxx = sxx / n - (sx / n) * (sx / n);
    const double cyy = syy / n - (sy / n) * (sy / n);
    const double cxy = sxy / n - (sx / n) * (sy / n);
    r.sp_correlation = cxy / std::sqrt(cxx * cyy);
    r.sp_slope = cxy / cxx;
    r.sp_residual_rms_rad = std::sqrt(srr / n);
    r.crossing_error_rms_rad = std::sqrt(syy / n);
  }

  // ARW of the dither-free counts (rate series in fringes per period).
  std::vector<double> y;
  for (const auto& p : truth.periods) y.push_back(p.dither_free_fringes / sc.truth_period_s);
  const double tau0 = sc.truth_period_s;
  const double adev = overlapping_adev(y, 1);  // fringes/s at tau0
  const double deg_per_fringe = d.fringe_arcsec / 3600.0;
  r.arw_deg_rt_h = adev * std::sqrt(tau0) * deg_per_fringe * 60.0;
  r.arw_ci_fraction = y.size() > 2 ? 1.0 / std::sqrt(2.0 * static_cast<double>(y.size() - 2)) : 1.0;
  // Theory: independent crossings, each with variance W_L^2 (2 pi/|psi''|)/2 (random phase).
  if (r.crossings > 0 && r.duration_s > 0) {
    const double var_per_s = sum_inv_dd / r.duration_s;  // rad^2 of beat phase per second
    const double lockin_arw = std::sqrt(var_per_s) / kTwoPi * deg_per_fringe * 60.0;
    r.arw_theory_deg_rt_h = std::sqrt(lockin_arw * lockin_arw + sc.intrinsic_arw_deg_per_rt_h * sc.intrinsic_arw_deg_per_rt_h);
  }

  // Counts identity per period.
  std::size_t ci = 0;
  for (const auto& p : truth.periods) {
    const double t_start = p.t_end_s - sc.truth_period_s;
    double sum_err = 0;
    bool ok = true;
    while (ci < truth.crossings.size() && truth.crossings[ci].time_s <= p.t_end_s) {
      const auto& c = truth.crossings[ci];
      if (c.time_s > t_start) {
        if (!std::isfinite(c.error_rad)) ok = false;
        sum_err += c.error_rad;
      }
      ++ci;
    }
    if (!ok) continue;
    const double resid = p.dither_free_fringes - p.input_fringes - sum_err / kTwoPi;
    r.identity_max_residual_fringes = std::max(r.identity_max_residual_fringes, std::fabs(resid));
    ++r.identity_periods;
  }
  return r;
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
