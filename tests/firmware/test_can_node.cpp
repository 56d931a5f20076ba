// The gyro as a CAN node, on the simulator's stream: records reach the bus
// bit-exact, commands change what they say and refused ones change nothing,
// the burst after a 10 s gap reaches a bus of finite rate whole and in
// order, and a longer burst or a stalled bus drops whole records, counts
// them and flags the next record sent.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "fw_sim_harness.hpp"
#include "record_expect.hpp"
#include "rlg/fw/can_node.hpp"
#include "rlg/sim/scenario.hpp"

using namespace rlg;
using namespace rlg::fw::can;

namespace {

struct Bus {
  RecordAssembler assembler;
  std::vector<fw::OutputRecord> records;
  std::vector<Ack> acks;
  std::vector<Frame> other;  // node status, params
  std::vector<NodeStatus> statuses;
};

void take(Bus& bus, const Frame& f) {
  {
    fw::OutputRecord r{};
    const FeedResult res = feed(bus.assembler, f, r);
    if (res == FeedResult::Complete) {
      bus.records.push_back(r);
    } else if (res == FeedResult::NotRecord) {
      Ack a;
      NodeStatus s;
      if (unpack_ack(f, a)) {
        bus.acks.push_back(a);
      } else if (unpack_node_status(f, s)) {
        bus.statuses.push_back(s);
      } else {
        bus.other.push_back(f);
      }
    }
  }
}

void drain(NodeState& node, Bus& bus) {
  Frame f;
  while (tx_peek(node.tx, f)) {
    tx_pop(node.tx);
    take(bus, f);
  }
}

/// A classic bus of finite rate: its frames take their worst-case 135 bits
/// (8 data bytes, 11-bit id, every stuff bit), at 500 kbit/s; time is the
/// stream's, and an idle bus banks no time for later frames.
struct PacedBus {
  static constexpr double kBitsPerFrame = 135;
  double bit_rate = 500e3;
  double credit_bits = 0;
  std::uint64_t frames = 0;
  void run(NodeState& node, Bus& bus, std::uint32_t pairs, double fs) {
    credit_bits += pairs * bit_rate / fs;
    Frame f;
    while (credit_bits >= kBitsPerFrame && tx_peek(node.tx, f)) {
      tx_pop(node.tx);
      take(bus, f);
      credit_bits -= kBitsPerFrame;
      ++frames;
    }
    if (tx_frames_waiting(node.tx) == 0 && credit_bits > kBitsPerFrame) credit_bits = kBitsPerFrame;
  }
};

/// A source whose stream resumes `gap_pairs` later: the pipeline sees the
/// samples that follow a gap of that many (the board's FIFO lost them).
template <class S>
struct LaterSource {
  S& src;
  std::uint64_t gap_pairs;
  hal::AdcRead read(std::span<std::int16_t> buf) {
    hal::AdcRead r = src.read(buf);
    r.first_sample += gap_pairs;
    return r;
  }
  double sample_rate_hz() const { return src.sample_rate_hz(); }
  int bits() const { return src.bits(); }
  std::int64_t total_pairs() const { return src.total_pairs(); }
};
struct NodeRun {
  sim::Scenario scenario;
  fw::PipelineConfig cfg;
  std::unique_ptr<hal::SimAdcSource> source;
  std::unique_ptr<fw::PipelineState> pipeline = std::make_unique<fw::PipelineState>();
  std::unique_ptr<NodeState> node = std::make_unique<NodeState>();
  std::vector<std::int16_t> buf = std::vector<std::int16_t>(2 * fw::kMaxBlockSamples);
  std::uint64_t done = 0;
  std::uint64_t gap_pairs = 0;               ///< samples the stream has skipped so far
  std::vector<fw::OutputRecord> made;        ///< every record the pipeline made, as it made it

