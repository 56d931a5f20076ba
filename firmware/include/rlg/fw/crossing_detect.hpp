// Stage 2 of Fig. 1: lock-crossing (dither turnaround) detection.
//
// The beat's rotation direction is the direction the x4 counter moves. At a
// turnaround the phase reaches an extreme (a maximum or a minimum) and the
// counter turns back. The trigger tracks the running extreme of the count
// and fires once the count has come back `hysteresis` counts from it, which
// noise chatter of a count or two cannot do. It reports the sample index of
// the extreme; the crossing analysis then finds the zero-rate instant
// precisely on a window of samples around it.
#pragma once

#include <cstdint>

namespace rlg::fw {

struct TurnaroundTriggerState {
  std::int64_t extreme = 0;          ///< running max (rising) or min (falling) of the count
  std::uint64_t extreme_sample = 0;  ///< first sample at the extreme count
  std::uint64_t extreme_last = 0;    ///< last sample at the extreme count
  std::int64_t lo = 0, hi = 0;       ///< start-up: range seen before the direction is known
  std::uint64_t lo_sample = 0, hi_sample = 0;
  std::uint64_t reported_sample = 0; ///< the extreme the last firing reported
  std::int32_t hysteresis = 8;       ///< counts
  int direction = 0;                 ///< +1 rising, -1 falling, 0 not yet known
  bool started = false;
};

inline void trigger_init(TurnaroundTriggerState& st, std::int32_t hysteresis_counts) {
  st = TurnaroundTriggerState{};
  st.hysteresis = hysteresis_counts;
}

/// Feed one sample's count. Returns +1 when a phase maximum was confirmed,
/// -1 for a minimum, 0 otherwise; the middle of the samples that held the
/// extreme count is then in `reported_sample` (the phase is symmetric about
/// the turnaround, so that middle is within a few samples of it). The first
/// extreme after start-up is not reported (it may be the start itself).
inline int trigger_update(TurnaroundTriggerState& st, std::int64_t count, std::uint64_t n) {
  if (st.direction > 0) {
    if (count > st.extreme) {
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
    } else if (count == st.extreme) {
      st.extreme_last = n;
    } else if (count < st.extreme - st.hysteresis) {
      st.reported_sample = st.extreme_sample + (st.extreme_last - st.extreme_sample) / 2;
      st.direction = -1;
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
      return +1;
    }
    return 0;
  }
  if (st.direction < 0) {
    if (count < st.extreme) {
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
    } else if (count == st.extreme) {
      st.extreme_last = n;
    } else if (count > st.extreme + st.hysteresis) {
      st.reported_sample = st.extreme_sample + (st.extreme_last - st.extreme_sample) / 2;
      st.direction = +1;
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
      return -1;
    }
    return 0;
  }
  if (!st.started) {
    st.started = true;
    st.lo = st.hi = count;
    st.lo_sample = st.hi_sample = n;
  }
  if (count > st.hi) {
    st.hi = count;
    st.hi_sample = n;
  }
  if (count < st.lo) {
    st.lo = count;
    st.lo_sample = n;
  }
  if (st.hi - st.lo > st.hysteresis) {
    // Moving away from whichever extreme came first.
    st.direction = st.hi_sample > st.lo_sample ? +1 : -1;
    st.extreme = st.direction > 0 ? st.hi : st.lo;
    st.extreme_sample = st.extreme_last = st.direction > 0 ? st.hi_sample : st.lo_sample;
  }
  return 0;
}

}  // namespace rlg::fw
