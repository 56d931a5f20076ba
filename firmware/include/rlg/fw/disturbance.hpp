// Recovery after a disturbance: which of the stream's samples were lately
// disturbed (clipped, a channel lost, missing, a counter skip, the dither
// stopped, ...), so that what was measured on them teaches no estimate and
// the records that rest on it say so.
//
// Every status condition the pipeline charges to samples (pipeline.cpp,
// charge()) that makes them unfit to learn from is noted here. A crossing
// whose window meets them then does not feed the dither-timing estimates,
// its sync sample is marked near a disturbance (the records interpolated
// from it carry status_bits::kSettling), and the front end's next fit is
// discarded while a clean one is in force (frontend_note_disturbance()).
// So nothing that a disturbance touched needs to converge again, and what
// it touched is flagged.
//
// One range is kept: disturbances close together (within a ring of
// samples, the oldest a window can reach) merge into one, a later one
// replaces an old one no window can reach any more.
#pragma once

#include <cstdint>

#include "rlg/fw/sample_ring.hpp"
#include "rlg/fw/status.hpp"

namespace rlg::fw {

/// The status bits that mark samples as unfit to learn from.
inline constexpr std::uint32_t kDisturbanceBits =
    status_bits::kAdcClip | status_bits::kSignalLossCh1 | status_bits::kSignalLossCh2 | status_bits::kDitherStopped |
    status_bits::kAboveDitherBias | status_bits::kSampleGap | status_bits::kCounterSkip |
    status_bits::kNoValidSignal;

struct DisturbanceState {
  std::uint64_t from = 0;   ///< the latest disturbed samples: [from, until)
  std::uint64_t until = 0;
  bool any = false;
};

/// Samples [from, until) were disturbed; the stream is at sample `now`.
inline void disturbance_note(DisturbanceState& st, std::uint64_t from, std::uint64_t until, std::uint64_t now) {
  if (until <= from) return;
  if (!st.any || st.until + kRingSamples < now) {
    st.from = from;
    st.until = until;
    st.any = true;
    return;
  }
  if (from < st.from) st.from = from;
  if (until > st.until) st.until = until;
}

/// Do samples [from, until) meet the disturbed ones?
inline bool disturbance_meets(const DisturbanceState& st, std::uint64_t from, std::uint64_t until) {
  return st.any && from < st.until && until > st.from;
}

}  // namespace rlg::fw
