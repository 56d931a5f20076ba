#include "allan.hpp"

#include <cmath>

namespace rlg::host {

namespace {

/// Standard normal quantile (Acklam's rational approximation, |error| < 1.2e-9).
double norm_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double pl = 0.02425;
  if (p < pl) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - pl) return -norm_quantile(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

/// The longest run [begin, end) of consecutive points whose segment slopes
/// all lie within tol of `target` (log-log).
void longest_slope_run(const std::vector<AdevPoint>& adev, double target, double tol, std::size_t& best_begin,
                       std::size_t& best_end) {
  best_begin = best_end = 0;
  std::size_t begin = 0;
  for (std::size_t i = 1; i <= adev.size(); ++i) {
    bool ok = false;
    if (i < adev.size()) {
      const double slope = std::log(adev[i].adev / adev[i - 1].adev) / std::log(adev[i].tau_s / adev[i - 1].tau_s);
      ok = std::fabs(slope - target) <= tol;
    }
    if (!ok) {
      if (i - begin > best_end - best_begin) {
        best_begin = begin;
        best_end = i;
      }
      begin = i;
    }
  }
}

}  // namespace

double chi2_quantile(double p, double nu) {
  const double z = norm_quantile(p);
  const double h = 2.0 / (9.0 * nu);
  const double t = 1.0 - h + z * std::sqrt(h);
  return nu * t * t * t;
}

std::vector<AdevPoint> overlapping_adev(const std::vector<double>& rate, double tau0, std::vector<std::size_t> ms) {
  const std::size_t n = rate.size();
  std::vector<double> x(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) x[i + 1] = x[i] + rate[i] * tau0;
  if (ms.empty()) {
    for (std::size_t m = 1; 2 * m < n; m *= 2) ms.push_back(m);
  }
  std::vector<AdevPoint> out;
  for (const std::size_t m : ms) {
    if (m == 0 || 2 * m > n) continue;
    const std::size_t terms = n + 1 - 2 * m;
    double s = 0;
    for (std::size_t k = 0; k < terms; ++k) {
      const double d = x[k + 2 * m] - 2 * x[k + m] + x[k];
      s += d * d;
    }
    const double tau = static_cast<double>(m) * tau0;
    const double adev = std::sqrt(s / (2.0 * tau * tau * static_cast<double>(terms)));
    // EDF of the overlapping estimator for white rate (FM) noise (Howe,
    // Allan & Barnes 1981), N phase points.
    const double N = static_cast<double>(n + 1), M = static_cast<double>(m);
    double edf = (3.0 * (N - 1.0) / (2.0 * M) - 2.0 * (N - 2.0) / N) * 4.0 * M * M / (4.0 * M * M + 5.0);
    if (edf < 1.0) edf = 1.0;
    const double lo = adev * std::sqrt(edf / chi2_quantile(0.8415, edf));
    const double hi = adev * std::sqrt(edf / chi2_quantile(0.1585, edf));
    out.push_back({m, tau, adev, edf, lo, hi});
  }
  return out;
}

std::optional<ArwFit> fit_arw(const std::vector<AdevPoint>& adev, double tol) {
  if (adev.size() < 2) return std::nullopt;
  // The longest run of consecutive segments whose slope is within tol of -1/2
  // (white angle noise or quantisation may own the shortest taus, rate random
  // walk or drift the longest).
  std::size_t best_begin = 0, best_end = 0;
  longest_slope_run(adev, -0.5, tol, best_begin, best_end);
  if (best_end - best_begin < 2) return std::nullopt;
  // Fixed slope -1/2: log N = log(sigma) + 0.5 log(tau / 1 h), weighted by edf.
  double sw = 0, s = 0, best = 0;
  for (std::size_t i = best_begin; i < best_end; ++i) {
    const double w = adev[i].edf;
    s += w * std::log(adev[i].adev * std::sqrt(adev[i].tau_s / 3600.0));
    sw += w;
    best = std::max(best, adev[i].edf);
  }
  ArwFit f;
  f.arw = std::exp(s / sw);
  // The points of one curve are strongly correlated: the interval is that of
  // the best-determined single point (largest edf), not of their sum.
  f.arw_lo = f.arw * std::sqrt(best / chi2_quantile(0.8415, best));
  f.arw_hi = f.arw * std::sqrt(best / chi2_quantile(0.1585, best));
  f.tau_min_s = adev[best_begin].tau_s;
  f.tau_max_s = adev[best_end - 1].tau_s;
  f.points = best_end - best_begin;
  return f;
}

std::optional<double> quantization_noise(const std::vector<AdevPoint>& adev, double tol) {
  std::size_t best_begin = 0, best_end = 0;
  longest_slope_run(adev, -1.0, tol, best_begin, best_end);
  if (best_end - best_begin < 3) return std::nullopt;
  double s = 0;
  for (std::size_t i = best_begin; i < best_end; ++i) s += adev[i].adev * adev[i].tau_s / std::sqrt(3.0);
  return s / static_cast<double>(best_end - best_begin);
}

std::optional<double> bias_instability(const std::vector<AdevPoint>& adev) {
  if (adev.size() < 3) return std::nullopt;
  std::size_t k = 0;
  for (std::size_t i = 1; i < adev.size(); ++i) {
    if (adev[i].adev < adev[k].adev) k = i;
  }
  if (k == 0 || k + 1 >= adev.size()) return std::nullopt;  // no minimum inside the curve
  return adev[k].adev / 0.664;
}

}  // namespace rlg::host
