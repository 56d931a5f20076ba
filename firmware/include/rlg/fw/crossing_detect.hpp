// Stage 2 of Fig. 1: lock-crossing (dither turnaround) detection.
//
// The beat's rotation direction is the direction the x4 counter moves. At a
// turnaround the phase reaches an extreme (a maximum or a minimum) and the
// counter turns back. The trigger tracks the running extreme of the count
// and fires once the count has come back `hysteresis` counts from it, which
// noise chatter of a count or two cannot do. It reports the sample index of
// the extreme; the crossing analysis then finds the zero-rate instant
// precisely on a window of samples around it. The trigger looks at every 4th
// sample (stream index a multiple of 4): a turnaround's extreme count lasts
// tens of samples, so 4-sample resolution loses nothing.
//
// The unit also keeps what follows from the turnarounds' timing: the windows
// waiting for their samples, the dither half period measured from the
// analysed turnarounds (the harmonic fit needs w_d to 1e-7), the
// turnarounds' offset from the dither extremes (the fit's window shrinks
// with it), the watchdog that says when turnarounds stopped coming (the
// dither stopped, or the input exceeds the dither bias), and the dither
// frequency check: each
// firing closes a whole dither period since the firing before the last one
// (a maximum to a maximum, a minimum to a minimum: immune to the alternating
// spacing an input rate gives), and a period more than 5 % from the nominal
// one in frequency and within 1/16 of the period before it (regular, as a
// dither is and noise's turnarounds are not) counts against it; when 12 of
// the last 16 periods do, the dither frequency is off (a wrong sample rate
// or nominal frequency).
// Whole periods from the trigger's extremes need no crossing analysis and
// are not limited to a factor 2 of nominal, as the half period that feeds
// the analysis is.
//
// Block kernel and reference (the CMSIS-DSP triple):
//   crossing_detect_init()   the state;
//   trigger_block()          the kernel the pipeline runs on the counts the
//                            counter stored in the ring: 32-bit compares, the
//                            extreme's samples kept as ring pointers;
//   trigger_block_ref()      trigger_update() on every 4th sample, the same
//                            state bit for bit (tests/firmware/test_crossing_detect.cpp).
#pragma once

#include <cstdint>

#include "rlg/fw/fixed.hpp"
#include "rlg/fw/sample_ring.hpp"
#include "rlg/fw/status.hpp"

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

/// A confirmed turnaround whose window is waiting for its samples.
struct PendingWindow {
  std::uint64_t centre;  ///< the middle of the samples that held the extreme count
  int direction;         ///< expected crossing direction: +1 phase minimum, -1 maximum
};

struct CrossingDetectState {
  static constexpr std::uint32_t kMaxPending = 8;
  TurnaroundTriggerState trigger;
  PendingWindow pending[kMaxPending];
  std::uint32_t n_pending = 0;
  std::uint64_t last_fire_sample = 0;   ///< last time the trigger fired
  std::int64_t count_at_last_fire = 0;  ///< the count then
  // Dither timing from the analysed turnarounds.
  samples_q16 last_t0_q16 = 0;          ///< the previous turnaround's zero-rate instant
  samples_q16 last2_t0_q16 = 0;         ///< the one before
  std::uint32_t t0_count = 0;           ///< turnarounds analysed (saturates at 2)
  std::uint32_t clean_t0s = 0;          ///< of the last two, how many in a row were clean (learnt from)
  samples_q16 half_period_q16 = 0;      ///< measured dither half period (IIR), samples Q.16
  std::int64_t half_period_q32 = 0;     ///< the same in the IIR's own precision, samples Q.32
  std::uint32_t half_period_updates = 0;///< IIR updates so far (the gear; saturates at 2^16)
  samples_q16 turn_offset_q16 = 0;      ///< the turnarounds' offset from the dither extremes (IIR), samples Q.16
  std::int64_t last_dd_q48 = 0;         ///< |phi''| of the last analysed turnaround, fringes / sample^2 Q.48 (the unwrap's prediction)
  // The dither amplitude from the turnarounds' |phi''| (harmonic dither:
  // K A w_d^2): a running mean of clean turnarounds', gear-shifted like the
  // half period down to 1/1024.
  std::int64_t dd_mean_q48 = 0;         ///< running mean of |phi''|, Q.48
  std::uint32_t dd_updates = 0;         ///< its updates so far (the gear; saturates at 2^16)
  std::uint32_t half_period_nominal = 0;///< fs / (2 f_d), samples
  // Dither frequency check, on the trigger's extremes (low 32 bits of the
  // sample index: whole periods are far shorter than 2^32 samples).
  static constexpr std::uint32_t kPeriodHistory = 16;  ///< whole periods judged together
  static constexpr std::uint32_t kPeriodsOff = 12;     ///< of them off by > 5 %: the frequency is off
  std::uint32_t extreme_prev = 0, extreme_prev2 = 0;   ///< the last two firings' extremes
  std::uint32_t period_lo = 0;          ///< whole periods in [period_lo, period_lo + period_span] are within 5 %
  std::uint32_t period_span = 0;
  std::uint32_t period_history = 0;     ///< one bit per whole period, newest in bit 0: 1 = off by > 5 % (and regular)
  std::uint32_t periods_off = 0;        ///< set bits among the newest kPeriodHistory of period_history
  std::uint32_t period_last = 0;        ///< the latest whole period, samples (also for the message of a tool)
  bool frequency_off = false;           ///< periods_off >= kPeriodsOff
};

