// Deterministic sine/cosine for the simulator's inner loops.
//
// The libm sin/cos are accurate but slow and may differ between C library
// versions; these are written out so that the same input gives the same bits
// on every x86-64 (and any IEEE-754) build, scalar or vectorised, as long as
// the compiler does not contract a*b+c into an FMA (-ffp-contract=off, see
// cmake/ProjectWarnings.cmake).
#pragma once

#include <bit>
#include <cstdint>

namespace rlg::sim::fastmath {

struct SinCos {
  double sin;
  double cos;
};

/// Taylor polynomials on |r| <= pi/4; truncation error < 1e-16 there.
inline void sincos_reduced(double r, double& s, double& c) {
  const double r2 = r * r;
  // sin: r - r^3/3! + ... + r^15/15!
  double ps = -7.6471637318198164759e-13;                 // -1/15!
  ps = ps * r2 + 1.6059043836821614599e-10;               // 1/13!
  ps = ps * r2 - 2.5052108385441718775e-08;               // -1/11!
  ps = ps * r2 + 2.7557319223985890653e-06;               // 1/9!
  ps = ps * r2 - 1.9841269841269841270e-04;               // -1/7!
  ps = ps * r2 + 8.3333333333333333333e-03;               // 1/5!
  ps = ps * r2 - 1.6666666666666666667e-01;               // -1/3!
  s = r + r * (r2 * ps);
  // cos: 1 - r^2/2! + ... + r^16/16!
  double pc = 4.7794773323873852974e-14;                  // 1/16!
  pc = pc * r2 - 1.1470745597729724714e-11;               // -1/14!
  pc = pc * r2 + 2.0876756987868098979e-09;               // 1/12!
  pc = pc * r2 - 2.7557319223985890653e-07;               // -1/10!
  pc = pc * r2 + 2.4801587301587301587e-05;               // 1/8!
  pc = pc * r2 - 1.3888888888888888889e-03;               // -1/6!
  pc = pc * r2 + 4.1666666666666666667e-02;               // 1/4!
  pc = pc * r2 - 0.5;
  c = 1.0 + r2 * pc;
}

/// sin and cos of x (rad). Cody-Waite reduction by pi/2 with a three-part
/// constant: the products k*pio2_n are exact for |x| < 1.6e6 rad, so the
/// reduced argument is good to ~1e-16 absolute there; beyond that accuracy
/// degrades gracefully (callers keep their phases reduced, see simulator.cpp).
/// Branch-free, so loops calling it can be vectorised.
inline SinCos sincos(double x) {
  constexpr double kTwoOverPi = 0.63661977236758134308;
  constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52: round to nearest
  constexpr double kPio2_1 = 1.57079632673412561417e+00;  // first 33 bits of pi/2
  constexpr double kPio2_2 = 6.07710050630396597660e-11;  // next 33 bits
  constexpr double kPio2_3 = 2.02226624871116645580e-21;  // next 33 bits
  const double t = x * kTwoOverPi + kMagic;
  const double k = t - kMagic;
  const double r = ((x - k * kPio2_1) - k * kPio2_2) - k * kPio2_3;
  double s = 0.0;
  double c = 0.0;
  sincos_reduced(r, s, c);
  // Quadrant from the low bits of t (two's complement integer k lives there).
  const std::uint64_t q = std::bit_cast<std::uint64_t>(t);
  const std::uint64_t swap = 0 - (q & 1U);
  const std::uint64_t sb = std::bit_cast<std::uint64_t>(s);
  const std::uint64_t cb = std::bit_cast<std::uint64_t>(c);
  std::uint64_t so = (sb & ~swap) | (cb & swap);
  std::uint64_t co = (cb & ~swap) | (sb & swap);
  so ^= (q & 2U) << 62;
  co ^= ((q + 1U) & 2U) << 62;
  return {std::bit_cast<double>(so), std::bit_cast<double>(co)};
}

/// sin and cos of x for |x| <= pi/2, through the half angle (no quadrant
/// logic, so it vectorises in any loop).
inline SinCos sincos_half_range(double x) {
  double s = 0.0;
  double c = 0.0;
  sincos_reduced(0.5 * x, s, c);
  return {2.0 * s * c, (c - s) * (c + s)};
}

/// Round to nearest (ties to even) without libm, exact for |x| < 2^51.
inline double round_nearest(double x) {
  constexpr double kMagic = 6755399441055744.0;
  return (x + kMagic) - kMagic;
}

/// atan(x) for |x| <= 0.05 (series to x^11, error < 1e-17). Used to unwrap
/// small phase increments without a libm call.
inline double atan_small(double x) {
  const double x2 = x * x;
  double p = -1.0 / 11.0;
  p = p * x2 + 1.0 / 9.0;
  p = p * x2 - 1.0 / 7.0;
  p = p * x2 + 1.0 / 5.0;
  p = p * x2 - 1.0 / 3.0;
  return x + x * (x2 * p);
}

}  // namespace rlg::sim::fastmath
