// The motion the gyro sees: the mechanical dither of the block against the
// case (with noise injection) and the input rate of the case. Both are closed
// forms, so the dither angle, rate and acceleration are exact at any instant;
// the beat equation itself is integrated numerically (simulator.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "rlg/sim/rng.hpp"
#include "rlg/sim/scenario.hpp"

namespace rlg::sim {

/// Dither angle theta_d (rad), its rate (rad/s) and acceleration (rad/s^2).
struct DitherState {
  double angle_rad;
  double rate_rad_per_s;
  double accel_rad_per_s2;
};

/// The closed-form dither shape (see DitherModel): angle and its phase
/// derivatives at local phase x = phi - k pi in [-pi/2, pi/2] between the
/// amplitudes a_prev = a_{k-1} and a_next = a_k. `odd` is k odd. Inline and
/// branch-light so that the simulator's grid loop can use it directly.
inline DitherState dither_shape(NoiseInjectionModel model, double w, double a_prev, double a_next, double sign,
                                double x, double sx, double cx) {
  constexpr double kWindow = 0.78539816339744830962;      // pi/4: half width of the envelope window
  constexpr double kSinWindow = 0.70710678118654752440;   // sin(pi/4)
  // G(x) = int_0^x sin(2s) cos(s) ds = 1/2 [(1 - cos 3x)/3 + (1 - cos x)]; kGw = G(pi/4)
  constexpr double kGw = 0.5 * ((1.0 + kSinWindow) / 3.0 + (1.0 - kSinWindow));
  const double sphi = sign * sx;
  const double cphi = sign * cx;
  const bool inside = (x < kWindow) & (x > -kWindow);  // '&': no branch, so loops vectorise
  const double a_out = x > 0.0 ? a_next : a_prev;
  const double s2 = 2.0 * sx * cx;       // sin 2x
  const double c2 = cx * cx - sx * sx;   // cos 2x
  const double da = a_next - a_prev;
  const double am = 0.5 * (a_next + a_prev);
  double d0 = 0.0;  // theta_d (rad)
  double d1 = 0.0;  // d theta_d / d phi
  double d2 = 0.0;  // d2 theta_d / d phi2
  if (model == NoiseInjectionModel::AngleEnvelope) {
    // Quintic step g(v) = (15 v - 10 v^3 + 3 v^5)/8, v = x/(pi/4): g' and g''
    // vanish at the window edges, so rate and acceleration are continuous.
    constexpr double kInvW = 1.27323954473516268615;  // 1/(pi/4)
    const double v = x * kInvW;
    const double v2 = v * v;
    const double g = v * (15.0 + v2 * (-10.0 + 3.0 * v2)) * 0.125;
    const double g1 = 15.0 * (1.0 - v2) * (1.0 - v2) * 0.125 * kInvW;
    const double g2 = -7.5 * v * (1.0 - v2) * kInvW * kInvW;
    const double A = inside ? am + 0.5 * da * g : a_out;
    const double Ax = inside ? 0.5 * da * g1 : 0.0;
    const double Axx = inside ? 0.5 * da * g2 : 0.0;
    d0 = A * sphi;
    d1 = Ax * sphi + A * cphi;
    d2 = Axx * sphi + 2.0 * Ax * cphi - A * sphi;
  } else {
    const double c3 = (4.0 * cx * cx - 3.0) * cx;  // cos 3x
    const double G = 0.5 * ((1.0 - c3) / 3.0 + (1.0 - cx));
    const double B = inside ? am + 0.5 * da * s2 : a_out;
    const double Bx = inside ? da * c2 : 0.0;
    d0 = inside ? am * sphi + sign * 0.5 * da * (G + kSinWindow - kGw) : a_out * sphi;
    d1 = B * cphi;
    d2 = -B * sphi + Bx * cphi;
  }
  return {d0, w * d1, w * w * d2};
}

/// Mechanical dither with noise injection.
///
/// The dither phase is phi = 2 pi u, u in cycles. Rate peaks sit at phi = k pi
/// (k = round(2u), the half-cycle index) and turnarounds (the lock-in
/// crossings) at phi = k pi + pi/2. Half cycle k runs from peak k to peak k+1
/// and has its own amplitude a_k = a0 (1 + sigma n_k), n_k standard normal
/// clipped to +-4. Between the amplitudes of two half cycles the envelope
/// moves smoothly inside a window |phi - k pi| < pi/4 around each rate peak,
/// far from the crossings (x = phi - k pi). Rate and acceleration stay
/// continuous in both models.
///
/// - AngleEnvelope: theta_d = A(phi) sin(phi); A moves from a_{k-1} to a_k
///   along a quintic step (C2). The angle is exactly zero at the rate peaks.
/// - RateEnvelope: d theta_d/d phi = B(phi) cos(phi); B moves from b_{k-1} to
///   b_k along 1/2 + 1/2 sin(2x) (C1, so the acceleration is continuous) and
///   the angle is its closed-form integral. The transition is
///   antisymmetric about the peak, so the angle stays bounded (it equals
///   +-b at each turnaround) but is not zero at the rate peaks.
class DitherModel {
 public:
  DitherModel(const Scenario& s, double amplitude_rad);

  /// Dither state at half-cycle index k and local phase x = phi - k pi in
  /// [-pi/2, pi/2], given sin x and cos x.
  DitherState eval(std::int64_t k, double x, double sin_x, double cos_x);
  /// Dither state at time t (s); slower, for single instants.
  DitherState at_time(double t_s);

  /// Dither phase in cycles at grid index g of spacing dt: u0 + g f dt.
  long double cycles_at(std::int64_t g, double dt_s) const;
  double frequency_hz() const { return f_hz_; }
  double omega_rad_per_s() const { return w_; }
  double mean_amplitude_rad() const { return a0_; }
  /// Amplitude of half cycle k (rad; for RateEnvelope it is rate/omega).
  double amplitude(std::int64_t k);
  /// The outages' envelope at time t (1 outside them and once built up
  /// again; Scenario::dither_outages): a ring-down exp(-(t - start)/tau)
  /// from the level at the start, then a build-up 1 - (1 - e_end)
  /// exp(-(t - end)/tau). It scales every half cycle's amplitude at its rate
  /// peak.
  double outage_envelope(double t_s) const;

 private:
  double f_hz_;
  double w_;
  double a0_;
  double sigma_;
  double u0_;
  NoiseInjectionModel model_;
  std::vector<DitherOutage> outages_;
  Xoshiro256pp rng_;
  NormalZiggurat normal_;
  // Amplitudes of half cycles [first_k_, first_k_ + size) in a ring.
  static constexpr int kRing = 64;
  std::array<double, kRing> ring_{};
  std::int64_t first_k_ = 0;
  std::int64_t next_k_ = 0;  // next index to draw
};

/// Input rate of the case: constant (Earth rate, or a given rate) or a
/// piecewise-linear profile (held at its last value after the end).
class InputModel {
 public:
  InputModel(const Scenario& s, const Derived& d);
  /// Input angle (rad) since t = 0, exact for the piecewise-linear rate.
  long double angle_rad(long double t_s) const;
  double rate_rad_per_s(double t_s) const;
  double rate_slope_rad_per_s2(double t_s) const;
  bool is_constant() const { return profile_.empty(); }
  double constant_rate_rad_per_s() const { return rate0_; }

 private:
  double rate0_ = 0.0;
  std::vector<double> t_;      // s
  std::vector<double> rate_;   // rad/s
  std::vector<long double> cum_;  // angle at t_[i]
  std::vector<RatePoint> profile_;
};

}  // namespace rlg::sim
