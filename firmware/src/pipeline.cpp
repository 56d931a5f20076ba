// The pipeline's wiring: named steps, each a call into a stage unit. The
// order of the steps is part of the output (a status bit raised before or
// after a record is made lands in a different record), so it is kept as the
// golden records fix it (tests/golden).
#include "rlg/fw/pipeline.hpp"

namespace rlg::fw {

namespace {

void deliver_record(const PipelineState& st, const OutputRecord& r) {
  for (std::uint32_t i = 0; i < st.n_record_sinks; ++i) st.record_sinks[i].fn(st.record_sinks[i].context, r);
}

void deliver_crossing(const PipelineState& st, const CrossingResult& c) {
  for (std::uint32_t i = 0; i < st.n_crossing_sinks; ++i) st.crossing_sinks[i].fn(st.crossing_sinks[i].context, c);
}

/// Samples [from, until) are unfit to learn from (disturbance.hpp): for the
/// crossings analysed on them and the front end's next fit.
void note_disturbance(PipelineState& st, std::uint64_t from, std::uint64_t until) {
  disturbance_note(st.disturbance, from, until, st.n_next);
  frontend_note_disturbance(st.fe, until);
}

/// Raise `bits` in every output period that stream samples [from, until)
/// meet; a disturbing condition also marks the samples.
void charge(PipelineState& st, std::uint64_t from, std::uint64_t until, std::uint32_t bits) {
  if (bits == 0) return;
  record_flag_range(st.records, from, until, bits);
  if ((bits & kDisturbanceBits) != 0) note_disturbance(st, from, until);
}

/// Stage 7 and eq. 6: an output instant whose verdicts are final becomes a
/// record; an unflagged one feeds the on-device estimator (which may put a
/// new a, b in force for this very record) and the orientation check,
/// then G, then the sinks.
void make_record(PipelineState& st, const SyncOutput& o) {
  OutputRecord r;  // record_make() sets every field (no memset on the target's per-record path)
  if (!record_make(st.records, o, st.sequence, r)) return;  // the base instant
  (void)estimator_take_record(st.estimator, r, st.compensation);
  orientation_take_record(st.orientation, r, st.compensation);
  r.status |= estimator_status_bits(st.estimator) | orientation_status_bits(st.orientation);
  r.g_q24 = compensate(st.compensation, r.x_q24, r.y_q16, r.z_q16);
  ++st.sequence;
  deliver_record(st, r);
}

/// An output instant from the sync stage: held until every verdict on its
/// period is in (record_hold()).
void step_record(PipelineState& st, const SyncOutput& o) {
  record_hold(st.records, o, st.n_next, [&st](const SyncOutput& h) { make_record(st, h); });
}

/// The counter's phase at ring sample n (the sync stage's fallback).
counts_q24 counter_phase(const PipelineState& st, std::uint64_t n) {
  return sample_phase_q24(st.ring, n, st.counter.count_x4, st.fe.corr, st.cfg.interpolation);
}

/// Stages 3, 4 and 6 for one turnaround window: the crossing analysis, acc1
/// and acc2, the sync sample, the dither timing. A window that met
/// disturbed samples (or follows a rejected crossing, whose gap its sync
/// sample bridges) still gives its crossing, but teaches the dither timing
/// nothing, and the records that rest on its sync sample say so.
void step_analyse(PipelineState& st, const PendingWindow& p) {
  const CrossingWindow w{p.centre, p.direction, st.detect.half_period_q16, st.detect.turn_offset_q16,
                         st.detect.last_dd_q48};
  const CrossingResult r =
      crossing_analyse(st.tables, st.ring, kRingMask, w, st.counter.count_x4, st.fe.corr, st.cfg.interpolation,
                       st.scratch);
  if (!r.valid) {
    record_flag(st.records, p.centre, status_bits::kCrossingRejected);
    st.bridge_rejected = true;
    return;
  }
  const std::uint64_t R = st.d.window_reach;
  bool near = disturbance_meets(st.disturbance, p.centre - R, p.centre + R + 1);
  const std::int64_t abs_dd = r.dd_q48 < 0 ? -r.dd_q48 : r.dd_q48;
  if (dither_amplitude_low(st.detect, abs_dd, !near)) {
    // The dither ringing down or building up: the window's samples are no
    // harmonic dither of the amplitude the estimates know.
    charge(st, p.centre - R, p.centre + R + 1, status_bits::kDitherStopped);
    near = true;
  }
  // Settling: the estimates it rests on converge over kSettleTurnarounds
  // clean turnarounds after start-up or a restart.
  const bool settling = near || st.bridge_rejected || st.settled_turnarounds < PipelineState::kSettleTurnarounds;
  if (!near && st.settled_turnarounds < PipelineState::kSettleTurnarounds) ++st.settled_turnarounds;
  st.bridge_rejected = false;
  deliver_crossing(st, r);
  // Dynamic lock-in: from the last crossing to this one's window, while the
  // crossings' phases repeat cycle after cycle.
  if (dynamic_lockin_take(st.lockin, r.phase_q32, r.direction)) {
    const std::uint64_t cycle = 2ULL * st.d.half_period_samples_nominal;
    const std::uint64_t from = p.centre > st.last_crossing_centre + cycle ? p.centre - cycle : st.last_crossing_centre;
    charge(st, from, p.centre + R + 1, status_bits::kDynamicLockin);
  }
  st.last_crossing_centre = p.centre;
  const samples_q16 acc1_before = st.acc.acc1_q16;
  const samples_q16 acc2_before = st.acc.acc2_q16;
  accumulators_add(st.acc, r.p1_q16, r.p2_q16);
  record_count_crossing(st.records, static_cast<std::uint64_t>(r.t0_q16 >> 16));
  auto out = [&st](const SyncOutput& o) { step_record(st, o); };
  if (st.cfg.sync == SyncMethod::Turnaround) {
    // The dither-free phase is the fit's linear part at the centre sample: the sync sample's instant.
    SyncSample s = sync_turnaround_sample(static_cast<samples_q16>(r.centre << 16), r.dither_free_q32, acc1_before,
                                          acc2_before, r.p1_q16, r.p2_q16);
    s.settling = settling;
    sync_add(st.sync, s, out);
  } else if (st.detect.t0_count > 0) {
    const std::uint64_t n = sync_midway_sample(st.detect.last_t0_q16, r.t0_q16);
    if (n + kRingSamples > st.n_next) {
      sync_add(st.sync,
               SyncSample{static_cast<samples_q16>(n << 16), counter_phase(st, n), acc1_before, acc2_before, settling},
               out);
    }
  }
  dither_timing_update(st.detect, r.t0_q16, !near);
  st.detect.last_dd_q48 = abs_dd;
}

/// Stage 1 and the analyses: the windows whose samples are in teach the
/// front end (near a turnaround the beat is slow, so the photodiode
/// bandwidth does not distort the ellipse there) and are analysed. The front
/// end's solve (software double on an M4F: ~40k instructions) waits until
/// the verdicts on its points are final (the records' hold), then runs
/// where no crossing analysis is, so the two do not add up in the worst
/// block; at start-up (no correction yet) at once.
void step_crossings(PipelineState& st) {
  const std::uint64_t W = st.d.frontend_half_width;
  const std::uint64_t moment_step = W >= 64 ? W / 64 : 1;
  bool analysed = false;
  crossing_detect_take_ready(st.detect, st.n_next, st.d.window_reach,
                             [&](const PendingWindow& p, bool in_ring) {
                               if (!in_ring) return;
                               // Sub-blocks may pass 1024 by one window (65 points): sums stay < 2^63.
                               if (frontend_take_window(st.fe, st.ring, p.centre - W / 2, p.centre + W / 2,
                                                        moment_step) &&
                                   !st.fe.corr.valid) {
                                 (void)frontend_solve(st.fe);
                               }
                               if (st.fe.corr.valid) {
                                 step_analyse(st, p);
                                 analysed = true;
                               }
                             });
  // Frames come in pairs of kMaxBlockSamples (the longest block): the
  // solve runs at the end of a pair with no analysis in either frame, so
  // that no block on the pair grid holds both; it waits kMaxSolveWait
  // frames at most (at 718 turnarounds/s a pair is free 63 % of the time).
  constexpr std::uint32_t kMaxSolveWait = 16;
  const bool ready = frontend_full(st.fe) && st.n_next >= st.fe.points_until + st.records.hold_samples;
  const bool pair_end = (st.n_next & (kMaxBlockSamples - 1)) == 0;
  if (ready && ((pair_end && !analysed && !st.analysed_last_frame) || st.solve_waited >= kMaxSolveWait)) {
    (void)frontend_solve(st.fe);
    st.solve_waited = 0;
  } else if (ready) {
    ++st.solve_waited;
  }
  st.analysed_last_frame = analysed;
}

/// Every frame's block-level work, at its end (st.n_next): the signal
/// monitor's span verdicts, the windows that are complete, the conditions
/// that stand over the frame (the front end not ready, its and the
/// monitor's verdicts, the turnaround watchdog), the raw-counter snapshots
/// at the frame's output instants, the instants no turnaround completed in
/// time, and the records whose verdicts are final.
void step_frame(PipelineState& st, std::uint64_t frame_start) {
  const std::uint64_t n = st.n_next;
  std::uint64_t span_from = 0;
  const std::uint32_t span_bits = signal_monitor_frame(st.monitor, n, span_from);
  charge(st, span_from, n, span_bits);

  // Stages 1, 3, 4, 6, 7 on the windows that are complete.
  step_crossings(st);
  std::uint32_t bits = signal_monitor_loss(st.monitor, frontend_status_bits(st.fe));
  if (!st.fe.corr.valid) bits |= status_bits::kFrontEndNotReady;
  bits |= turnaround_watchdog(st.detect, n, st.counter.count_x4, st.fe.corr.valid);
  charge(st, frame_start, n, bits);
  // No correction or no turnarounds: what the turnarounds' estimates knew
  // must settle again once they come back.
  if (!st.fe.corr.valid || (bits & (status_bits::kDitherStopped | status_bits::kAboveDitherBias)) != 0) {
    st.settled_turnarounds = 0;
  }

  // Stage 6's fallback: the raw counter at the frame's output instants, and
  // the instants no turnaround completed in time.
  sync_for_each_instant(st.sync, frame_start, n,
                        [&st](std::uint64_t t) { sync_snapshot(st.sync, CounterSnapshot{t, counter_phase(st, t)}); });
  if (n > st.d.fallback_lag_samples) {
    sync_expire(st.sync, n - st.d.fallback_lag_samples, [&st](const SyncOutput& o) { step_record(st, o); });
  }
  record_release(st.records, n, [&st](const SyncOutput& o) { make_record(st, o); });
}

/// Stage 5, the signal monitor's ranges and stage 2 on a piece of a block
/// that lies inside one frame: every sample is counted into the ring, a
/// clip or a counter skip is found at its samples (a rare path), and the
/// trigger runs on every 4th sample.
void step_samples(PipelineState& st, const std::int16_t* in, std::uint32_t pairs, std::uint64_t first) {
  const CounterThresholds thr{st.fe.corr.thr1, st.fe.corr.thr2};
  updown_counter_prime(st.counter, in[0], in[1], thr, st.n_next == 0);
  const std::int64_t count_base = st.counter.count_x4;
  const std::uint32_t code_before = st.counter.prev_code;
  const std::uint32_t skips_before = st.counter.skips;
  ChannelRange range;
  updown_counter_block(st.counter, thr, in, pairs, first, st.ring, range);
  st.n_next = first + pairs;
  std::uint64_t from = 0, last = 0;
  if (signal_monitor_take(st.monitor, range)) {
    signal_monitor_find_clip(st.monitor, st.ring, first, pairs, from, last);
    charge(st, from, last + 1, status_bits::kAdcClip);
  }
  if (st.counter.skips != skips_before) {
    updown_counter_find_skips(st.ring, first, pairs, thr, code_before, from, last);
    charge(st, from, last + 1, status_bits::kCounterSkip);
  }
  trigger_block(st.detect, st.ring, first, pairs, count_base);
}

/// A block that does not start where the last one ended: the gap (or
/// overlap) is flagged; overlapping samples are dropped, and across a gap
/// the frame the stream stopped in is closed, the counter restarts and the
/// waiting windows are lost. Returns false when nothing of the block is
/// left.
bool step_block_boundary(PipelineState& st, const std::int16_t*& in, std::uint32_t& pairs, std::uint64_t& first) {
  if (first == st.n_next || st.n_next == 0) return true;
  if (first < st.n_next) {
    charge(st, st.n_next, st.n_next + 1, status_bits::kSampleGap);
    const std::uint64_t skip = st.n_next - first;
    if (skip >= pairs) return false;
    in += 2 * skip;
    pairs -= static_cast<std::uint32_t>(skip);
    first = st.n_next;
    return true;
  }
  const std::uint64_t frame_start = st.n_next & ~std::uint64_t{kFrameSamples - 1};
  if (st.n_next != frame_start && (first & ~std::uint64_t{kFrameSamples - 1}) != frame_start) {
    step_frame(st, frame_start);
  }
  // Every period the gap touches: the ones that miss samples (from
  // n_next) and the one it resumes in (first), where the counter restarts.
  record_gap(st.records, st.n_next, first);
  note_disturbance(st, st.n_next, first + 1);
  st.counter.primed = false;
  crossing_detect_drop_pending(st.detect);
  st.settled_turnarounds = 0;
  return true;
}

}  // namespace

Status pipeline_reset(PipelineState& st, const PipelineConfig& cfg) {
  DerivedConfig d{};
  const Status s = validate(cfg, d);
  if (s != Status::Ok) return s;
  st.cfg = cfg;
  st.d = d;
  for (auto& e : st.ring) e = RingEntry{0, 0, 0};
  (void)crossing_error_init(st.tables, d.window_half_width, d.window_stride, d.window_margin, cfg.adc_bits);
  frontend_init(st.fe, cfg.adc_bits);
  crossing_detect_init(st.detect, cfg.hysteresis_counts, d.half_period_samples_nominal);
  accumulators_init(st.acc);
  updown_counter_init(st.counter);
  signal_monitor_init(st.monitor, d.code_min, d.code_max, st.fe.loss_threshold_codes, d.half_period_samples_nominal);
  sync_init(st.sync, d.output_period_samples, d.boxcar);
  record_status_init(st.records, d.output_period_samples, d.verdict_lag_samples);
  st.disturbance = DisturbanceState{};
  st.bridge_rejected = false;
  st.analysed_last_frame = false;
  st.solve_waited = 0;
  st.settled_turnarounds = 0;
  dynamic_lockin_init(st.lockin);
  st.last_crossing_centre = 0;
  estimator_init(st.estimator, cfg.estimator);
  orientation_init(st.orientation, cfg.compensation, cfg.output_rate_millihz);
  st.compensation = cfg.compensation;
  st.n_next = 0;
  st.sequence = 0;
  return Status::Ok;
}

Status pipeline_init(PipelineState& st, const PipelineConfig& cfg, RecordSink sink) {
  DerivedConfig d{};
  const Status s = validate(cfg, d);
  if (s != Status::Ok) return s;
  st.n_record_sinks = 0;
  st.n_crossing_sinks = 0;
  if (sink.fn != nullptr) st.record_sinks[st.n_record_sinks++] = sink;
  return pipeline_reset(st, cfg);
}

Status pipeline_attach(PipelineState& st, RecordSink sink) {
  if (sink.fn == nullptr) return Status::NoSink;
  if (st.n_record_sinks == PipelineState::kMaxRecordSinks) return Status::TooManySinks;
  st.record_sinks[st.n_record_sinks++] = sink;
  return Status::Ok;
}

Status pipeline_attach_crossing_sink(PipelineState& st, CrossingSink sink) {
  if (sink.fn == nullptr) return Status::NoSink;
  if (st.n_crossing_sinks == PipelineState::kMaxCrossingSinks) return Status::TooManySinks;
  st.crossing_sinks[st.n_crossing_sinks++] = sink;
  return Status::Ok;
}

Status pipeline_process(PipelineState& st, const std::int16_t* in, std::uint32_t pairs, std::uint64_t first) {
  if (pairs > kMaxBlockSamples) return Status::BlockTooLong;
  if (pairs == 0) return Status::Ok;
  if (!step_block_boundary(st, in, pairs, first)) return Status::Ok;
  // The block in pieces that each lie inside one frame; a frame's
  // block-level work runs when its last sample is in.
  while (pairs > 0) {
    const std::uint64_t frame_start = first & ~std::uint64_t{kFrameSamples - 1};
    const std::uint64_t left = frame_start + kFrameSamples - first;
    const std::uint32_t n = left < pairs ? static_cast<std::uint32_t>(left) : pairs;
    step_samples(st, in, n, first);
    if (n == left) step_frame(st, frame_start);
    in += 2 * n;
    pairs -= n;
    first += n;
  }
  return Status::Ok;
}

Status pipeline_set_compensation(PipelineState& st, const CompensationConfig& c) {
  PipelineConfig trial = st.cfg;
  trial.compensation = c;
  DerivedConfig d{};
  const Status s = validate(trial, d);
  if (s != Status::Ok) return s;
  st.cfg.compensation = c;
  st.compensation = c;
  orientation_init(st.orientation, c, st.cfg.output_rate_millihz);  // the new reference
  return Status::Ok;
}

void pipeline_start_estimator(PipelineState& st, const EstimatorConfig& cfg) {
  st.cfg.estimator = cfg;
  st.cfg.estimator.enabled = true;
  estimator_init(st.estimator, st.cfg.estimator);
}

void pipeline_stop_estimator(PipelineState& st) {
  st.cfg.estimator.enabled = false;
  st.estimator.cfg.enabled = false;
}

}  // namespace rlg::fw