  explicit NodeRun(double duration_s, double output_hz = 10.0) {
    scenario = sim::load_scenario("paper");
    scenario.duration_s = duration_s;
    cfg = test::config_for(scenario, output_hz);
    source = std::make_unique<hal::SimAdcSource>(scenario);
    const fw::RecordSink keep{[](void* ctx, const fw::OutputRecord& r) { static_cast<NodeRun*>(ctx)->made.push_back(r); },
                              this};
    EXPECT_EQ(fw::pipeline_init(*pipeline, cfg, keep), fw::Status::Ok);
    EXPECT_EQ(node_init(*node, *pipeline, FrameFormat::Classic), fw::Status::Ok);
  }
  /// Process up to `seconds` more of the stream; after each block drain
  /// the queue onto `bus` (if any), or let `paced` take what its rate allows.
  void advance(double seconds, Bus* bus, PacedBus* paced = nullptr) {
    const auto until = std::min<std::uint64_t>(done + static_cast<std::uint64_t>(seconds * scenario.sample_rate_hz),
                                               static_cast<std::uint64_t>(source->total_pairs()));
    if (done >= until) return;
    hal::BoundedSource<hal::SimAdcSource> part(*source, done, until);
    LaterSource<hal::BoundedSource<hal::SimAdcSource>> later{part, gap_pairs};
    const hal::RunEnd e = hal::run_blocks(later, *pipeline, buf, [&](const hal::AdcRead& r) {
      if (paced) {
        paced->run(*node, *bus, r.pairs, scenario.sample_rate_hz);
      } else if (bus) {
        drain(*node, *bus);
      }
      return true;
    });
    EXPECT_EQ(e.status, fw::Status::Ok);
    done += e.pairs;
  }
  /// The stream skips `seconds`: the next block comes that much later.
  void gap(double seconds) { gap_pairs += static_cast<std::uint64_t>(seconds * scenario.sample_rate_hz); }
  Refusal send(Command c, Bus& bus) {
    const Refusal r = node_on_frame(*node, make_command(c));
    drain(*node, bus);
    return r;
  }
};

Command cmd(Opcode o, std::uint8_t counter, std::int64_t value = 0, std::uint8_t flag = 0) {
  Command c;
  c.opcode = o;
  c.counter = counter;
  c.value_q40 = value;
  c.flag = flag;
  return c;
}

}  // namespace

TEST(TxQueue, RecordsWaitWholeAnswersGoFirstAndTheQueueFitsTheBoard) {
  auto q = std::make_unique<TxQueue>();
  tx_clear(*q, FrameFormat::Classic);
  fw::OutputRecord r{};
  std::uint32_t pushed = 0;
  for (r.sequence = 0; tx_push_record(*q, r, NodeStatus{}, 0); ++r.sequence) ++pushed;
  EXPECT_EQ(pushed, TxQueue::kRecordCapacity);
  EXPECT_EQ(q->dropped_records, 1u) << "the one that found no room";
  EXPECT_EQ(tx_frames_waiting(*q), 8u * pushed) << "7 record frames and a NODE_STATUS each";
  Frame out;
  // Two frames of record 0, then an ACK: it goes out next, before the record's rest.
  for (std::uint32_t k = 0; k < 2; ++k) {
    ASSERT_TRUE(tx_peek(*q, out));
    EXPECT_EQ(out.id, kIdG + k);
    tx_pop(*q);
  }
  const Frame ack = make_ack(1, Refusal::None, 0, 9);
  ASSERT_TRUE(tx_push(*q, &ack, 1));
  ASSERT_TRUE(tx_peek(*q, out));
  EXPECT_EQ(out.id, kIdAck);
  tx_pop(*q);
  for (std::uint32_t k = 2; k < 8; ++k) {  // the rest of record 0
    ASSERT_TRUE(tx_peek(*q, out));
    tx_pop(*q);
  }
  RecordAssembler a;
  std::uint32_t expect = 1, node_statuses = 0;
  while (tx_peek(*q, out)) {
    tx_pop(*q);
    fw::OutputRecord got{};
    if (feed(a, out, got) == FeedResult::Complete) {
      EXPECT_EQ(got.sequence, expect++);
    }
    node_statuses += out.id == kIdNodeStatus;
  }
  EXPECT_EQ(expect, TxQueue::kRecordCapacity) << "every record whole and in order";
  EXPECT_EQ(node_statuses, TxQueue::kRecordCapacity - 1);
  EXPECT_EQ(a.incomplete, 0u);
  EXPECT_EQ(tx_frames_waiting(*q), 0u);
  // 1,024 records in 64 KB + the frames on their way: within the 487 KB of
  // AXI SRAM the STM32H7 image leaves free (hal/stm32h7/README.md).
  EXPECT_LE(sizeof(TxQueue), 70u * 1024u);
}

