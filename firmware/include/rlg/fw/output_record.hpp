// Stage 7 of Fig. 1: the output record, one per output period, and where it
// goes.
//
// Every stage raises status bits "at a sample" (record_flag()); they are
// kept per output period in a small ring until the sync stage completes that
// period's instant, and then go into its record with the crossings analysed
// in it (record_take()). Records reach the program through record sinks
// (RecordSink): the one given to pipeline_init(), and more attached with
// pipeline_attach() (pipeline.hpp).
#pragma once

#include <cstdint>

#include "rlg/fw/fixed.hpp"
#include "rlg/fw/sync_lowpass.hpp"

namespace rlg::fw {

struct OutputRecord {
  std::uint32_t sequence;     ///< 0, 1, 2, ... with no gaps
  std::uint64_t end_sample;   ///< sample index at the end of the period
  counts_q24 x_q24;           ///< X: dither-free angle increment, counts (1/4 fringe), Q.24
  samples_q16 y_q16;          ///< Y: increment of acc1 over the period, samples, Q.16
  samples_q16 z_q16;          ///< Z: increment of acc2, samples, Q.16
  counts_q24 g_q24;           ///< G = X - a Y - b Z (eq. 6), counts Q.24; = X without a calibration
  std::uint32_t status;       ///< status_bits
  std::uint32_t crossings;    ///< crossings analysed in the period

  /// Every field equal: the one record equality.
  friend bool operator==(const OutputRecord&, const OutputRecord&) = default;
};

/// Receives records; called from pipeline_process() (it must not allocate
/// or throw, and it should be short: it runs on the per-sample path's time).
using RecordCallback = void (*)(void* context, const OutputRecord& record);

/// A consumer of records: a function and its context.
struct RecordSink {
  RecordCallback fn = nullptr;
  void* context = nullptr;
};

/// Status bits and crossing counts of the output periods not yet recorded,
/// in a ring of kSlots periods (index = period number mod kSlots), and the
/// output instants held until their periods' verdicts are final.
///
/// A record leaves once every verdict on its period is in: a span verdict
/// of the signal monitor covers the two spans before it, so an output
/// instant waits until the stream is `hold_samples` past it (record_hold()).
/// validate() keeps the periods in flight (the sync stage's lag plus the
/// hold) within kSlots, and the held instants within kHeld.
struct RecordStatusState {
  static constexpr std::uint32_t kSlots = 64;
  static constexpr std::uint32_t kHeld = 32;
  std::uint32_t status[kSlots];
  std::uint32_t crossings[kSlots];
  std::uint32_t period_samples;  ///< samples per output period
  /// Sample gaps not yet behind the records: samples [gap_from, gap_until)
  /// are missing and the stream resumed at gap_until. Kept as ranges, not
  /// in the slots, because a gap may span more periods than the ring has
  /// (the records of those periods still come out, and each is flagged).
  static constexpr std::uint32_t kGaps = 4;
  std::uint64_t gap_from[kGaps];
  std::uint64_t gap_until[kGaps];
  std::uint32_t gaps;            ///< ranges in use
  std::uint64_t hold_samples;    ///< how far the stream must be past an instant before its record leaves
  SyncOutput held[kHeld];        ///< output instants waiting, oldest at held_head
  std::uint32_t held_head;
  std::uint32_t held_count;
};

void record_status_init(RecordStatusState& st, std::uint32_t period_samples, std::uint64_t hold_samples);

/// Samples [from, until) are missing (the stream resumes at `until`): every
/// period that meets [from, until] gets status_bits::kSampleGap when its
/// record is taken. More gaps than kGaps pending at once merge into the last.
void record_gap(RecordStatusState& st, std::uint64_t from, std::uint64_t until);

/// Raise `bits` in the period that holds stream sample `sample` (no bits:
/// nothing to do, and no 64-bit division on a target without one).
inline void record_flag(RecordStatusState& st, std::uint64_t sample, std::uint32_t bits) {
  if (bits == 0) return;
  st.status[(sample / st.period_samples) % RecordStatusState::kSlots] |= bits;
}

/// Raise `bits` in every period that meets stream samples [from, until)
/// (until > from; a condition that spans a period boundary flags both
/// periods). The ranges the pipeline charges are a frame or a few spans
/// long, far fewer periods than the ring holds.
void record_flag_range(RecordStatusState& st, std::uint64_t from, std::uint64_t until, std::uint32_t bits);

/// Count a crossing whose zero-rate instant is stream sample `sample`.
inline void record_count_crossing(RecordStatusState& st, std::uint64_t sample) {
  st.crossings[(sample / st.period_samples) % RecordStatusState::kSlots]++;
}

/// The status and crossings of the period that ends at `end_sample` (a
/// whole number of periods), and clear its slot for reuse.
void record_take(RecordStatusState& st, std::uint64_t end_sample, std::uint32_t& status, std::uint32_t& crossings);

/// The record of a sync stage output instant, numbered `sequence`: X, Y, Z
/// and G = X from the instant, its period's status (plus
/// status_bits::kNoTurnaroundSync when it was made from the raw counter) and
/// crossings. A period flagged status_bits::kNoValidSignal claims no
/// crossings: its record carries 0 crossings and Y = Z = 0 (X and the flag
/// stay). The period's slot is taken in every case; false for the base
/// instant, which makes no record.
bool record_make(RecordStatusState& st, const SyncOutput& o, std::uint32_t sequence, OutputRecord& r);

/// Hold output instant `o` (the stream is at sample `n`), then hand every
/// held instant whose verdicts are final (instant + hold_samples <= n) to
/// `make`, oldest first. Instants come in order, so the ones a burst
/// completes long after their time (a gap, a fallback) pass at once; at
/// most hold_samples / period + 1 wait.
template <typename F>
void record_hold(RecordStatusState& st, const SyncOutput& o, std::uint64_t n, F&& make);

/// Hand every held instant whose verdicts are final at stream sample `n`
/// to `make`, oldest first.
template <typename F>
void record_release(RecordStatusState& st, std::uint64_t n, F&& make);

// --- implementation -------------------------------------------------------

template <typename F>
void record_release(RecordStatusState& st, std::uint64_t n, F&& make) {
  while (st.held_count > 0 && st.held[st.held_head].instant + st.hold_samples <= n) {
    const SyncOutput o = st.held[st.held_head];
    st.held_head = (st.held_head + 1) % RecordStatusState::kHeld;
    --st.held_count;
    make(o);
  }
}

template <typename F>
void record_hold(RecordStatusState& st, const SyncOutput& o, std::uint64_t n, F&& make) {
  if (st.held_count == RecordStatusState::kHeld) {
    // Cannot happen for a configuration validate() took; the oldest goes
    // out as it is rather than being lost.
    const SyncOutput old = st.held[st.held_head];
    st.held_head = (st.held_head + 1) % RecordStatusState::kHeld;
    --st.held_count;
    make(old);
  }
  st.held[(st.held_head + st.held_count) % RecordStatusState::kHeld] = o;
  ++st.held_count;
  record_release(st, n, make);
}

}  // namespace rlg::fw
