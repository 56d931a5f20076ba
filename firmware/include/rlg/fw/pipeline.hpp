// The lock-in compensation pipeline of the paper's Fig. 1, wired together:
// ADC sample blocks -> up/down counter (every sample, into the sample ring)
// and signal monitor -> turnaround trigger (every 4th sample) -> front-end
// filter and crossing analysis on a window around each turnaround ->
// acc1/acc2 -> sampling and synchronized low-pass -> output records (eq. 6,
// on-device eqs. 7-8) -> record sinks.
//
// The pipeline holds no stage logic: each step of pipeline_process() is a
// call into a stage unit (README, "The firmware": the stage table names each
// unit's kernel).
//
// All state lives in one plain struct the caller allocates once (about
// 100 KB; statically on a target, once at start-up on a host). process()
// never allocates, never throws, and does bounded work per block: every
// sample costs the counter, the trigger and a ring store; each turnaround
// costs one window analysis.
//
// Records leave through record sinks: the one given to pipeline_init(), set
// once and kept across pipeline_reset(), and up to kMaxRecordSinks - 1 more
// attached with pipeline_attach() (the CAN node, a log, a test's tap), each
// called in the order attached. Crossings can be observed the same way
// (pipeline_attach_crossing_sink()).
#pragma once

#include <cstdint>

#include "rlg/fw/accumulators.hpp"
#include "rlg/fw/calibration_estimator.hpp"
#include "rlg/fw/compensation.hpp"
#include "rlg/fw/crossing_detect.hpp"
#include "rlg/fw/crossing_error.hpp"
#include "rlg/fw/disturbance.hpp"
#include "rlg/fw/dynamic_lockin.hpp"
#include "rlg/fw/frontend_filter.hpp"
#include "rlg/fw/orientation_check.hpp"
#include "rlg/fw/output_record.hpp"
#include "rlg/fw/pipeline_config.hpp"
#include "rlg/fw/sample_ring.hpp"
#include "rlg/fw/signal_monitor.hpp"
#include "rlg/fw/status.hpp"
#include "rlg/fw/sync_lowpass.hpp"
#include "rlg/fw/updown_counter.hpp"

namespace rlg::fw {

/// What the pipeline saw of one crossing (for tests and tools; optional).
using CrossingCallback = void (*)(void* context, const CrossingResult& crossing);

struct CrossingSink {
  CrossingCallback fn = nullptr;
  void* context = nullptr;
};

struct PipelineState {
  static constexpr std::uint32_t kMaxRecordSinks = 4;
  static constexpr std::uint32_t kMaxCrossingSinks = 2;

  PipelineConfig cfg;                   ///< in force (compensation and estimator change at run time)
  DerivedConfig d;
  RingEntry ring[kRingSamples];         ///< the sample history (sample_ring.hpp)
  CrossingTables tables;                ///< stage 3's start-up tables
  std::int32_t scratch[2 * CrossingTables::kMaxJ + 1];
  FrontEndState fe;                     ///< stage 1
  CrossingDetectState detect;           ///< stage 2
  AccumulatorState acc;                 ///< stage 4
  UpDownCounterState counter;           ///< stage 5
  SignalMonitorState monitor;
  SyncLowpassState sync;                ///< stage 6
  RecordStatusState records;            ///< stage 7
  DynamicLockinState lockin;            ///< the beat phase locked to the dither?
  std::uint64_t last_crossing_centre;   ///< the last analysed crossing's centre (the lock's charge starts there)
  CalibrationEstimatorState estimator;  ///< eqs. 7-8 on the device
  CompensationConfig compensation;      ///< eq. 6 in force: from the configuration, or the estimator
  DisturbanceState disturbance;         ///< the samples lately disturbed (recovery)
  bool bridge_rejected;                 ///< a crossing was rejected: the next sync sample bridges its gap
  /// Clean turnarounds analysed since start-up or a restart (no correction,
  /// no turnarounds, a gap), up to kSettleTurnarounds: fewer, and the sync
  /// samples are settling (the turnaround offset's IIR, the unwrap's
  /// prediction, the interpolation's first brackets).
  static constexpr std::uint32_t kSettleTurnarounds = 16;
  std::uint32_t settled_turnarounds;
  bool analysed_last_frame;             ///< the frame before analysed a crossing (the front end's solve avoids it)
  std::uint32_t solve_waited;           ///< frames the front end's due solve has waited for a frame pair without analyses
  std::uint64_t n_next;                 ///< index of the next sample expected
  std::uint32_t sequence;               ///< the next record's number

  RecordSink record_sinks[kMaxRecordSinks];
  std::uint32_t n_record_sinks;
  CrossingSink crossing_sinks[kMaxCrossingSinks];
  std::uint32_t n_crossing_sinks;

  OrientationCheckState orientation;    ///< the channels' orientation against the configured calibration (per record; last, off the hot offsets)
};

/// Validate `cfg`, zero the state, precompute the window weights, and set
/// the record sink (`sink.fn` may be null: records then go only to sinks
/// attached later). The sink is set here once; pipeline_reset() keeps it.
Status pipeline_init(PipelineState& st, const PipelineConfig& cfg, RecordSink sink);

/// Start again from `cfg` (a RESET command, a new run): the same as
/// pipeline_init() except that every attached record and crossing sink
/// stays. On a refused `cfg` nothing changes.
Status pipeline_reset(PipelineState& st, const PipelineConfig& cfg);

/// Attach one more record consumer (the CAN node, a log, a tap): it gets
/// every record after the sinks attached before it. TooManySinks when all
/// kMaxRecordSinks slots are taken, NoSink without a function; nothing
/// changes then.
Status pipeline_attach(PipelineState& st, RecordSink sink);

/// Attach an observer of every analysed crossing (TooManySinks, NoSink as
/// pipeline_attach()).
Status pipeline_attach_crossing_sink(PipelineState& st, CrossingSink sink);

/// Process one block of interleaved samples (ch1, ch2, ...), `pairs` <=
/// kMaxBlockSamples (else BlockTooLong, nothing processed), the first one
/// being sample `first_sample` of the stream. A block that does not start
/// where the last one ended is still processed (the gap is flagged).
Status pipeline_process(PipelineState& st, const std::int16_t* interleaved, std::uint32_t pairs,
                        std::uint64_t first_sample);

/// Put a and b of eq. 6 in force from the next record on (range as
/// validate(): CompensationOutOfRange, nothing changed, when beyond it).
Status pipeline_set_compensation(PipelineState& st, const CompensationConfig& c);

/// Start on-device estimation of a and b afresh (empty window); the
/// compensation in force stays until the first solve.
void pipeline_start_estimator(PipelineState& st, const EstimatorConfig& cfg);

/// Stop on-device estimation; the last estimate (or the configured a, b)
/// stays in force.
void pipeline_stop_estimator(PipelineState& st);

}  // namespace rlg::fw