TEST(CanNode, RecordsOnTheBusEqualThePipelineAndCompensationAppliesExactly) {
  // Reference: the pipeline alone.
  sim::Scenario s = sim::load_scenario("paper");
  s.duration_s = 4.0;
  const test::HarnessResult ref = test::run_firmware(s, test::config_for(s, 10.0));
  ASSERT_GE(ref.records.size(), 35u);

  NodeRun run(4.0);
  Bus bus;
  run.advance(2.0, &bus);
  const std::size_t before = bus.records.size();
  ASSERT_GE(before, 15u);
  const std::int64_t a_q40 = 150'000'000, b_q40 = -90'000'000;  // ~1.4e-4, -8e-5 counts per sample unit
  EXPECT_EQ(run.send(cmd(Opcode::SetA, 1, a_q40), bus), Refusal::None);
  EXPECT_EQ(run.send(cmd(Opcode::SetB, 2, b_q40), bus), Refusal::None);
  EXPECT_EQ(run.send(cmd(Opcode::ApplyAb, 3, 0, 1), bus), Refusal::None);
  run.advance(10.0, &bus);
  ASSERT_EQ(bus.acks.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(bus.acks[i].counter, i + 1) << "the host's counter is echoed";
    EXPECT_EQ(bus.acks[i].result, Refusal::None);
  }
  ASSERT_EQ(bus.records.size(), ref.records.size());
  EXPECT_EQ(bus.assembler.crc_errors, 0u);
  EXPECT_EQ(bus.assembler.incomplete, 0u);
  std::size_t compensated = 0;
  for (std::size_t i = 0; i < bus.records.size(); ++i) {
    const fw::OutputRecord& got = bus.records[i];
    // The pipeline's record, with G as eq. 6 makes it: X before the
    // command, X - ((a Y + b Z) >> 32) after it.
    fw::OutputRecord want = ref.records[i];
    want.g_q24 = i < before ? want.x_q24 : want.x_q24 - ((a_q40 * want.y_q16 + b_q40 * want.z_q16) >> 32);
    test::expect_same_record(got, want);
    if (i >= before) compensated += got.g_q24 != got.x_q24;
  }
  EXPECT_GE(compensated, 15u);
  // One node status per record, nothing dropped.
  EXPECT_EQ(bus.statuses.size(), bus.records.size());
  EXPECT_EQ(bus.statuses.back().records_dropped, 0);
  EXPECT_TRUE(bus.statuses.back().flags & node_flags::kCompensationOn);
}

