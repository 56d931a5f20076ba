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
  std::int64_t count_x4 = 0;   ///< counts (quarter fringes) since start
  std::uint32_t quadrant = 0;  ///< 0..3, last sample's
  std::uint32_t skips = 0;     ///< two-quadrant jumps seen (each flagged)
  bool primed = false;         ///< false until the first sample set `quadrant`
};

/// Quadrant 0..3 of a sample against the thresholds.
inline std::uint32_t counter_quadrant(std::int16_t ch1, std::int16_t ch2, std::int16_t thr1, std::int16_t thr2) {
  // Index = (ch1 < thr1) * 2 + (ch2 < thr2): (+,+)=0 -> 0, (+,-)=1 -> 1, (-,+)=2 -> 3, (-,-)=3 -> 2.
  constexpr std::uint32_t kLut = (0U << 0) | (1U << 2) | (3U << 4) | (2U << 6);
  const std::uint32_t idx = (static_cast<std::uint32_t>(ch1 < thr1) << 1) | static_cast<std::uint32_t>(ch2 < thr2);
  return (kLut >> (2 * idx)) & 3U;
}

/// Count one sample. Returns the step (-1, 0, +1); a two-quadrant jump
/// returns 0 and increments `skips`.
inline int counter_step(UpDownCounterState& st, std::uint32_t quadrant) {
  const std::uint32_t d = (quadrant - st.quadrant) & 3U;
  st.quadrant = quadrant;
  // d: 0 -> 0, 1 -> +1, 2 -> skip, 3 -> -1
  const int step = static_cast<int>((0x0000F010U >> (4 * d)) & 0xFU);  // nibbles for d = 0..3: 0, 1, 0, 15
  const int s = step == 15 ? -1 : step;
  st.skips += d == 2 ? 1U : 0U;
  st.count_x4 += s;
  return s;
}

}  // namespace rlg::fw
