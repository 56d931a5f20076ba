// The signal monitor: is the interferometer signal there, and inside the
// ADC's range? From the code range of the samples (the up/down counter's
// kernel tracks it while it counts) it raises
//   - adc_clip: a code at an ADC rail (clipping, saturation), at the
//     samples that hold it;
//   - signal_loss_chN: a channel whose range over one dither half period
//     (in which a dithered beat sweeps every phase) stays under twice the
//     loss threshold (5 % of full scale).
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
// The verdicts lie on the stream's samples, not on the ADC's blocks: the
// spans are whole frames of the stream (kFrameSamples, sample_ring.hpp), so
// the same samples give the same verdicts at the same samples whatever the
// block sizes.
//
// The unit: signal_monitor_init(), signal_monitor_take() (per piece of
// samples, on its range), signal_monitor_frame() (per frame: the span
// verdicts), signal_monitor_find_clip() (the rare path that finds clipped
// samples), and the range kernels channel_range_block() (the portable fast
// form, vectorisable) and channel_range_ref() (the plain reference), proven
// equal bit for bit.
#pragma once

#include <cstdint>

#include "rlg/fw/sample_ring.hpp"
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
  std::int32_t min_range_codes = 0;          ///< a channel's range over a span below this: signal lost
  std::uint32_t span_frames = 0;             ///< frames per verdict: the nominal dither half period, rounded up
  std::uint32_t frames_in_span = 0;          ///< frames of the current span seen
  ChannelRange span{};                       ///< range over the current span
  std::uint64_t span_start = 0;              ///< the current span's first sample
  std::uint64_t prev_span_start = 0;         ///< the span before it (a verdict covers both: the onset may lie there)
  bool loss1 = false, loss2 = false;         ///< the latest verdicts
  std::uint32_t one_lost_spans = 0;          ///< spans in a row with exactly one channel lost (saturates at kOneLostSpans)
  std::uint32_t span_bits = 0;               ///< the latest verdicts as status bits (loss, no_valid_signal)
};

/// `loss_threshold_codes` is the front end's (5 % of full scale); a
/// channel must span twice that over a span of `half_period_samples`
/// rounded up to whole frames of kFrameSamples (the pipeline's unit of
/// block-level work, so the spans lie on the same samples whatever the
/// ADC's block sizes).
void signal_monitor_init(SignalMonitorState& st, std::int32_t code_min, std::int32_t code_max,
                         std::int32_t loss_threshold_codes, std::uint32_t half_period_samples);

/// Widen the current span by a piece of samples' code range (from the
/// counter's kernel). Returns true when a code of the piece is at an ADC
/// rail: the caller finds the clipped samples (signal_monitor_find_clip())
/// and flags them. (Inline: once per piece, a few compares.)
inline bool signal_monitor_take(SignalMonitorState& st, const ChannelRange& piece);

/// The end of a frame (at stream sample `frame_end`, the frame's samples
/// all taken). When it completes a span, the span's verdicts are made:
/// kSignalLossCh1/Ch2 for a channel whose range stayed under the
/// threshold, kNoValidSignal when exactly one channel was lost over the
/// last kOneLostSpans spans. Returns the verdict bits (0 when no span
/// closed or nothing was lost) and sets `[from, frame_end)` to the samples
/// they concern: the span judged and the one before it (a loss that began
/// inside the earlier span did not bring its range under the threshold).
/// The verdicts also stand for the span that follows (signal_monitor_loss():
/// a recovery inside it does not show until it closes).
inline std::uint32_t signal_monitor_frame(SignalMonitorState& st, std::uint64_t frame_end, std::uint64_t& from);

/// The verdict bits that stand (the latest span's), joined with the front
/// end's own verdicts as bits (`frontend_bits`: frontend_status_bits(),
/// the same bits from its amplitudes and its ellipse fit). The pipeline
/// charges them to every frame until the next verdict.
inline std::uint32_t signal_monitor_loss(const SignalMonitorState& st, std::uint32_t frontend_bits) {
  return st.span_bits | frontend_bits;
}

/// The rare path after signal_monitor_take() found a rail: the first and
/// last of the ring entries of stream samples [first, first + pairs) with a
/// code at a rail (`first_clip` > `last_clip` when none). Plain loop: it
/// runs only on a piece that clipped.
void signal_monitor_find_clip(const SignalMonitorState& st, const RingEntry* ring, std::uint64_t first,
                              std::uint32_t pairs, std::uint64_t& first_clip, std::uint64_t& last_clip);

// --- implementation -------------------------------------------------------

inline bool signal_monitor_take(SignalMonitorState& st, const ChannelRange& b) {
  ChannelRange& s = st.span;
  s.lo1 = b.lo1 < s.lo1 ? b.lo1 : s.lo1;
  s.hi1 = b.hi1 > s.hi1 ? b.hi1 : s.hi1;
  s.lo2 = b.lo2 < s.lo2 ? b.lo2 : s.lo2;
  s.hi2 = b.hi2 > s.hi2 ? b.hi2 : s.hi2;
  return b.lo1 <= st.code_min || b.lo2 <= st.code_min || b.hi1 >= st.code_max || b.hi2 >= st.code_max;
}

inline std::uint32_t signal_monitor_frame(SignalMonitorState& st, std::uint64_t frame_end, std::uint64_t& from) {
  if (++st.frames_in_span < st.span_frames) return 0;
  ChannelRange& s = st.span;
  // A span that saw no samples (a gap over all of it) judges nothing.
  if (s.hi1 >= s.lo1) {
    st.loss1 = s.hi1 - s.lo1 < st.min_range_codes;
    st.loss2 = s.hi2 - s.lo2 < st.min_range_codes;
    if (st.loss1 == st.loss2) {
      st.one_lost_spans = 0;
    } else if (st.one_lost_spans < SignalMonitorState::kOneLostSpans) {
      ++st.one_lost_spans;
    }
    st.span_bits = (st.loss1 ? status_bits::kSignalLossCh1 : 0U) | (st.loss2 ? status_bits::kSignalLossCh2 : 0U) |
                   (st.one_lost_spans >= SignalMonitorState::kOneLostSpans ? status_bits::kNoValidSignal : 0U);
  }
  from = st.prev_span_start;
  st.prev_span_start = st.span_start;
  st.span_start = frame_end;
  st.frames_in_span = 0;
  channel_range_reset(s);
  return st.span_bits;
}

}  // namespace rlg::fw
