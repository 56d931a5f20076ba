// Overlapping Allan deviation of a rate series, with confidence intervals
// from the equivalent degrees of freedom, and the angle random walk read from
// the -1/2 slope region (IEEE Std 952 practice).
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

namespace rlg::host {

struct AdevPoint {
  std::size_t m;       ///< averaging factor: tau = m tau0
  double tau_s;
  double adev;         ///< same unit as the rate series
  double edf;          ///< equivalent degrees of freedom (white rate noise model)
  double lo, hi;       ///< 68 % confidence interval
};

/// Overlapping Allan deviation of `rate` sampled every `tau0_s`, at the
/// averaging factors `ms` (octaves 1, 2, 4, ... while 2m < N when empty):
///   x_0 = 0, x_k = tau0 sum_{i<k} y_i;  avar(m) = sum_k (x_{k+2m} - 2 x_{k+m} + x_k)^2 / (2 (m tau0)^2 (N + 1 - 2m)),
/// the definition allantools.oadev uses for frequency data.
std::vector<AdevPoint> overlapping_adev(const std::vector<double>& rate, double tau0_s, std::vector<std::size_t> ms = {});

/// Angle random walk from the white-rate (slope -1/2) region: the longest run
/// of consecutive points whose local slopes stay within [-0.5 - tol, -0.5 +
/// tol], fitted with the slope fixed at -1/2 (weighted by edf). `arw` is the fitted line read at tau = 1 h: with the rate in deg/h,
/// it is in deg/sqrt(h).
struct ArwFit {
  double arw = 0;
  double arw_lo = 0, arw_hi = 0;  ///< from the edf of the points used
  double tau_min_s = 0, tau_max_s = 0;
  std::size_t points = 0;
};
std::optional<ArwFit> fit_arw(const std::vector<AdevPoint>& adev, double slope_tolerance = 0.15);

/// Quantization (angle) noise, where the curve has a slope -1 run (at least
/// two segments within tol of -1): Q = sigma(tau) tau / sqrt(3), averaged
/// over that run; with the rate in deg/h and tau in s the result is in
/// deg/h x s, i.e. arcsec. Empty when no such run.
std::optional<double> quantization_noise(const std::vector<AdevPoint>& adev, double slope_tolerance = 0.15);

/// Bias instability: the Allan deviation's minimum / 0.664, when the curve
/// has a minimum before its last point.
std::optional<double> bias_instability(const std::vector<AdevPoint>& adev);

/// Chi-square quantile (Wilson-Hilferty), for the confidence intervals.
double chi2_quantile(double p, double nu);

}  // namespace rlg::host
