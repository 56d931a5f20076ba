// The signal monitor: is the interferometer signal there, and inside the
// ADC's range? From each block's code range (the up/down counter's kernel
// tracks it while it counts) it raises
//   - adc_clip: a code at an ADC rail in the block (clipping, saturation);
//   - signal_loss_chN: a channel whose range over one dither half period
//     (in which a dithered beat sweeps every phase) stays under twice the
//     loss threshold (5 % of full scale);
//   - counter_skip: the counter met a two-quadrant jump in the block.
// The front end's own amplitude verdicts (frontend_filter) are combined with
// these by the caller, and so is its ellipse verdict, into
//   - no_valid_signal: the two channels are no quadrature pair of a beat:
//     exactly one of them has lost its signal while the other still swings,
//     for kOneLostSpans half periods in a row (a dead photodiode, a channel
//     stuck at a rail or unplugged), or the front end's last fit found its
//     points on no ellipse (noise). Both channels standing still do not
//     raise it: a locked gyro (the dither stopped) looks the same, and
//     signal_loss_ch1/ch2 and the turnaround watchdog say what is known. The
//     run of half periods lets a gyro that locks as it starts (the phase
//     settling with the time constant 1/W_L, 3.5 ms on the paper gyro, can
//     move one channel and hardly the other for a few half periods) pass.
//
// The unit: signal_monitor_init(), signal_monitor_block() (one call per
// block, on the block's range), and the range kernels channel_range_block()
// (the portable fast form, vectorisable) and channel_range_ref() (the plain
// reference), proven equal bit for bit.
#pragma once

#include <cstdint>

#include "rlg/fw/status.hpp"

namespace rlg::fw {

/// Each channel's minimum and maximum code over some samples. Empty: lo at
/// INT16_MAX, hi at INT16_MIN (channel_range_reset()).
struct ChannelRange {
  std::int32_t lo1, hi1, lo2, hi2;
};

inline void channel_range_reset(ChannelRange& r) {
  r.lo1 = r.lo2 = INT16_MAX;
  r.hi1 = r.hi2 = INT16_MIN;
}

/// Widen `r` to the codes of `pairs` interleaved pairs: 16 lanes (8 pairs)
/// at a time, so the compiler vectorises it. The pipeline's kernel on
/// targets without the DSP extension (updown_counter_block() calls it).
void channel_range_block(const std::int16_t* in, std::uint32_t pairs, ChannelRange& r);

/// Reference form of channel_range_block(): one code at a time.
void channel_range_ref(const std::int16_t* in, std::uint32_t pairs, ChannelRange& r);

struct SignalMonitorState {
  /// Half periods in a row with exactly one channel lost before
  /// no_valid_signal (11 ms at 359 Hz; a settling lock-in lasts ~5 ms).
  static constexpr std::uint32_t kOneLostSpans = 8;
  std::int32_t code_min = 0, code_max = 0;   ///< the ADC's rails
  std::int32_t min_range_codes = 0;          ///< a channel's range over a half period below this: signal lost
  std::uint32_t span_length = 0;             ///< samples per verdict: the nominal dither half period
  ChannelRange span{};                       ///< range over the current span
  std::uint64_t span_samples = 0;
  bool loss1 = false, loss2 = false;         ///< the latest verdicts
  std::uint32_t skips_seen = 0;              ///< the counter's skips at the last block
  std::uint32_t one_lost_spans = 0;          ///< spans in a row with exactly one channel lost (saturates at kOneLostSpans)
  std::uint32_t span_bits = 0;               ///< the verdicts as status bits (loss, no_valid_signal), set per span
};

/// `loss_threshold_codes` is the front end's (5 % of full scale); a
/// channel must span twice that over `half_period_samples`.
void signal_monitor_init(SignalMonitorState& st, std::int32_t code_min, std::int32_t code_max,
                         std::int32_t loss_threshold_codes, std::uint32_t half_period_samples);

/// One block: its code range (from the counter's kernel), its length, and
/// the counter's skip count after it. Updates the span verdicts and returns
/// the bits the block itself raises (status_bits::kAdcClip, kCounterSkip).
/// (Inline: it runs once per block, and its few compares are cheaper than
/// the call on the target.)
inline std::uint32_t signal_monitor_block(SignalMonitorState& st, const ChannelRange& block, std::uint32_t pairs,
                                          std::uint32_t counter_skips);

/// The signal-loss bits (kSignalLossCh1, kSignalLossCh2) of the latest
/// span verdicts, and kNoValidSignal when exactly one channel was lost over
/// the last kOneLostSpans spans, joined with the front end's own verdicts
/// as bits (`frontend_bits`: frontend_status_bits(), the same bits from its
/// amplitudes and its ellipse fit). The verdicts are kept as bits when they
/// are made (per span, per solve), so a block pays one OR.
inline std::uint32_t signal_monitor_loss(const SignalMonitorState& st, std::uint32_t frontend_bits) {
  return st.span_bits | frontend_bits;
}

// --- implementation -------------------------------------------------------

inline std::uint32_t signal_monitor_block(SignalMonitorState& st, const ChannelRange& b, std::uint32_t pairs,
                                   std::uint32_t counter_skips) {
  std::uint32_t flags = 0;
  if (b.lo1 <= st.code_min || b.lo2 <= st.code_min || b.hi1 >= st.code_max || b.hi2 >= st.code_max) {
    flags |= status_bits::kAdcClip;
  }
  ChannelRange& s = st.span;
  s.lo1 = b.lo1 < s.lo1 ? b.lo1 : s.lo1;
  s.hi1 = b.hi1 > s.hi1 ? b.hi1 : s.hi1;
  s.lo2 = b.lo2 < s.lo2 ? b.lo2 : s.lo2;
  s.hi2 = b.hi2 > s.hi2 ? b.hi2 : s.hi2;
  st.span_samples += pairs;
  if (st.span_samples >= st.span_length) {
    st.loss1 = s.hi1 - s.lo1 < st.min_range_codes;
    st.loss2 = s.hi2 - s.lo2 < st.min_range_codes;
    if (st.loss1 == st.loss2) {
      st.one_lost_spans = 0;
    } else if (st.one_lost_spans < SignalMonitorState::kOneLostSpans) {
      ++st.one_lost_spans;
    }
    st.span_bits = (st.loss1 ? status_bits::kSignalLossCh1 : 0U) | (st.loss2 ? status_bits::kSignalLossCh2 : 0U) |
                   (st.one_lost_spans >= SignalMonitorState::kOneLostSpans ? status_bits::kNoValidSignal : 0U);
    s.lo1 = s.lo2 = INT32_MAX;
    s.hi1 = s.hi2 = INT32_MIN;
    st.span_samples = 0;
  }
  if (counter_skips != st.skips_seen) {
    st.skips_seen = counter_skips;
    flags |= status_bits::kCounterSkip;
  }
  return flags;
}



}  // namespace rlg::fw
