// The gyro as a CAN node: turns output records into frames in a bounded
// transmit queue, answers configuration commands, and keeps the counters of
// the node status frame. Bindings (Linux SocketCAN, STM32H7 FDCAN, the QEMU
// image) move frames between this queue and their bus; the node never blocks.
//
// Usage per binding main loop:
//   pipeline_init(pipeline, boot_cfg, sink);                      // the program's own record sink, or none
//   node_init(node, pipeline, FrameFormat::Classic);              // attaches the node as a record sink
//   pipeline_process(pipeline, block, pairs, first);              // records -> node.tx
//   node_on_frame(node, received_frame);                          // commands (between blocks)
//   while (tx_peek(node.tx, f)) { if (bus_send(f)) tx_pop(node.tx); else break; }
//
// The queue holds records, not frames: 1,024 of them (64 KB), so the burst
// of a 10 s gap at 100 records/s (1,000 records made at once) reaches the
// bus whole and in order, paced by the bus (firmware/can-protocol.md, "When
// the bus is in trouble", for the figures). A longer burst is dropped
// record by record, counted (NODE_STATUS RecordsDropped) and flagged on the
// next record queued (status_bits::kCanRecordsDropped): never silently.
#pragma once

#include <cstdint>

#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/pipeline.hpp"

namespace rlg::fw::can {

/// The transmit side, bounded, no heap. Records wait whole in a ring, each
/// with the NODE_STATUS of its time, and go out one at a time as their
/// frames (`sending`); answers to commands (ACK, the QueryStatus frames)
/// wait in a small ring of their own and go out first, so an ACK never
/// waits behind a burst of records. A record that finds the ring full is
/// dropped whole and counted, never part of one.
struct TxQueue {
  static constexpr std::uint32_t kRecordCapacity = 1024;  ///< records (power of 2): a 10 s gap at 100 records/s
  static constexpr std::uint32_t kAnswerCapacity = 16;    ///< frames (power of 2): ACKs and QueryStatus answers
  struct Entry {
    OutputRecord record;
    NodeStatus status;               ///< the node status as the record was queued
    std::uint8_t status_counter = 0;
  };
  FrameFormat format = FrameFormat::Classic;
  Entry records[kRecordCapacity];
  std::uint32_t record_head = 0, record_count = 0;
  Frame answers[kAnswerCapacity];
  std::uint32_t answer_head = 0, answer_count = 0;
  Frame sending[kMaxFramesPerRecord + 1];  ///< the head record's frames, its NODE_STATUS last
  std::uint32_t sending_count = 0, sending_next = 0;
  std::uint32_t high_water = 0;       ///< most records waiting at once
  std::uint64_t dropped_records = 0;  ///< whole records the ring had no room for
  std::uint64_t dropped_frames = 0;   ///< answers without room, and frames the binding gave up on
};
/// Empty the queue (the counters stay); records go out in `format`.
void tx_clear(TxQueue& q, FrameFormat format);
/// Queue a record with its node status; false (and counted) when full.
bool tx_push_record(TxQueue& q, const OutputRecord& record, const NodeStatus& status, std::uint8_t status_counter);
/// Queue answer frames, all n or none; false (and counted as dropped) when full.
bool tx_push(TxQueue& q, const Frame* frames, std::uint32_t n);
/// The next frame to send (an answer first, else the head record's next frame).
bool tx_peek(const TxQueue& q, Frame& out);
/// That frame was sent (or given up on by the binding, which counts it).
void tx_pop(TxQueue& q);
/// Frames still to send: answers, the head record's rest, the records behind it.
std::uint64_t tx_frames_waiting(const TxQueue& q);

struct NodeState {
  PipelineState* pipeline = nullptr;
  PipelineConfig boot_cfg{};
  TxQueue tx;                          ///< its format is the node's frame format
  std::int64_t staged_a_q40 = 0, staged_b_q40 = 0;
  bool staged_a = false, staged_b = false;
  std::uint8_t status_counter = 0;
  /// The current or last run of records the queue dropped (sequences
  /// first..last); while it is open the next record queued closes it and
  /// carries kCanRecordsDropped.
  std::uint32_t drop_first_sequence = 0, drop_last_sequence = 0;
  bool drop_open = false;
  std::uint32_t drop_runs = 0;         ///< runs of dropped records begun since start
  std::uint16_t adc_lost_blocks = 0;   ///< set by the binding (saturating)
  bool bus_recovered = false;          ///< set by the binding after bus-off / interface down
  Refusal last_refusal = Refusal::None;
  std::uint64_t commands_accepted = 0, commands_refused = 0;
  std::uint32_t resets = 0;
};

/// Bind the node to `pipeline`, which must be initialised: its configuration
/// now is the boot configuration a RESET command returns to (the pipeline's
/// sinks stay across a RESET). Attaches the node as one of the pipeline's
/// record sinks (pipeline_attach(); its Status).
Status node_init(NodeState& node, PipelineState& pipeline, FrameFormat format);

/// node_init() without attaching: the binding hands each record to
/// node_record() itself (the QEMU capture runner does, to keep the framing
/// outside the interval it measures).
void node_bind(NodeState& node, PipelineState& pipeline, FrameFormat format);

/// Queue a record with its NODE_STATUS (whole, or dropped and counted when
/// the queue has no room; the next record queued then carries
/// kCanRecordsDropped).
void node_record(NodeState& node, const OutputRecord& record);

/// The node as a record sink (what node_init() attaches).
RecordSink node_record_sink(NodeState& node);

/// Handle a received frame: commands are applied (or refused, changing
/// nothing) and acknowledged through the queue; other ids are ignored.
/// Returns the refusal (None when accepted or not for us).
Refusal node_on_frame(NodeState& node, const Frame& frame);

NodeStatus node_status(const NodeState& node);
/// Count lost ADC blocks reported by the binding (saturating at 0xFFFF).
void node_add_lost_blocks(NodeState& node, std::uint32_t n);

}  // namespace rlg::fw::can
