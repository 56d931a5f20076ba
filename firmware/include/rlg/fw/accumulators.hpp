// Stage 4 of Fig. 1: acc1 and acc2, the running sums of the P1 and P2 terms
// over all crossings (samples, Q.16; int64 lasts ~10^9 s at 718 crossings/s).
#pragma once

#include <cstdint>

namespace rlg::fw {

struct AccumulatorState {
  std::int64_t acc1_q16 = 0;
  std::int64_t acc2_q16 = 0;
  std::uint64_t crossings = 0;
};

inline void accumulators_add(AccumulatorState& st, std::int64_t p1_q16, std::int64_t p2_q16) {
  st.acc1_q16 += p1_q16;
  st.acc2_q16 += p2_q16;
  ++st.crossings;
}

}  // namespace rlg::fw
