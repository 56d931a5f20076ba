// Stage 6 of Fig. 1: sampling and the synchronized low-pass.
//
// The counter (as its dither-free angle) and acc1/acc2 are sampled at the
// same instants, the turnarounds (or, for comparison, midway between them),
// and all three pass through the same filter: a boxcar mean over the last M
// samples (times and values alike, so a linear trend passes unchanged and
// white noise of the turnaround estimates drops by sqrt(M)), linear
// interpolation onto the output instants, then differencing into per-period
// increments. The same
// filter at the same instants gives X, Y and Z the same delay, which is what
// keeps them synchronous (the paper's point). A crossing's own lock-in error
// is half in the phase at its turnaround (the step is odd about t0), so the
// sampled accumulators carry half of that crossing's P terms too.
//
// When no sync samples arrive (dither stopped, input above the dither bias),
// records are still made, from the raw counter at the output instants, and
// flagged.
#pragma once

#include <cstdint>

#include "rlg/fw/fixed.hpp"

namespace rlg::fw {

/// Scaling: times Q.16 samples (int64); X Q.24 counts (int64: +-5e11 counts,
/// 1.6 years of 10^4 counts/s); Y, Z Q.16 samples. The interpolation
/// fraction f = ((t - ta) << 30) / (tb - ta) is Q.30 with t - ta < 2^33
/// (Q.16 of a 2^17-sample interval); (value difference) * f >> 30 is taken
/// in two halves (detail::times_q30()), exact for differences below 2^49
/// (X moving 2^25 counts between sync samples). The boxcar sums M <= 16
/// values (+4 bits).
struct SyncSample {
  samples_q16 t_q16;  ///< sample index, Q.16
  counts_q24 x_q24;   ///< dither-free angle, counts Q.24
  samples_q16 y_q16;  ///< acc1 there
  samples_q16 z_q16;  ///< acc2 there
  bool settling = false;  ///< not to be trusted yet: its crossing's window met disturbed samples, it bridges a rejected one, or the estimates it rests on are converging
};

/// The raw counter at an output instant (the fallback). The accumulators
/// are held at their last synchronised values meanwhile: without
/// turnarounds there are no crossings to add, and holding keeps the records
/// independent of block timing.
struct CounterSnapshot {
  std::uint64_t n;
  counts_q24 x_q24;
};

struct SyncLowpassState {
  static constexpr int kSnapshots = 16;
  static constexpr std::uint32_t kMaxBoxcar = 16;
  SyncSample box[kMaxBoxcar]{};        ///< the last M raw sync samples
  std::uint32_t box_len = 1, box_count = 0, box_head = 0;
  std::int64_t sum_t = 0, sum_x = 0, sum_y = 0, sum_z = 0;
  std::uint32_t box_settling = 0;      ///< settling samples in the boxcar
  SyncSample prev{};
  bool have_prev = false;
  std::uint64_t next_out = 0;          ///< sample index of the next output instant
  std::uint32_t period = 0;            ///< samples per output period
  std::int64_t last_x = 0, last_y = 0, last_z = 0;
  bool have_last = false;              ///< the first instant only sets the base
  bool last_from_counter = false;      ///< the previous instant was a fallback
  bool last_settling = false;          ///< the previous instant rested on a settling sample
  CounterSnapshot snaps[kSnapshots]{};
  std::uint32_t snap_head = 0, snap_count = 0;
  std::uint64_t next_instant = 0;      ///< sync_for_each_instant(): the first output instant not yet visited
};

/// An output instant's values, ready to be made a record by the pipeline.
struct SyncOutput {
  std::uint64_t instant;
  counts_q24 x_q24;                   ///< increments since the previous instant
  samples_q16 y_q16, z_q16;
  bool from_counter;                  ///< fallback: raw counter, no dither removal
  bool first;                         ///< base instant: no record
  bool settling;                      ///< this or the previous instant rests on a settling sync sample
};

/// The sync sample of a turnaround (SyncMethod::Turnaround): the dither-free
/// angle at its zero-rate instant and the accumulators there, which hold half
/// of this crossing's own P terms (its lock-in step is odd about t0, so half
/// of its error is in the phase at t0). `acc*_before` exclude the crossing.
inline SyncSample sync_turnaround_sample(samples_q16 t0_q16, fringes_q32 dither_free_q32, samples_q16 acc1_before,
                                         samples_q16 acc2_before, samples_q16 p1_q16, samples_q16 p2_q16) {
  return SyncSample{t0_q16, dither_free_q32 >> 6, acc1_before + p1_q16 / 2, acc2_before + p2_q16 / 2};
}

/// SyncMethod::MidwayPhase: the sample midway between two turnarounds'
/// zero-rate instants, rounded to nearest (the accumulators there hold all
/// of the earlier crossing's terms and none of the later one's).
inline std::uint64_t sync_midway_sample(samples_q16 t0_before_q16, samples_q16 t0_q16) {
  const samples_q16 mid = (t0_before_q16 + t0_q16) >> 1;
  return static_cast<std::uint64_t>((mid + (1 << 15)) >> 16);
}

/// Calls `f(t)` for every output instant t in [first, n) but the stream's
/// start (the instants at which the raw counter is remembered for the
/// fallback). Blocks follow each other, so the next instant is carried over
/// and a 64-bit division (a library call on the target) is needed only
/// after a gap.
template <typename F>
void sync_for_each_instant(SyncLowpassState& st, std::uint64_t first, std::uint64_t n, F&& f) {
  std::uint64_t t = st.next_instant;
  if (t < first) t = (first + st.period - 1) / st.period * st.period;
  for (; t < n; t += st.period) {
    if (t != 0) f(t);
  }
  st.next_instant = t;
}

/// `boxcar` M in [1, kMaxBoxcar].
void sync_init(SyncLowpassState& st, std::uint32_t period_samples, std::uint32_t boxcar);

/// Add a sync sample; calls `out` for every output instant it completes.
template <typename F>
void sync_add(SyncLowpassState& st, const SyncSample& s, F&& out);

/// Remember the raw counter at an output instant.
void sync_snapshot(SyncLowpassState& st, const CounterSnapshot& snap);

/// Output instants older than `deadline` that no sync sample will complete
/// any more are made from their snapshots. With `restart` (the default: sync
/// samples stopped coming) the next sync sample starts another interpolation
/// instead of bridging the gap.
template <typename F>
void sync_expire(SyncLowpassState& st, std::uint64_t deadline, F&& out, bool restart = true);

// --- implementation -------------------------------------------------------

namespace detail {
/// (d * f) >> 30 for 0 <= f <= 2^30, exactly (floor), for |d| < 2^49: the
/// product in two halves, d = dh 2^16 + dl with 0 <= dl < 2^16, so
/// floor((dh f 2^16 + dl f) / 2^30) = (dh f + ((dl f) >> 16)) >> 14. The
/// plain product overflows once |d| f reaches 2^63: X moving 512 counts
/// between turnarounds (an input near half the dither bias, whose long
/// spacing carries 550) or the analyses of noise before the front end
/// withdraws its correction.
inline std::int64_t times_q30(std::int64_t d, std::int64_t f) {
  const std::int64_t dh = d >> 16;
  const std::int64_t dl = d & 0xFFFF;
  return (dh * f + ((dl * f) >> 16)) >> 14;
}
inline SyncOutput sync_emit(SyncLowpassState& st, std::uint64_t instant, std::int64_t x, std::int64_t y,
                            std::int64_t z, bool from_counter, bool settling = false) {
  // The first synchronised record after a fallback spans the change of
  // method (raw to dither-free): flag it as a fallback too. An increment
  // from or to a value that rests on a settling sample is settling too.
  const bool flagged = from_counter || st.last_from_counter;
  SyncOutput o{instant, x - st.last_x, y - st.last_y, z - st.last_z, flagged, !st.have_last, settling || st.last_settling};
  st.last_from_counter = from_counter;
  st.last_settling = settling;
  st.last_x = x;
  st.last_y = y;
  st.last_z = z;
  st.have_last = true;
  st.next_out += st.period;
  return o;
}
/// Drop snapshots older than the next instant.
inline void sync_drop_old(SyncLowpassState& st) {
  while (st.snap_count > 0 && st.snaps[st.snap_head].n < st.next_out) {
    st.snap_head = (st.snap_head + 1) % SyncLowpassState::kSnapshots;
    --st.snap_count;
  }
}
}  // namespace detail

template <typename F>
void sync_expire(SyncLowpassState& st, std::uint64_t deadline, F&& out, bool restart) {
  while (st.next_out < deadline) {
    detail::sync_drop_old(st);
    if (st.snap_count == 0 || st.snaps[st.snap_head].n != st.next_out) {
      // No snapshot (it was never taken): hold the last values.
      out(detail::sync_emit(st, st.next_out, st.last_x, st.last_y, st.last_z, true));
      continue;
    }
    const CounterSnapshot& c = st.snaps[st.snap_head];
    const std::uint64_t instant = st.next_out;
    out(detail::sync_emit(st, instant, c.x_q24, st.last_y, st.last_z, true));
    // A later sync sample must not interpolate across the gap: forget a
    // previous sample older than the instant just made from the counter.
    if (!restart || !st.have_prev || st.prev.t_q16 >= static_cast<std::int64_t>(instant << 16)) continue;
    st.have_prev = false;
    st.box_count = 0;
    st.box_head = 0;
    st.box_settling = 0;
    st.sum_t = st.sum_x = st.sum_y = st.sum_z = 0;
  }
  detail::sync_drop_old(st);
}

template <typename F>
void sync_add(SyncLowpassState& st, const SyncSample& raw, F&& out) {
  // Boxcar over the last M samples.
  if (st.box_count == st.box_len) {
    const SyncSample& old = st.box[st.box_head];
    st.sum_t -= old.t_q16;
    st.sum_x -= old.x_q24;
    st.sum_y -= old.y_q16;
    st.sum_z -= old.z_q16;
    st.box_settling -= old.settling ? 1U : 0U;
  } else {
    ++st.box_count;
  }
  st.box[st.box_head] = raw;
  st.box_head = (st.box_head + 1) % st.box_len;
  st.sum_t += raw.t_q16;
  st.sum_x += raw.x_q24;
  st.sum_y += raw.y_q16;
  st.sum_z += raw.z_q16;
  st.box_settling += raw.settling ? 1U : 0U;
  if (st.box_count < st.box_len) return;
  const auto m = static_cast<std::int64_t>(st.box_len);
  const SyncSample s{st.sum_t / m, st.sum_x / m, st.sum_y / m, st.sum_z / m, st.box_settling > 0};
  if (st.have_prev) {
    const std::int64_t ta = st.prev.t_q16;
    const std::int64_t tb = s.t_q16;
    // Instants before the interval can never be interpolated (start-up, or
    // after a gap in the sync samples): they take the fallback now, so the
    // synchronised path catches up instead of trailing behind for ever.
    if (static_cast<std::int64_t>(st.next_out << 16) < ta) {
      sync_expire(st, static_cast<std::uint64_t>(ta >> 16) + 1, out, false);
    }
    while (tb > ta && static_cast<std::int64_t>(st.next_out << 16) <= tb) {
      const std::int64_t to = static_cast<std::int64_t>(st.next_out << 16);
      if (to < ta) break;
      // Linear interpolation, the same for X, Y, Z: f = (to - ta)/(tb - ta), Q.30.
      const std::int64_t f = ((to - ta) << 30) / (tb - ta);
      const std::int64_t x = st.prev.x_q24 + detail::times_q30(s.x_q24 - st.prev.x_q24, f);
      const std::int64_t y = st.prev.y_q16 + detail::times_q30(s.y_q16 - st.prev.y_q16, f);
      const std::int64_t z = st.prev.z_q16 + detail::times_q30(s.z_q16 - st.prev.z_q16, f);
      out(detail::sync_emit(st, st.next_out, x, y, z, false, st.prev.settling || s.settling));
      detail::sync_drop_old(st);
    }
  }
  st.prev = s;
  st.have_prev = true;
}

}  // namespace rlg::fw
