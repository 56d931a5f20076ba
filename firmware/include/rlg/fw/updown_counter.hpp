// Stage 5 of Fig. 1: the up/down counter. Quadrature demodulation of the two
// photodiode signals, x4 counts per fringe: one count per quarter fringe.
//
// Each sample's quadrant comes from the signs of the two channels against
// their thresholds (the estimated offsets). With ch1 ~ sin psi and
// ch2 ~ cos psi: (+,+) quadrant 0, (+,-) 1, (-,-) 2, (-,+) 3, so psi
// increasing counts up. A change by two quadrants between samples cannot be
// resolved (noise or aliasing): it is counted as nothing and flagged.
// Sub-count interpolation (the fine phase from the corrected samples) lives
// with the crossing analysis and the sync stage, which need it only at the
// instants they sample.
#pragma once

#include <cstdint>

namespace rlg::fw {

struct UpDownCounterState {
  std::int64_t count_x4 = 0;   ///< counts (quarter fringes) since start; int64 never wraps (10^6 counts/s for 2.9e5 years)
  std::uint32_t quadrant = 0;  ///< 0..3, last sample's
  std::uint32_t skips = 0;     ///< two-quadrant jumps seen (each flagged)
  bool primed = false;         ///< false until the first sample set `quadrant`
};

/// Sign code of a sample: bit 1 = (ch1 < thr1), bit 0 = (ch2 < thr2). With
/// ch1 ~ sin psi and ch2 ~ cos psi the quadrants 0, 1, 2, 3 have the codes
/// 0, 1, 3, 2.
inline std::uint32_t counter_code(std::int16_t ch1, std::int16_t ch2, std::int16_t thr1, std::int16_t thr2) {
  return (static_cast<std::uint32_t>(ch1 < thr1) << 1) | static_cast<std::uint32_t>(ch2 < thr2);
}

/// Quadrant 0..3 of a sign code.
inline std::uint32_t code_quadrant(std::uint32_t code) {
  constexpr std::uint32_t kLut = (0U << 0) | (1U << 2) | (3U << 4) | (2U << 6);  // code 0,1,2,3 -> 0,1,3,2
  return (kLut >> (2 * code)) & 3U;
}

/// Quadrant 0..3 of a sample against the thresholds.
inline std::uint32_t counter_quadrant(std::int16_t ch1, std::int16_t ch2, std::int16_t thr1, std::int16_t thr2) {
  return code_quadrant(counter_code(ch1, ch2, thr1, thr2));
}

/// Steps indexed by (previous code << 2) | code: +1 one quadrant up, -1 down,
/// 0 no change; a two-quadrant jump is 0 here and 1 in kCounterSkip.
inline constexpr std::int8_t kCounterStep[16] = {
    // code now: 0   1   2   3        previous code (its quadrant)
    0, +1, -1, 0,   // 0 (q0): 1 = q1 up, 2 = q3 down, 3 = q2 skip
    -1, 0, 0, +1,   // 1 (q1): 0 = q0 down, 3 = q2 up, 2 = q3 skip
    +1, 0, 0, -1,   // 2 (q3): 0 = q0 up, 3 = q2 down, 1 = q1 skip
    0, -1, +1, 0,   // 3 (q2): 1 = q1 down, 2 = q3 up, 0 = q0 skip
};
inline constexpr std::uint8_t kCounterSkip[16] = {0, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 0};

/// Count one sample given its sign code (the fast path of the pipeline).
inline void counter_step_code(UpDownCounterState& st, std::uint32_t code) {
  const std::uint32_t idx = (st.quadrant << 2) | code;  // here `quadrant` holds the previous *code*
  st.count_x4 += kCounterStep[idx];
  st.skips += kCounterSkip[idx];
  st.quadrant = code;
}

/// Count one sample given its quadrant (reference form). Returns the step
/// (-1, 0, +1); a two-quadrant jump returns 0 and increments `skips`.
inline int counter_step(UpDownCounterState& st, std::uint32_t quadrant) {
  const std::uint32_t d = (quadrant - st.quadrant) & 3U;
  st.quadrant = quadrant;
  const int s = d == 1 ? 1 : (d == 3 ? -1 : 0);
  st.skips += d == 2 ? 1U : 0U;
  st.count_x4 += s;
  return s;
}

}  // namespace rlg::fw
