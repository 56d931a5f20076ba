// libFuzzer target: the gyro's command handling (firmware can_node.cpp:
// node_on_frame on a live pipeline) on arbitrary frames. The protocol's
// promises are checked on every frame:
//  - a refused command changes nothing (compensation in force, estimator,
//    staged a and b, the pipeline's sequence);
//  - every frame on the gyro's command ids is answered by exactly one ACK
//    (QUERY_STATUS adds NODE_STATUS, PARAM_A, PARAM_B before it), echoing
//    the opcode and counter; other frames are not answered.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>

#include "fuzz_frames.hpp"
#include "rlg/fw/can_node.hpp"

namespace can = rlg::fw::can;

namespace {

struct Node {
  std::unique_ptr<rlg::fw::PipelineState> pipeline = std::make_unique<rlg::fw::PipelineState>();
  std::unique_ptr<can::NodeState> node = std::make_unique<can::NodeState>();
  Node() {
    rlg::fw::PipelineConfig cfg;
    cfg.sample_rate_hz = 2'000'000;
    cfg.dither_frequency_millihz = 359'000;
    cfg.output_rate_millihz = 100'000;
    cfg.adc_bits = 14;
    if (rlg::fw::pipeline_init(*pipeline, cfg, rlg::fw::RecordSink{}) != rlg::fw::Status::Ok ||
        can::node_init(*node, *pipeline, can::FrameFormat::Classic) != rlg::fw::Status::Ok) {
      __builtin_trap();
    }
  }
};

struct Snapshot {
  rlg::fw::CompensationConfig comp;
  rlg::fw::EstimatorConfig est;
  std::int64_t sa, sb;
  bool has_a, has_b;
  std::uint32_t sequence, resets;
};

Snapshot snap(const Node& n) {
  return {n.pipeline->compensation, n.pipeline->cfg.estimator, n.node->staged_a_q40, n.node->staged_b_q40,
          n.node->staged_a, n.node->staged_b, n.pipeline->sequence, n.node->resets};
}

bool same(const Snapshot& a, const Snapshot& b) {
  return a.comp.enabled == b.comp.enabled && a.comp.a_q40 == b.comp.a_q40 && a.comp.b_q40 == b.comp.b_q40 &&
         a.est.enabled == b.est.enabled && a.est.sub_records == b.est.sub_records &&
         a.est.sub_windows == b.est.sub_windows && a.sa == b.sa && a.sb == b.sb && a.has_a == b.has_a &&
         a.has_b == b.has_b && a.sequence == b.sequence && a.resets == b.resets;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Node n;  // one node for the whole run: state carries over, as on a bus
  rlg::fuzz::FrameReader in{data, size};
  can::Frame f;
  while (in.next(f)) {
    can::tx_clear(n.node->tx, n.node->tx.format);
    const Snapshot before = snap(n);
    const can::ParseResult p = can::parse_command(f);
    const can::Refusal r = can::node_on_frame(*n.node, f);
    const Snapshot after = snap(n);
    if (!p.for_us) {
      RLG_FUZZ_CHECK(r == can::Refusal::None && can::tx_frames_waiting(n.node->tx) == 0 && same(before, after));
      continue;
    }
    if (r != can::Refusal::None) RLG_FUZZ_CHECK(same(before, after));
    const bool query = r == can::Refusal::None && p.command.opcode == can::Opcode::QueryStatus;
    RLG_FUZZ_CHECK(can::tx_frames_waiting(n.node->tx) == (query ? 4U : 1U));
    can::Frame last;
    while (can::tx_peek(n.node->tx, last) && can::tx_frames_waiting(n.node->tx) > 1) can::tx_pop(n.node->tx);
    can::Ack a;
    RLG_FUZZ_CHECK(can::unpack_ack(last, a));
    RLG_FUZZ_CHECK(a.result == r && a.counter == p.command.counter &&
                   a.opcode == static_cast<std::uint8_t>(p.command.opcode));
    if (r == can::Refusal::None && p.command.opcode == can::Opcode::ApplyAb && p.command.flag == 1) {
      RLG_FUZZ_CHECK(after.comp.enabled && after.comp.a_q40 == before.sa && after.comp.b_q40 == before.sb);
    }
  }
  return 0;
}