void trigger_init(TurnaroundTriggerState& st, std::int32_t hysteresis_counts);

/// Feed one sample's count (the reference form). Returns +1 when a phase
/// maximum was confirmed, -1 for a minimum, 0 otherwise; the middle of the
/// samples that held the extreme count is then in `reported_sample` (the
/// phase is symmetric about the turnaround, so that middle is within a few
/// samples of it). The first extreme after start-up is not reported (it may
/// be the start itself).
int trigger_update(TurnaroundTriggerState& st, std::int64_t count, std::uint64_t n);

void crossing_detect_init(CrossingDetectState& st, std::int32_t hysteresis_counts, std::uint32_t half_period_nominal);

/// Block kernel: the trigger on the ring entries of stream samples
/// [first, first + pairs) whose index is a multiple of 4 (the counter has
/// stored them). `count_base` is the count before the block's first sample
/// (the full counts are restored from the entries' low 32 bits against it; a
/// block moves the count by at most +-pairs). Each firing queues a window
/// (dropped when kMaxPending are waiting) and is remembered for the
/// watchdog. In 32-bit arithmetic while the direction is known: the count
/// stays within the hysteresis of the extreme, so the low 32 bits of both
/// compare exactly.
void trigger_block(CrossingDetectState& st, const RingEntry* ring, std::uint64_t first, std::uint32_t pairs,
                   std::int64_t count_base);

/// Reference form of trigger_block(): trigger_update() on each 4th sample.
void trigger_block_ref(CrossingDetectState& st, const RingEntry* ring, std::uint64_t first, std::uint32_t pairs,
                       std::int64_t count_base);

/// Take the windows whose samples are in, `reach` samples on either side of
/// the centre (the analysis window and the room its centre may move):
/// calls `ready(window, analysable)` for each pending window with
/// centre + reach < n_next, in order, and keeps the others; `analysable` is
/// false when part of the window left the ring or precedes the stream.
template <typename F>
void crossing_detect_take_ready(CrossingDetectState& st, std::uint64_t n_next, std::uint32_t reach, F&& ready) {
  const std::uint64_t R = reach;
  std::uint32_t kept = 0;
  for (std::uint32_t k = 0; k < st.n_pending; ++k) {
    const PendingWindow p = st.pending[k];
    if (p.centre + R < n_next) {
      ready(p, p.centre >= R && p.centre + kRingSamples > n_next + R);
    } else {
      st.pending[kept++] = p;
    }
  }
  st.n_pending = kept;
}

/// Forget the waiting windows (a gap in the samples: they cannot complete).
inline void crossing_detect_drop_pending(CrossingDetectState& st) { st.n_pending = 0; }

/// An analysed turnaround's zero-rate instant: updates the measured dither
/// half period from whole periods (turnaround k to k-2, immune to the
/// alternating spacing a large input rate gives), the turnarounds' offset
/// from the dither extremes (half the alternation of consecutive spacings)
/// and the turnaround history. The half period's IIR is gear-shifted: gain
/// 2^-k with 2^k <= updates + 1 (about a running mean of the measurements)
/// down to 1/1024 (1.4 s at 718 turnarounds/s), in Q.32 so its truncation
/// does not bias it; a spacing is taken within a factor 2 of nominal, and
/// once the gain is 1/16 or less within 1/16 of the estimate (a missed
/// turnaround's 1.5 half periods are not). The offset's IIR has gain 1/16.
/// Without `learn` (a turnaround whose window met disturbed samples) only
/// the history moves on: the estimates keep what clean turnarounds taught
/// them, so nothing needs to converge again after a disturbance.
inline void dither_timing_update(CrossingDetectState& st, samples_q16 t0_q16, bool learn = true);

