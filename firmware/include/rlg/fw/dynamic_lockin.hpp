// Dynamic lock-in: the beat phase locked to the dither, so that the output
// no longer follows the input.
//
// The physics. With the dither, the beat equation dpsi/dt = W + W_d cos(w_d
// t) + W_L cos psi has phase-locked solutions wherever the mean beat W is
// near a whole number n of dither cycles per second (psi gains exactly n
// fringes a cycle); the zone around W = n f_d is W_L |J_n(W_d / w_d)| wide
// (Bessel J: 0.032 W_L on the paper's gyro, W_d / w_d = 418 rad, so 3.5 deg/h
// at its 109 deg/h of lock-in, 9.5 deg/h at 300 deg/h: Earth rate's 7.1
// deg/h is inside the second). Inside a zone the output is frozen at n f_d
// whatever the input does. Noise injection (the dither amplitude random every
// half cycle) is what breaks the zones up.
//
// The statistic. At the crossings the beat's phase is where the lock-in
// acts; between two crossings of the same direction (one dither cycle) it
// moves by the input's phase per cycle plus the cycle's lock-in errors, as
// measured by the crossing analysis (CrossingResult::phase_q32, modulo a
// fringe). Measured on the paper's gyro (paper-noisy, 6 s, windows of 256
// cycles; tests/firmware/test_dynamic_lockin.cpp prints them):
//   - noise injection 1 % to 3 %: the step is spread over the whole fringe,
//     0.28 to 0.31 fringe rms about its mean (uniform: 0.29);
//   - no noise injection, 109 deg/h (outside the zone): 0.002 fringe rms
//     about a mean of 7.5e-3 fringe a cycle (the input: 2.9 fringes/s);
//   - no noise injection, 300 and 400 deg/h (inside): under 5e-4 fringe rms
//     about a mean of 1e-5 (the phase repeats every cycle: locked).
// So the lock is: the step concentrated (rms about its mean under 0.02
// fringe) and no mean drift modulo a fringe (under 5e-4 fringe a cycle:
// 0.18 fringe/s, 6 % of Earth rate on this gyro). Both are exponential
// means over kShift (64 crossings, about 45 ms); the spread starts at a
// uniform one, so a verdict takes about 340 crossings (0.5 s) to form.
//
// The unit: dynamic_lockin_init(), dynamic_lockin_take() (per analysed
// crossing: one form, a few integer operations).
#pragma once

#include <cstdint>

#include "rlg/fw/fixed.hpp"

namespace rlg::fw {

struct DynamicLockinState {
  static constexpr int kShift = 6;                                   ///< exponential means over 2^6 crossings
  static constexpr std::int64_t kMaxSpreadQ32 = 1717987;             ///< (0.02 fringe)^2 in fringes^2 Q.32
  static constexpr std::int64_t kMaxDriftQ32 = 2147484;              ///< 5e-4 fringe a cycle, Q.32
  static constexpr std::int64_t kUniformQ32 = 357913941;             ///< 1/12 fringe^2 (a step spread over the fringe), Q.32
  fringes_q32 last_phase[2] = {0, 0};   ///< the last crossing's phase at t0, per direction (0: maximum, 1: minimum)
  bool have_last[2] = {false, false};
  std::int64_t mean_q32 = 0;            ///< exponential mean of the step modulo a fringe, fringes Q.32
  std::int64_t spread_q32 = kUniformQ32;///< exponential mean of (step - mean)^2, fringes^2 Q.32
  bool locked = false;                  ///< the latest verdict
};

void dynamic_lockin_init(DynamicLockinState& st);

/// One analysed crossing's phase at t0 (`phase_q32`, fringes Q.32, absolute)
/// and direction (+1 minimum, -1 maximum): its step from the last crossing
/// of the same direction, modulo a fringe, updates the means. Returns the
/// verdict: true while the beat phase is locked to the dither.
inline bool dynamic_lockin_take(DynamicLockinState& st, fringes_q32 phase_q32, int direction) {
  const int k = direction > 0 ? 1 : 0;
  if (!st.have_last[k]) {
    st.have_last[k] = true;
    st.last_phase[k] = phase_q32;
    return st.locked;
  }
  // The step modulo a fringe: its low 32 bits as a signed fraction.
  const auto step = static_cast<std::int64_t>(static_cast<std::int32_t>(static_cast<std::uint32_t>(phase_q32 - st.last_phase[k])));
  st.last_phase[k] = phase_q32;
  st.mean_q32 += (step - st.mean_q32) >> DynamicLockinState::kShift;
  const std::int64_t e_q16 = (step - st.mean_q32) >> 16;  // |e| < 2^16: e^2 < 2^32, fringes^2 Q.32
  st.spread_q32 += (e_q16 * e_q16 - st.spread_q32) >> DynamicLockinState::kShift;
  const std::int64_t drift = st.mean_q32 < 0 ? -st.mean_q32 : st.mean_q32;
  st.locked = st.spread_q32 < DynamicLockinState::kMaxSpreadQ32 && drift < DynamicLockinState::kMaxDriftQ32;
  return st.locked;
}

}  // namespace rlg::fw
