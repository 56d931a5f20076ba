#include "rlg/fw/can_node.hpp"

namespace rlg::fw::can {

static_assert((TxQueue::kRecordCapacity & (TxQueue::kRecordCapacity - 1)) == 0, "record capacity must be a power of 2");
static_assert((TxQueue::kAnswerCapacity & (TxQueue::kAnswerCapacity - 1)) == 0, "answer capacity must be a power of 2");

namespace {

/// The head record's frames into `sending` (when there is a head record).
void stage_head(TxQueue& q) {
  q.sending_next = 0;
  q.sending_count = 0;
  if (q.record_count == 0) return;
  const TxQueue::Entry& e = q.records[q.record_head];
  const std::uint32_t n = pack_record(e.record, q.format, q.sending);
  q.sending[n] = pack_node_status(e.status, e.status_counter);
  q.sending_count = n + 1;
}

std::uint32_t frames_per_record(FrameFormat format) {
  return (format == FrameFormat::Fd ? 1U : kRecordFramesClassic) + 1U;  // with its NODE_STATUS
}

}  // namespace

void tx_clear(TxQueue& q, FrameFormat format) {
  q.format = format;
  q.record_head = q.record_count = 0;
  q.answer_head = q.answer_count = 0;
  q.sending_count = q.sending_next = 0;
}

bool tx_push_record(TxQueue& q, const OutputRecord& record, const NodeStatus& status, std::uint8_t status_counter) {
  if (q.record_count == TxQueue::kRecordCapacity) {
    ++q.dropped_records;
    return false;
  }
  q.records[(q.record_head + q.record_count) & (TxQueue::kRecordCapacity - 1)] = TxQueue::Entry{record, status, status_counter};
  ++q.record_count;
  if (q.record_count == 1) stage_head(q);
  if (q.record_count > q.high_water) q.high_water = q.record_count;
  return true;
}

bool tx_push(TxQueue& q, const Frame* frames, std::uint32_t n) {
  if (n > TxQueue::kAnswerCapacity - q.answer_count) {
    q.dropped_frames += n;
    return false;
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    q.answers[(q.answer_head + q.answer_count) & (TxQueue::kAnswerCapacity - 1)] = frames[i];
    ++q.answer_count;
  }
  return true;
}

bool tx_peek(const TxQueue& q, Frame& out) {
  if (q.answer_count > 0) {
    out = q.answers[q.answer_head];
    return true;
  }
  if (q.sending_next == q.sending_count) return false;
  out = q.sending[q.sending_next];
  return true;
}

void tx_pop(TxQueue& q) {
  if (q.answer_count > 0) {
    q.answer_head = (q.answer_head + 1) & (TxQueue::kAnswerCapacity - 1);
    --q.answer_count;
    return;
  }
  if (q.sending_next == q.sending_count) return;
  if (++q.sending_next < q.sending_count) return;
  // The head record is out: the next one's frames.
  q.record_head = (q.record_head + 1) & (TxQueue::kRecordCapacity - 1);
  --q.record_count;
  stage_head(q);
}

std::uint64_t tx_frames_waiting(const TxQueue& q) {
  const std::uint64_t behind = q.record_count > 0 ? q.record_count - 1U : 0U;
  return q.answer_count + (q.sending_count - q.sending_next) + behind * frames_per_record(q.format);
}

NodeStatus node_status(const NodeState& node) {
  NodeStatus s;
  s.records_dropped = node.tx.dropped_records > 0xFFFFU ? 0xFFFF : static_cast<std::uint16_t>(node.tx.dropped_records);
  s.adc_lost_blocks = node.adc_lost_blocks;
  const PipelineState& p = *node.pipeline;
  std::uint8_t flags = 0;
  if (p.compensation.enabled) flags |= node_flags::kCompensationOn;
  if (p.cfg.estimator.enabled) flags |= node_flags::kCalibrating;
  if (p.estimator.valid) flags |= node_flags::kEstimateValid;
  if (node.bus_recovered) flags |= node_flags::kBusRecovered;
  if (node.tx.format == FrameFormat::Fd) flags |= node_flags::kFdFrames;
  if (node.tx.dropped_frames > 0) flags |= node_flags::kFramesDropped;
  s.flags = flags;
  s.last_refusal = static_cast<std::uint8_t>(node.last_refusal);
  return s;
}

void node_add_lost_blocks(NodeState& node, std::uint32_t n) {
  const std::uint32_t sum = node.adc_lost_blocks + n;
  node.adc_lost_blocks = sum > 0xFFFFU ? 0xFFFF : static_cast<std::uint16_t>(sum);
}

void node_record(NodeState& node, const OutputRecord& record) {
  OutputRecord r = record;
  if (node.drop_open) r.status |= status_bits::kCanRecordsDropped;
  // The status frame goes with the record, so a consumer sees drops and
  // lost blocks at the output rate.
  if (tx_push_record(node.tx, r, node_status(node), node.status_counter)) {
    ++node.status_counter;
    node.drop_open = false;
    return;
  }
  if (!node.drop_open) {
    node.drop_first_sequence = record.sequence;
    node.drop_open = true;
    ++node.drop_runs;
  }
  node.drop_last_sequence = record.sequence;
}

RecordSink node_record_sink(NodeState& node) {
  return RecordSink{[](void* context, const OutputRecord& r) { node_record(*static_cast<NodeState*>(context), r); },
                    &node};
}

void node_bind(NodeState& node, PipelineState& pipeline, FrameFormat format) {
  node.pipeline = &pipeline;
  node.boot_cfg = pipeline.cfg;
  tx_clear(node.tx, format);
  node.staged_a = node.staged_b = false;
  node.last_refusal = Refusal::None;
}

Status node_init(NodeState& node, PipelineState& pipeline, FrameFormat format) {
  node_bind(node, pipeline, format);
  return pipeline_attach(pipeline, node_record_sink(node));
}

Refusal node_on_frame(NodeState& node, const Frame& frame) {
  const ParseResult p = parse_command(frame);
  if (!p.for_us) return Refusal::None;
  const auto opcode = static_cast<std::uint8_t>(p.command.opcode);
  auto answer = [&](Refusal r, std::uint32_t detail) {
    if (r == Refusal::None) {
      ++node.commands_accepted;
    } else {
      ++node.commands_refused;
      node.last_refusal = r;
    }
    // An ACK must not be lost behind a full queue of records: if there is
    // no room it is dropped and counted like any frame.
    const Frame ack = make_ack(opcode, r, detail, p.command.counter);
    tx_push(node.tx, &ack, 1);
    return r;
  };
  if (p.refusal != Refusal::None) return answer(p.refusal, p.detail);
  PipelineState& st = *node.pipeline;
  const Command& c = p.command;
  switch (c.opcode) {
    case Opcode::SetA:
      node.staged_a_q40 = c.value_q40;
      node.staged_a = true;
      break;
    case Opcode::SetB:
      node.staged_b_q40 = c.value_q40;
      node.staged_b = true;
      break;
    case Opcode::ApplyAb: {
      if (st.cfg.estimator.enabled) return answer(Refusal::Busy, 0);
      CompensationConfig comp = st.compensation;
      if (c.flag == 1) {
        if (!node.staged_a || !node.staged_b) return answer(Refusal::NotStaged, (node.staged_a ? 0U : 1U) | (node.staged_b ? 0U : 2U));
        comp.a_q40 = node.staged_a_q40;
        comp.b_q40 = node.staged_b_q40;
        comp.enabled = true;
      } else {
        comp.enabled = false;
      }
      if (pipeline_set_compensation(st, comp) != Status::Ok) return answer(Refusal::ValueOutOfRange, 1);
      node.staged_a = node.staged_b = false;
      break;
    }
    case Opcode::StartCalibration: {
      EstimatorConfig e;
      e.enabled = true;
      e.sub_records = c.sub_records;
      e.sub_windows = c.sub_windows;
      pipeline_start_estimator(st, e);
      break;
    }
    case Opcode::StopCalibration: pipeline_stop_estimator(st); break;
    case Opcode::Reset: {
      // Restart from the boot configuration; the pipeline keeps its sinks,
      // the queue keeps what it holds (records already made are still true),
      // counters survive.
      if (pipeline_reset(st, node.boot_cfg) != Status::Ok) {
        return answer(Refusal::ValueOutOfRange, 6);
      }
      node.staged_a = node.staged_b = false;
      ++node.resets;
      break;
    }
    case Opcode::QueryStatus: {
      Frame f[3] = {pack_node_status(node_status(node), node.status_counter++),
                    pack_param(kIdParamA, st.compensation.a_q40, node.status_counter),
                    pack_param(kIdParamB, st.compensation.b_q40, node.status_counter)};
      tx_push(node.tx, f, 3);
      break;
    }
  }
  return answer(Refusal::None, 0);
}

}  // namespace rlg::fw::can