/// The dither amplitude check on an analysed turnaround's |phi''|
/// (`abs_dd_q48`): true when it is under half the running mean of clean
/// turnarounds' (the dither ringing down as it stops, or building up
/// again; noise injection moves it by a few percent, an input at 87 % of
/// the bias by half). A low one, or one without `learn` (its window met
/// disturbed samples), does not move the mean; before 16 clean turnarounds
/// there is no mean to judge by and nothing is low.
inline bool dither_amplitude_low(CrossingDetectState& st, std::int64_t abs_dd_q48, bool learn);

/// The turnaround watchdog at the end of a block that ends before sample
/// `n`, with the count `count_now`: no firing for four nominal half periods
/// means the dither stopped (status_bits::kDitherStopped) or, when the
/// counter ran more than 256 counts meanwhile, an input above the dither
/// bias (kAboveDitherBias). While turnarounds come: kDitherFrequencyOff when
/// the frequency check says so and `signal_valid` (the front end holds a
/// correction: the turnarounds are a beat's, not noise's), else 0.
inline std::uint32_t turnaround_watchdog(const CrossingDetectState& st, std::uint64_t n, std::int64_t count_now,
                                         bool signal_valid);

/// The dither frequency the check measured last (one whole period, good to
/// a few samples in thousands), milli-Hz, at sample rate `fs_hz`; 0 before
/// any.
inline std::uint64_t dither_measured_millihz(const CrossingDetectState& st, std::uint32_t fs_hz) {
  return st.period_last == 0 ? 0 : (std::uint64_t{fs_hz} * 1000U + st.period_last / 2) / st.period_last;
}

// --- implementation (inline: once per block or per crossing) ----------------

inline void dither_timing_update(CrossingDetectState& st, samples_q16 t0_q16, bool learn) {
  const samples_q16 h = st.half_period_q16;
  // Clean turnarounds in a row before this one: a spacing is learnt from
  // only when both of its ends are clean.
  const std::uint32_t clean = learn ? st.clean_t0s : 0;
  if (clean >= 1) {
    const samples_q16 dev = t0_q16 - st.last_t0_q16 - h;  // +-2 offset, alternating
    const samples_q16 adev = dev < 0 ? -dev : dev;
    if (adev < 3 * (h / 4)) st.turn_offset_q16 += (adev / 2 - st.turn_offset_q16) >> 4;  // not a missed turnaround
  }
  if (clean >= 2) {
    const samples_q16 half = (t0_q16 - st.last2_t0_q16) / 2;
    const samples_q16 nominal = static_cast<samples_q16>(st.half_period_nominal) << 16;
    const std::uint32_t m = st.half_period_updates + 1;
    int k = 0;
    while (k < 10 && (2U << k) <= m) ++k;
    const samples_q16 d = half - h;
    const bool plausible = half > nominal / 2 && half < nominal * 2 && (k < 4 || (d < h / 16 && d > -h / 16));
    if (plausible) {
      const std::int64_t half_q32 = ((t0_q16 - st.last2_t0_q16) << 15);
      st.half_period_q32 = k == 0 ? half_q32 : st.half_period_q32 + ((half_q32 - st.half_period_q32) >> k);
      st.half_period_q16 = (st.half_period_q32 + (1 << 15)) >> 16;
      if (st.half_period_updates < (1U << 16)) ++st.half_period_updates;
    }
  }
  st.last2_t0_q16 = st.last_t0_q16;
  st.last_t0_q16 = t0_q16;
  st.t0_count = st.t0_count < 2 ? st.t0_count + 1 : 2;
  st.clean_t0s = learn ? (clean < 2 ? clean + 1 : 2) : 0;
}

inline bool dither_amplitude_low(CrossingDetectState& st, std::int64_t abs_dd_q48, bool learn) {
  const bool judged = st.dd_updates >= 16;
  const bool low = judged && abs_dd_q48 < st.dd_mean_q48 / 2;
  if (!learn || low) return low;
  const std::uint32_t m = st.dd_updates + 1;
  int k = 0;
  while (k < 10 && (2U << k) <= m) ++k;
  st.dd_mean_q48 = k == 0 ? abs_dd_q48 : st.dd_mean_q48 + ((abs_dd_q48 - st.dd_mean_q48) >> k);
  if (st.dd_updates < (1U << 16)) ++st.dd_updates;
  return false;
}

inline std::uint32_t turnaround_watchdog(const CrossingDetectState& st, std::uint64_t n, std::int64_t count_now,
                                         bool signal_valid) {
  const std::uint64_t timeout = 4ULL * st.half_period_nominal;
  if (!(n > timeout && n - st.last_fire_sample > timeout)) {
    return st.frequency_off && signal_valid ? status_bits::kDitherFrequencyOff : 0U;
  }
  const std::int64_t moved = count_now - st.count_at_last_fire;
  const bool running = moved > 256 || moved < -256;
  return running ? status_bits::kAboveDitherBias : status_bits::kDitherStopped;
}


}  // namespace rlg::fw