TEST(CanNode, RefusedCommandsChangeNothing) {
  NodeRun run(1.0);
  Bus bus;
  run.advance(0.3, &bus);
  const fw::CompensationConfig before = run.pipeline->compensation;
  Frame bad = make_command(cmd(Opcode::SetA, 5, 1000));
  bad.data[2] ^= 0x40;  // corrupted on the wire
  EXPECT_EQ(node_on_frame(*run.node, bad), Refusal::BadCrc);
  EXPECT_EQ(run.send(cmd(Opcode::SetB, 6, 3'000'000'000LL), bus), Refusal::ValueOutOfRange);
  EXPECT_EQ(run.send(cmd(Opcode::ApplyAb, 7, 0, 1), bus), Refusal::NotStaged);
  Frame unknown = make_command(cmd(Opcode::SetA, 8, 1000));
  unknown.id = 0x14E;
  seal(unknown, 8);
  EXPECT_EQ(node_on_frame(*run.node, unknown), Refusal::UnknownId);
  drain(*run.node, bus);
  EXPECT_FALSE(run.node->staged_a);
  EXPECT_FALSE(run.node->staged_b);
  EXPECT_EQ(run.pipeline->compensation.enabled, before.enabled);
  EXPECT_EQ(run.pipeline->compensation.a_q40, before.a_q40);
  ASSERT_EQ(bus.acks.size(), 4u);
  EXPECT_EQ(bus.acks[0].result, Refusal::BadCrc);
  EXPECT_EQ(bus.acks[1].result, Refusal::ValueOutOfRange);
  EXPECT_EQ(bus.acks[1].detail, 2u);
  EXPECT_EQ(bus.acks[2].result, Refusal::NotStaged);
  EXPECT_EQ(bus.acks[2].detail, 3u) << "neither a nor b staged";
  EXPECT_EQ(bus.acks[3].result, Refusal::UnknownId);
  EXPECT_EQ(run.node->commands_refused, 4u);
  EXPECT_EQ(run.node->commands_accepted, 0u);
  run.advance(1.0, &bus);
  ASSERT_FALSE(bus.statuses.empty());
  EXPECT_EQ(bus.statuses.back().last_refusal, static_cast<std::uint8_t>(Refusal::UnknownId));
}

TEST(CanNode, CalibrationBusyQueryAndReset) {
  NodeRun run(3.0);
  Bus bus;
  run.advance(0.5, &bus);
  Command start = cmd(Opcode::StartCalibration, 1);
  start.sub_records = 5;
  start.sub_windows = 2;
  EXPECT_EQ(run.send(start, bus), Refusal::None);
  EXPECT_TRUE(run.pipeline->cfg.estimator.enabled);
  EXPECT_EQ(run.pipeline->estimator.cfg.sub_records, 5u);
  EXPECT_EQ(run.send(cmd(Opcode::SetA, 2, 10), bus), Refusal::None);
  EXPECT_EQ(run.send(cmd(Opcode::SetB, 3, 20), bus), Refusal::None);
  EXPECT_EQ(run.send(cmd(Opcode::ApplyAb, 4, 0, 1), bus), Refusal::Busy);
  EXPECT_EQ(run.send(cmd(Opcode::StopCalibration, 5), bus), Refusal::None);
  EXPECT_EQ(run.send(cmd(Opcode::ApplyAb, 6, 0, 1), bus), Refusal::None);
  EXPECT_EQ(run.pipeline->compensation.a_q40, 10);
  EXPECT_EQ(run.pipeline->compensation.b_q40, 20);
  bus.other.clear();
  EXPECT_EQ(run.send(cmd(Opcode::QueryStatus, 7), bus), Refusal::None);
  ASSERT_EQ(bus.other.size(), 2u);
  EXPECT_EQ(bus.other[0].id, kIdParamA);
  EXPECT_EQ(unpack_int48(bus.other[0].data), 10);
  EXPECT_EQ(bus.other[1].id, kIdParamB);
  EXPECT_EQ(unpack_int48(bus.other[1].data), 20);
  EXPECT_TRUE(bus.statuses.back().flags & node_flags::kCompensationOn);
  EXPECT_FALSE(bus.statuses.back().flags & node_flags::kCalibrating);

  run.advance(1.0, &bus);
  const std::uint32_t last_seq = bus.records.back().sequence;
  EXPECT_GE(last_seq, 5u);
  EXPECT_EQ(run.send(cmd(Opcode::Reset, 8), bus), Refusal::None);
  EXPECT_FALSE(run.pipeline->compensation.enabled) << "back to the boot configuration";
  const std::size_t n = bus.records.size();
  run.advance(1.0, &bus);
  ASSERT_GT(bus.records.size(), n);
  EXPECT_EQ(run.node->resets, 1u);
  EXPECT_EQ(bus.records[n].sequence, 0u) << "the pipeline restarted";
}

TEST(CanNode, TheBurstAfterA10SecondGapReachesA500kbitBusWholeAndInOrder) {
  // 100 records/s; after 1 s the stream skips 10 s (the front end's FIFO
  // lost them): the pipeline makes the gap's 1,000 records at once. A
  // 500 kbit/s bus sends 3,704 frames/s (8 per record: 463 records/s), so
  // beside the 100 records/s that keep coming the burst is out in
  // 1000 / (463 - 100) = 2.75 s.
  NodeRun run(6.0, 100.0);
  Bus bus;
  PacedBus paced;
  run.advance(1.0, &bus, &paced);
  const std::size_t before = bus.records.size();
  run.gap(10.0);
  run.advance(0.01, &bus, &paced);  // the block after the gap
  const std::size_t burst = run.made.size() - before;
  EXPECT_GE(burst, 1000u);
  EXPECT_GE(run.node->tx.high_water, 1000u);
  // Drained 2.5-3.0 s after the stream resumed, as the bus's rate says.
  double drained_s = 0;
  for (int step = 1; step <= 400 && drained_s == 0; ++step) {
    run.advance(0.01, &bus, &paced);
    if (tx_frames_waiting(run.node->tx) <= 8) drained_s = 0.01 * (step + 1);
  }
  EXPECT_GT(drained_s, 2.5);
  EXPECT_LT(drained_s, 3.0);
  run.advance(1.0, &bus, &paced);
  drain(*run.node, bus);
  // Every record the pipeline made is on the bus, in order, bit for bit.
  EXPECT_EQ(run.node->tx.dropped_records, 0u);
  EXPECT_EQ(bus.assembler.incomplete, 0u);
  ASSERT_EQ(bus.records.size(), run.made.size());
  for (std::size_t i = 0; i < bus.records.size(); ++i) {
    EXPECT_EQ(bus.records[i].sequence, i);
    test::expect_same_record(bus.records[i], run.made[i]);
  }
  EXPECT_EQ(bus.statuses.back().records_dropped, 0);
}

TEST(CanNode, ABurstLongerThanTheQueueDropsWholeRecordsCountsThemAndFlagsTheNextOne) {
  // A 12 s gap at 100 records/s: 1,200 records at once into a queue of 1,024.
  NodeRun run(4.0, 100.0);
  Bus bus;
  PacedBus paced;
  run.advance(1.0, &bus, &paced);
  run.gap(12.0);
  run.advance(3.0, &bus, &paced);
  drain(*run.node, bus);
  const std::uint64_t dropped = run.node->tx.dropped_records;
  EXPECT_GE(dropped, 1200u - TxQueue::kRecordCapacity);
  EXPECT_LE(dropped, 1201u - TxQueue::kRecordCapacity + 1u);
  EXPECT_EQ(bus.assembler.incomplete, 0u) << "whole records, never part of one";
  EXPECT_EQ(bus.records.size() + dropped, run.made.size());
  // One run of missing sequences, the one the node names, and the record
  // after it (only that one) carries kCanRecordsDropped.
  std::uint64_t missing = 0, flagged = 0;
  for (std::size_t i = 1; i < bus.records.size(); ++i) {
    const std::uint32_t step = bus.records[i].sequence - bus.records[i - 1].sequence;
    ASSERT_GE(step, 1u) << "in order";
    const bool flag = (bus.records[i].status & fw::status_bits::kCanRecordsDropped) != 0;
    flagged += flag;
    if (step > 1) {
      missing += step - 1;
      EXPECT_TRUE(flag) << "the record after the gap says so";
      EXPECT_EQ(bus.records[i - 1].sequence + 1, run.node->drop_first_sequence);
      EXPECT_EQ(bus.records[i].sequence - 1, run.node->drop_last_sequence);
    }
  }
  EXPECT_EQ(missing, dropped);
  EXPECT_EQ(flagged, 1u);
  EXPECT_EQ(run.node->drop_runs, 1u);
  EXPECT_FALSE(run.node->drop_open);
  EXPECT_EQ(bus.statuses.back().records_dropped, dropped) << "counted in NODE_STATUS";
}

TEST(CanNode, StalledBusDropsWholeRecordsCountsAndFlagsThem) {
  NodeRun run(9.0, 200.0);
  Bus bus;
  run.advance(1.0, &bus);
  const std::size_t before = bus.records.size();
  run.advance(6.0, nullptr);  // the bus is gone: 1,200 records into a queue of 1,024
  EXPECT_GT(run.node->tx.dropped_records, 0u);
  EXPECT_TRUE(run.node->drop_open) << "no record has found room since";
  run.advance(1.0, &bus);
  EXPECT_EQ(bus.assembler.incomplete, 0u);
  EXPECT_EQ(bus.assembler.crc_errors, 0u);
  // Sequence gaps on the bus match the counted drops, and the record after
  // them is flagged.
  std::uint64_t missing = 0;
  for (std::size_t i = before; i < bus.records.size(); ++i) {
    const std::uint32_t step = bus.records[i].sequence - bus.records[i - 1].sequence;
    missing += step - 1;
    EXPECT_EQ(step > 1, (bus.records[i].status & fw::status_bits::kCanRecordsDropped) != 0) << i;
  }
  EXPECT_EQ(missing, run.node->tx.dropped_records);
  EXPECT_EQ(bus.statuses.back().records_dropped, run.node->tx.dropped_records);
  EXPECT_EQ(run.node->tx.dropped_frames, 0u) << "no answer was lost";
  EXPECT_FALSE(bus.statuses.back().flags & node_flags::kFramesDropped);
}
