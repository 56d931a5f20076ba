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

/// Stage 7 and eq. 6: a sync output instant becomes a record; an unflagged
/// one feeds the on-device estimator (which may put a new a, b in force
/// for this very record) and the orientation check, then G, then the sinks.
void step_record(PipelineState& st, const SyncOutput& o) {
  OutputRecord r;  // record_make() sets every field (no memset on the target's per-record path)
  if (!record_make(st.records, o, st.sequence, r)) return;  // the base instant
  (void)estimator_take_record(st.estimator, r, st.compensation);
  orientation_take_record(st.orientation, r);
  r.status |= estimator_status_bits(st.estimator) | orientation_status_bits(st.orientation);
  r.g_q24 = compensate(st.compensation, r.x_q24, r.y_q16, r.z_q16);
  ++st.sequence;
  deliver_record(st, r);
}

/// The counter's phase at ring sample n (the sync stage's fallback).
counts_q24 counter_phase(const PipelineState& st, std::uint64_t n) {
  return sample_phase_q24(st.ring, n, st.counter.count_x4, st.fe.corr, st.cfg.interpolation);
}

/// Stages 3, 4 and 6 for one turnaround window: the crossing analysis, acc1
/// and acc2, the sync sample, the dither timing.
void step_analyse(PipelineState& st, const PendingWindow& p) {
  const CrossingWindow w{p.centre, p.direction, st.detect.half_period_q16, st.detect.turn_offset_q16,
                         st.detect.last_dd_q48};
  const CrossingResult r =
      crossing_analyse(st.tables, st.ring, kRingMask, w, st.counter.count_x4, st.fe.corr, st.cfg.interpolation,
                       st.scratch);
  if (!r.valid) {
    record_flag(st.records, p.centre, status_bits::kCrossingRejected);
    return;
  }
  deliver_crossing(st, r);
  const samples_q16 acc1_before = st.acc.acc1_q16;
  const samples_q16 acc2_before = st.acc.acc2_q16;
  accumulators_add(st.acc, r.p1_q16, r.p2_q16);
  record_count_crossing(st.records, static_cast<std::uint64_t>(r.t0_q16 >> 16));
  auto out = [&st](const SyncOutput& o) { step_record(st, o); };
  if (st.cfg.sync == SyncMethod::Turnaround) {
    // The dither-free phase is the fit's linear part at the centre sample: the sync sample's instant.
    sync_add(st.sync,
             sync_turnaround_sample(static_cast<samples_q16>(r.centre << 16), r.dither_free_q32, acc1_before,
                                    acc2_before, r.p1_q16, r.p2_q16),
             out);
  } else if (st.detect.t0_count > 0) {
    const std::uint64_t n = sync_midway_sample(st.detect.last_t0_q16, r.t0_q16);
    if (n + kRingSamples > st.n_next) {
      sync_add(st.sync, SyncSample{static_cast<samples_q16>(n << 16), counter_phase(st, n), acc1_before, acc2_before},
               out);
    }
  }
  dither_timing_update(st.detect, r.t0_q16);
  st.detect.last_dd_q48 = r.dd_q48 < 0 ? -r.dd_q48 : r.dd_q48;
}

/// Stage 1 and the analyses: the windows whose samples are in teach the
/// front end (near a turnaround the beat is slow, so the photodiode
/// bandwidth does not distort the ellipse there) and are analysed. The front
/// end's solve (software double on an M4F: ~40k instructions) runs in a
/// block with no crossing analysis, so the two do not add up in the worst
/// block; at start-up (no correction yet) at once, and never later than the
/// block after it fell due.
void step_crossings(PipelineState& st) {
  const std::uint64_t W = st.d.frontend_half_width;
  const std::uint64_t moment_step = W >= 64 ? W / 64 : 1;
  const bool solve_was_due = st.fe.n_acc >= FrontEndState::kSolveEvery;
  bool analysed = false;
  crossing_detect_take_ready(st.detect, st.n_next, st.d.window_reach,
                             [&](const PendingWindow& p, bool in_ring) {
                               if (!in_ring) return;
                               frontend_accumulate_window(st.fe, st.ring, p.centre - W / 2, p.centre + W / 2,
                                                          moment_step);
                               // Sub-blocks may pass 1024 by one window (65 points): sums stay < 2^63.
                               if (frontend_fold(st.fe) && !st.fe.corr.valid) (void)frontend_solve(st.fe);
                               if (st.fe.corr.valid) {
                                 step_analyse(st, p);
                                 analysed = true;
                               }
                             });
  if (!analysed || solve_was_due) (void)frontend_solve(st.fe);
}

/// A block that does not start where the last one ended: the gap (or
/// overlap) is flagged; overlapping samples are dropped, and across a gap
/// the counter restarts and the waiting windows are lost. Returns false
/// when nothing of the block is left.
bool step_block_boundary(PipelineState& st, const std::int16_t*& in, std::uint32_t& pairs, std::uint64_t& first) {
  if (first == st.n_next || st.n_next == 0) return true;
  if (first > st.n_next) {
    // Every period the gap touches: the ones that miss samples (from
    // n_next) and the one it resumes in (first), where the counter restarts.
    record_gap(st.records, st.n_next, first);
  } else {
    record_flag(st.records, st.n_next, status_bits::kSampleGap);
  }
  if (first < st.n_next) {
    const std::uint64_t skip = st.n_next - first;
    if (skip >= pairs) return false;
    in += 2 * skip;
    pairs -= static_cast<std::uint32_t>(skip);
    first = st.n_next;
  } else {
    st.counter.primed = false;
    crossing_detect_drop_pending(st.detect);
  }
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
  record_status_init(st.records, d.output_period_samples);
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
  const CounterThresholds thr{st.fe.corr.thr1, st.fe.corr.thr2};
  updown_counter_prime(st.counter, in[0], in[1], thr, st.n_next == 0);

  // Stage 5 and the signal monitor, every sample.
  const std::int64_t count_base = st.counter.count_x4;
  ChannelRange range;
  updown_counter_block(st.counter, thr, in, pairs, first, st.ring, range);
  st.n_next = first + pairs;
  record_flag(st.records, first, signal_monitor_block(st.monitor, range, pairs, st.counter.skips));

  // Stage 2, every 4th sample, on the counts the counter stored.
  trigger_block(st.detect, st.ring, first, pairs, count_base);

  // Stages 1, 3, 4, 6, 7 on the windows that are complete.
  step_crossings(st);
  if (!st.fe.corr.valid) record_flag(st.records, first, status_bits::kFrontEndNotReady);
  record_flag(st.records, first, signal_monitor_loss(st.monitor, frontend_status_bits(st.fe)));

  // Stage 6's fallback: the raw counter at the block's output instants, and
  // the instants no turnaround completed in time.
  sync_for_each_instant(st.sync, first, st.n_next,
                        [&st](std::uint64_t t) { sync_snapshot(st.sync, CounterSnapshot{t, counter_phase(st, t)}); });
  record_flag(st.records, first, turnaround_watchdog(st.detect, st.n_next, st.counter.count_x4, st.fe.corr.valid));
  if (st.n_next > st.d.fallback_lag_samples) {
    sync_expire(st.sync, st.n_next - st.d.fallback_lag_samples, [&st](const SyncOutput& o) { step_record(st, o); });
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
