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
//
// The unit, in the manner of CMSIS-DSP's _init / block / reference triples:
//   updown_counter_init()       zero the state;
//   updown_counter_block()      the block kernel the pipeline runs: counts a
//                               block, stores every pair with its count in
//                               the sample ring, and widens the channels'
//                               code range (the signal monitor's input);
//   updown_counter_block_ref()  the plain reference form on the same state:
//                               counter_step() on one sample at a time.
// A test proves the two equal bit for bit (tests/firmware/test_updown_counter.cpp).
#pragma once

#include <cstdint>

#include "rlg/fw/sample_ring.hpp"
#include "rlg/fw/signal_monitor.hpp"

namespace rlg::fw {

/// The counter's thresholds: each channel's estimated offset, in ADC codes
/// (the front end's correction; 0 before its first solve).
struct CounterThresholds {
  std::int16_t thr1 = 0;
  std::int16_t thr2 = 0;
};

struct UpDownCounterState {
  std::int64_t count_x4 = 0;   ///< counts (quarter fringes) since start; int64 never wraps (10^6 counts/s for 2.9e5 years)
  std::uint32_t prev_code = 0; ///< the last sample's sign code (counter_code()), 0..3
  std::uint32_t skips = 0;     ///< two-quadrant jumps seen (each flagged); wraps after 2^32
  bool primed = false;         ///< false until a first sample set `prev_code` (after init or a gap)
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
/// 0 no change; a two-quadrant jump is 0 here and 1 in kCounterSkip. The
/// block kernel's table.
inline constexpr std::int8_t kCounterStep[16] = {
    // code now: 0   1   2   3        previous code (its quadrant)
    0, +1, -1, 0,   // 0 (q0): 1 = q1 up, 2 = q3 down, 3 = q2 skip
    -1, 0, 0, +1,   // 1 (q1): 0 = q0 down, 3 = q2 up, 2 = q3 skip
    +1, 0, 0, -1,   // 2 (q3): 0 = q0 up, 3 = q2 down, 1 = q1 skip
    0, -1, +1, 0,   // 3 (q2): 1 = q1 down, 2 = q3 up, 0 = q0 skip
};
inline constexpr std::uint8_t kCounterSkip[16] = {0, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 0};

/// One quadrant step (the reference arithmetic): from quadrant `prev` to
/// `now`, +1 up, -1 down, 0 unchanged or a two-quadrant jump (`skip` set).
inline int counter_step(std::uint32_t prev, std::uint32_t now, bool& skip) {
  const std::uint32_t d = (now - prev) & 3U;
  skip = d == 2;
  return d == 1 ? 1 : (d == 3 ? -1 : 0);
}

void updown_counter_init(UpDownCounterState& st);

/// Take the first sample after init or a gap as the reference: its code
/// becomes `prev_code`; at the start of the stream (`stream_start`) the
/// count is set to its quadrant, so count and phase agree (mod 4) from then
/// on. A primed counter is left alone.
inline void updown_counter_prime(UpDownCounterState& st, std::int16_t ch1, std::int16_t ch2, CounterThresholds thr,
                                 bool stream_start);

/// Block kernel. Counts `pairs` interleaved sample pairs (ch1, ch2, ...)
/// from `in`, the first being stream sample `first`, and stores each pair
/// with its count at ring[(first + i) & kRingMask] (a block may wrap the ring
/// once: pairs <= kMaxBlockSamples). Sets `range` to the block's codes
/// (pairs >= 1). The state must be primed.
///
/// Scaling: the running count is kept in its low 32 bits inside the block
/// (a block moves it by at most +-pairs) and restored to int64 at the end.
/// With the DSP extension one QSUB16 gives both sign codes (saturated, so
/// right for 16-bit codes too) and SSUB16/SEL track both channels' minimum
/// and maximum in the same loop; the portable form computes the same values
/// with a separate vectorisable range pass (channel_range_block()).
inline void updown_counter_block(UpDownCounterState& st, CounterThresholds thr, const std::int16_t* in,
                                 std::uint32_t pairs, std::uint64_t first, RingEntry* ring, ChannelRange& range);

/// Reference form of updown_counter_block(): one sample at a time through
/// counter_step() on quadrants, the range by channel_range_ref() from
/// empty. Same state, same ring entries, same range, bit for bit.
void updown_counter_block_ref(UpDownCounterState& st, CounterThresholds thr, const std::int16_t* in,
                              std::uint32_t pairs, std::uint64_t first, RingEntry* ring, ChannelRange& range);

/// The rare path after a piece of samples raised the skip count: the first
/// and last of stream samples [first, first + pairs) (their ring entries)
/// where the sign code jumped two quadrants, against `thr` and the code
/// `prev_code` of the sample before (`first_skip` > `last_skip` when none).
/// Plain loop: it runs only on a piece that skipped.
void updown_counter_find_skips(const RingEntry* ring, std::uint64_t first, std::uint32_t pairs, CounterThresholds thr,
                               std::uint32_t prev_code, std::uint64_t& first_skip, std::uint64_t& last_skip);

// --- implementation (inline: once per block; the per-sample loop,
// detail::count_run(), is in updown_counter.cpp) ------------------------------

namespace detail {
/// The kernel's running state across the (one or two) contiguous ring runs
/// of a block: the low 32 bits of the count, the previous sign code, the
/// skips, and the channels' range (packed on the DSP path: ch1 in the low
/// half, ch2 in the high half).
struct CountRun {
  std::uint32_t count;
  std::uint32_t prev;
  std::uint32_t skips;
#if defined(__ARM_FEATURE_DSP)
  std::uint32_t lo, hi;
#endif
};
/// The per-sample loop over one contiguous run of ring entries.
void count_run(CountRun& r, const std::int16_t* in, RingEntry* out, std::uint32_t len, CounterThresholds thr,
               ChannelRange& range);
}  // namespace detail

inline void updown_counter_block(UpDownCounterState& st, CounterThresholds thr, const std::int16_t* in, std::uint32_t pairs,
                          std::uint64_t first, RingEntry* ring, ChannelRange& range) {
  const std::int64_t c0 = st.count_x4;
  const auto c0lo = static_cast<std::uint32_t>(c0);
  detail::CountRun run{};
  run.count = c0lo;
  run.prev = st.prev_code;
#if defined(__ARM_FEATURE_DSP)
  run.lo = 0x7FFF7FFFU;  // empty: both halves at INT16_MAX
  run.hi = 0x80008000U;  // and at INT16_MIN
#else
  channel_range_reset(range);
#endif
  const std::uint32_t idx0 = static_cast<std::uint32_t>(first) & kRingMask;
  const std::uint32_t seg1 = pairs < kRingSamples - idx0 ? pairs : kRingSamples - idx0;
  detail::count_run(run, in, ring + idx0, seg1, thr, range);
  if (seg1 < pairs) detail::count_run(run, in + 2 * seg1, ring, pairs - seg1, thr, range);
#if defined(__ARM_FEATURE_DSP)
  range.lo1 = static_cast<std::int16_t>(run.lo & 0xFFFFU);
  range.lo2 = static_cast<std::int32_t>(run.lo) >> 16;
  range.hi1 = static_cast<std::int16_t>(run.hi & 0xFFFFU);
  range.hi2 = static_cast<std::int32_t>(run.hi) >> 16;
#endif
  st.count_x4 = c0 + static_cast<std::int32_t>(run.count - c0lo);
  st.prev_code = run.prev & 3U;
  st.skips += run.skips;
}


inline void updown_counter_prime(UpDownCounterState& st, std::int16_t ch1, std::int16_t ch2, CounterThresholds thr,
                          bool stream_start) {
  if (st.primed) return;
  st.prev_code = counter_code(ch1, ch2, thr.thr1, thr.thr2);
  if (stream_start) st.count_x4 = code_quadrant(st.prev_code);
  st.primed = true;
}

}  // namespace rlg::fw
