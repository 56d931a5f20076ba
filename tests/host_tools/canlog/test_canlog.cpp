// rlg-canlog's decoder and command client on the traffic of a real firmware
// run (the firmware as a CAN node on the simulator): records come back bit
// for bit through a candump log; injected gaps, lost frames, CRC errors,
// queue drops and lost ADC blocks are reported with their exact counts;
// commands wait for their own ACK and fail clearly on refusal or timeout.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <chrono>
#include <deque>
#include <sstream>
#include <string>
#include <thread>

#include "bus.hpp"
#include "candump.hpp"
#include "commands.hpp"
#include "decoder.hpp"
#include "record_expect.hpp"
#include "fw_record.hpp"
#include "node_bus.hpp"
#include "records.hpp"

using namespace rlg;
namespace can = rlg::fw::can;
using canlog::CommandError;
using canlog::Decoder;
using test::NodeBus;
using test::StampedFrame;

namespace {

/// The frames as a candump -L log, read back through CandumpReader into a
/// Decoder: the whole log-file path of rlg-canlog.
struct Decoded {
  std::vector<fw::OutputRecord> records;
  std::vector<std::string> csv;
  canlog::Summary summary;
};
Decoded decode_via_log(const std::vector<StampedFrame>& frames, double fs) {
  std::string log;
  for (const auto& sf : frames) log += host::candump_line(sf.frame, sf.time_us, "can0") + "\n";
  std::istringstream in(log);
  host::CandumpReader reader(in, "test.log");
  Decoded d;
  Decoder dec([&](const fw::OutputRecord& r) {
    d.records.push_back(r);
    d.csv.push_back(host::record_line(host::from_firmware(r, fs)));
  });
  host::CandumpEntry e;
  while (reader.next(e)) dec.on_frame(e.frame, e.time_us, e.error_frame);
  dec.finish();
  d.summary = dec.summary();
  return d;
}

/// A run of `seconds` at `hz` records per second, its bus drained every block.
std::unique_ptr<NodeBus> healthy_run(double seconds, double hz, can::FrameFormat format) {
  auto nb = std::make_unique<NodeBus>(seconds, hz, format);
  EXPECT_EQ(nb->init_status(), fw::Status::Ok);
  nb->advance(seconds + 1.0);
  return nb;
}

}  // namespace

TEST(CanlogDecoder, ClassicLogOfAFirmwareRunDecodesToTheSameRecordsAndCsv) {
  auto nbp = healthy_run(3.0, 100.0, can::FrameFormat::Classic);
  NodeBus& nb = *nbp;
  ASSERT_GE(nb.records.size(), 290u);
  ASSERT_EQ(nb.bus.size(), nb.records.size() * 8) << "seven record frames and a node status per record";
  const Decoded d = decode_via_log(nb.bus, nb.fs());
  ASSERT_EQ(d.records.size(), nb.records.size());
  for (std::size_t i = 0; i < d.records.size(); ++i) {
    rlg::test::expect_same_record(d.records[i], nb.records[i]);
    ASSERT_EQ(d.csv[i], host::record_line(host::from_firmware(nb.records[i], nb.fs()))) << "record " << i;
  }
  const canlog::Summary& s = d.summary;
  EXPECT_EQ(s.records, nb.records.size());
  EXPECT_EQ(s.gaps, 0u);
  EXPECT_EQ(s.missing_records, 0u);
  EXPECT_EQ(s.crc_errors_records + s.crc_errors_other, 0u);
  EXPECT_EQ(s.incomplete, 0u);
  EXPECT_EQ(s.bad_length, 0u);
  EXPECT_EQ(s.node_status_frames, nb.records.size());
  EXPECT_EQ(s.records_dropped, 0u);
  EXPECT_EQ(s.unknown_version_records + s.version1_records, 0u);
  EXPECT_EQ(s.other_frames, 0u);
  EXPECT_EQ(*s.first_sequence, 0u);
  EXPECT_EQ(*s.last_sequence, nb.records.size() - 1);
}

TEST(CanlogDecoder, FdLogOfAFirmwareRunDecodesToTheSameRecords) {
  auto nbp = healthy_run(2.0, 100.0, can::FrameFormat::Fd);
  NodeBus& nb = *nbp;
  ASSERT_EQ(nb.bus.size(), nb.records.size() * 2);
  const Decoded d = decode_via_log(nb.bus, nb.fs());
  ASSERT_EQ(d.records.size(), nb.records.size());
  for (std::size_t i = 0; i < d.records.size(); ++i) rlg::test::expect_same_record(d.records[i], nb.records[i]);
  EXPECT_EQ(d.summary.gaps, 0u);
  EXPECT_TRUE(d.summary.last_status->flags & can::node_flags::kFdFrames);
}

TEST(CanlogDecoder, InjectedGapsLostFramesAndCrcErrorsAreCountedExactly) {
  auto nbp = healthy_run(3.0, 100.0, can::FrameFormat::Classic);
  NodeBus& nb = *nbp;
  const auto rec_of = test::record_of_frames(nb.bus);
  std::vector<StampedFrame> damaged;
  int crc_records = 0, crc_status = 0;
  for (std::size_t i = 0; i < nb.bus.size(); ++i) {
    const std::size_t rec = rec_of[i];
    StampedFrame sf = nb.bus[i];
    // Whole records lost on the bus: 20, 21, 22 and 100 (their status frames too).
    if ((rec >= 20 && rec <= 22) || rec == 100) continue;
    // One frame lost: the Z frame of 150 and the G frame of 151.
    if ((rec == 150 && sf.frame.id == can::kIdZ) || (rec == 151 && sf.frame.id == can::kIdG)) continue;
    // A bit flipped in a data byte: the X frame of 200, 201 and 230, the info frame of 260.
    if ((sf.frame.id == can::kIdX && (rec == 200 || rec == 201 || rec == 230)) ||
        (sf.frame.id == can::kIdRecordInfo && rec == 260)) {
      sf.frame.data[2] ^= 0x10;
      ++crc_records;
    }
    // Two node status frames hit.
    if (sf.frame.id == can::kIdNodeStatus && (rec == 40 || rec == 41)) {
      sf.frame.data[0] ^= 0x01;
      ++crc_status;
    }
    damaged.push_back(sf);
  }
  const Decoded d = decode_via_log(damaged, nb.fs());
  const canlog::Summary& s = d.summary;
  EXPECT_EQ(s.crc_errors_records, 4u);
  EXPECT_EQ(s.crc_errors_other, 2u);
  EXPECT_EQ(s.incomplete, 2u + 4u) << "two records lost a frame, four a corrupt one";
  // Gaps: 20..22, 100, 150..151, 200..201, 230, 260.
  ASSERT_EQ(s.gaps, 6u);
  EXPECT_EQ(s.missing_records, 3u + 1u + 2u + 2u + 1u + 1u);
  const std::pair<std::uint32_t, std::uint32_t> want[] = {{20, 22}, {100, 100}, {150, 151}, {200, 201}, {230, 230}, {260, 260}};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(s.gap_list[i].first, want[i].first);
    EXPECT_EQ(s.gap_list[i].last, want[i].second);
    EXPECT_FALSE(s.gap_list[i].node_dropped) << "lost on the way, not by the gyro's queue";
  }
  EXPECT_EQ(s.missing_node_dropped, 0u);
  EXPECT_EQ(s.version1_records, 0u) << "a version 2 record that lost a frame is incomplete, not version 1";
  EXPECT_EQ(s.records, nb.records.size() - s.missing_records);
  EXPECT_EQ(s.node_status_frames, nb.records.size() - 4 - 2);
  // The records that did arrive are exact.
  std::size_t k = 0;
  for (const auto& r : d.records) {
    while (nb.records[k].sequence != r.sequence) ++k;
    rlg::test::expect_same_record(r, nb.records[k]);
  }
}

TEST(CanlogDecoder, QueueDropsAndLostAdcBlocksAreReportedFromTheNodeStatus) {
  NodeBus nb(6.0, 1000.0, can::FrameFormat::Classic);
  nb.advance(1.0);
  // The bus stalls for 1.5 s at 1000 records/s: the gyro's queue (1,024
  // records) fills and drops the rest whole, and flags the next one sent.
  nb.advance(1.5, /*drain=*/false);
  ASSERT_GE(nb.node().tx.dropped_records, 1500u - 1024u - 1u);
  can::node_add_lost_blocks(nb.node(), 3);
  nb.advance(1.0);
  can::node_add_lost_blocks(nb.node(), 2);
  nb.advance(3.0);
  // All the queue dropped (a record made as the bus comes back, before the
  // queue drains, may be dropped too).
  const std::uint64_t dropped = nb.node().tx.dropped_records;
  ASSERT_LE(dropped, 1500u - 1024u + 2u);
  const Decoded d = decode_via_log(nb.bus, nb.fs());
  const canlog::Summary& s = d.summary;
  EXPECT_EQ(s.records_dropped, dropped) << "RecordsDropped grew by what the queue dropped";
  EXPECT_EQ(s.adc_lost_blocks, 5u);
  ASSERT_EQ(s.gaps, 1u);
  EXPECT_EQ(s.missing_records, dropped) << "the gap is exactly the dropped records";
  EXPECT_EQ(s.missing_node_dropped, dropped) << "and the gyro said so on the record after it";
  EXPECT_TRUE(s.gap_list[0].node_dropped);
  EXPECT_EQ(s.gap_list[0].first, nb.node().drop_first_sequence);
  EXPECT_EQ(s.gap_list[0].last, nb.node().drop_last_sequence);
  EXPECT_NE(canlog::summary_text(s).find(fmt::format("sequence gaps: 1 ({0} records missing, {0} of them dropped by the "
                                                     "gyro's queue and flagged): {1}..{2} (gyro queue)",
                                                     dropped, s.gap_list[0].first, s.gap_list[0].last)),
            std::string::npos)
      << canlog::summary_text(s);
  EXPECT_EQ(s.crc_errors_records + s.crc_errors_other + s.incomplete, 0u);
  EXPECT_EQ(s.records + s.missing_records, nb.records.size());
}

TEST(CanlogDecoder, RecordsOfAnotherProtocolVersionAreRefusedCountedAndNamed) {
  auto nbp = healthy_run(1.0, 100.0, can::FrameFormat::Classic);
  NodeBus& nb = *nbp;
  // Records 50 on say version 3; a version 1 gyro sent no RLG_RECORD_SEQUENCE.
  const Decoded d3 = decode_via_log(test::with_protocol_version(nb.bus, 50, 3), nb.fs());
  EXPECT_EQ(d3.summary.records, 50u) << "the version 2 records are decoded";
  EXPECT_EQ(d3.summary.unknown_version_records, nb.records.size() - 50);
  EXPECT_EQ(d3.summary.unknown_version, 3);
  EXPECT_EQ(d3.summary.incomplete, 0u);
  EXPECT_EQ(canlog::version_refusal_text(d3.summary),
            fmt::format("{} records of protocol version 3 refused: this rlg-canlog reads protocol version 2 only "
                        "(firmware/can-protocol.md); they are not in the records",
                        nb.records.size() - 50));
  const Decoded d1 = decode_via_log(test::without_sequence_frames(nb.bus), nb.fs());
  EXPECT_EQ(d1.summary.records, 0u);
  EXPECT_EQ(d1.summary.version1_records, nb.records.size());
  EXPECT_NE(canlog::version_refusal_text(d1.summary).find("records of protocol version 1"), std::string::npos);
  // Version 1's FD record: 48 bytes.
  Decoder dec({});
  can::Frame fd{};
  fd.id = can::kIdRecordFd;
  fd.flags = can::kFlagFd | can::kFlagBrs;
  fd.len = 48;
  can::seal(fd, 0);
  dec.on_frame(fd, 1);
  dec.finish();
  EXPECT_EQ(dec.summary().version1_records, 1u);
  EXPECT_EQ(dec.summary().records, 0u);
}

TEST(CanlogDecoder, ForeignAndErrorFramesAreCountedNotDecoded) {
  Decoder dec({});
  can::Frame f;
  f.id = 0x321;
  f.len = 8;
  dec.on_frame(f, 1);
  f.id = 0x110;
  f.flags = can::kFlagEff;  // an extended frame on a record id is not ours
  dec.on_frame(f, 2);
  can::Frame err;
  err.id = 0x20000004;
  err.flags = can::kFlagEff;
  err.len = 8;
  dec.on_frame(err, 3, true);
  can::Command c;
  c.opcode = can::Opcode::QueryStatus;
  dec.on_frame(can::make_command(c), 4);
  can::Frame short_status = can::pack_node_status({}, 0);
  short_status.len = 7;
  dec.on_frame(short_status, 5);
  dec.finish();
  const canlog::Summary& s = dec.summary();
  EXPECT_EQ(s.frames, 5u);
  EXPECT_EQ(s.other_frames, 2u);
  EXPECT_EQ(s.error_frames, 1u);
  EXPECT_EQ(s.commands_seen, 1u);
  EXPECT_EQ(s.bad_length, 1u);
  EXPECT_EQ(s.records, 0u);
}

TEST(CanlogDecoder, ARecordCutOffAtTheEndCountsAsIncomplete) {
  auto nbp = healthy_run(1.0, 100.0, can::FrameFormat::Classic);
  NodeBus& nb = *nbp;
  std::vector<StampedFrame> cut(nb.bus.begin(), nb.bus.end() - 4);  // status + 3 record frames of the last record
  const Decoded d = decode_via_log(cut, nb.fs());
  EXPECT_EQ(d.summary.records, nb.records.size() - 1);
  EXPECT_EQ(d.summary.incomplete, 1u);
}

namespace {

/// The frames of a healthy run regrouped per record (its frames and its status frame).
std::vector<std::vector<StampedFrame>> per_record(const NodeBus& nb) {
  const auto rec_of = test::record_of_frames(nb.bus);
  std::vector<std::vector<StampedFrame>> out;
  for (std::size_t i = 0; i < nb.bus.size(); ++i) {
    if (rec_of[i] >= out.size()) out.resize(rec_of[i] + 1);
    out[rec_of[i]].push_back(nb.bus[i]);
  }
  return out;
}

std::vector<StampedFrame> flat(const std::vector<std::vector<StampedFrame>>& recs, const std::vector<std::size_t>& order) {
  std::vector<StampedFrame> out;
  for (std::size_t k : order) out.insert(out.end(), recs[k].begin(), recs[k].end());
  return out;
}

std::vector<std::uint32_t> sequences(const Decoded& d) {
  std::vector<std::uint32_t> s;
  for (const auto& r : d.records) s.push_back(r.sequence);
  return s;
}

}  // namespace

// Two swapped records are out of order, not two missing ones (the bug was
// "2 records missing" and a CSV going backwards), and come out in place.
TEST(CanlogDecoder, SwappedRecordsAreOutOfOrderNotMissing) {
  auto nbp = healthy_run(2.0, 100.0, can::FrameFormat::Classic);
  const auto recs = per_record(*nbp);
  const std::size_t n = recs.size() - 1;  // the last one may be incomplete at the run's end
  std::vector<std::size_t> order;
  for (std::size_t k = 0; k < n; ++k) order.push_back(k);
  std::swap(order[50], order[51]);
  std::swap(order[120], order[123]);  // three apart, within the window
  const Decoded d = decode_via_log(flat(recs, order), nbp->fs());
  EXPECT_EQ(d.summary.gaps, 0u);
  EXPECT_EQ(d.summary.missing_records, 0u);
  EXPECT_EQ(d.summary.restarts, 0u);
  EXPECT_EQ(d.summary.out_of_order, 4u) << "50 after 51; 121, 122 and 120 after 123";
  ASSERT_GE(d.summary.out_of_order_list.size(), 1u);
  EXPECT_EQ(d.summary.out_of_order_list[0].sequence, nbp->records[50].sequence);
  EXPECT_EQ(d.summary.out_of_order_list[0].after, nbp->records[51].sequence);
  std::vector<std::uint32_t> want;
  for (std::size_t k = 0; k < n; ++k) want.push_back(nbp->records[k].sequence);
  EXPECT_EQ(sequences(d), want) << "handed on in sequence order";
  EXPECT_NE(canlog::summary_text(d.summary).find("out of order: 4 records arrived after a later one"), std::string::npos);
}

// Later than the reorder window: its place is written already, so it is
// left out and counted, and the gap it left stays a gap.
TEST(CanlogDecoder, ARecordLaterThanTheWindowIsLeftOutAndItsGapStays) {
  auto nbp = healthy_run(2.0, 100.0, can::FrameFormat::Classic);
  const auto recs = per_record(*nbp);
  std::vector<std::size_t> order;
  for (std::size_t k = 0; k < 100; ++k) {
    if (k != 40) order.push_back(k);
    if (k == 40 + canlog::kReorderWindow + 2) order.push_back(40);
  }
  const Decoded d = decode_via_log(flat(recs, order), nbp->fs());
  EXPECT_EQ(d.summary.late_dropped, 1u);
  EXPECT_EQ(d.summary.gaps, 1u);
  EXPECT_EQ(d.summary.missing_records, 1u);
  EXPECT_EQ(d.records.size(), 99u);
  EXPECT_EQ(d.summary.records, 99u) << "a record left out is not counted as received";
}

// A node reset (sequence back to 0, far behind) is a restart, not reordering.
TEST(CanlogDecoder, ASequenceFarBackIsARestart) {
  auto nbp = healthy_run(2.0, 100.0, can::FrameFormat::Classic);
  const auto recs = per_record(*nbp);
  std::vector<std::size_t> order;
  for (std::size_t k = 0; k < 100; ++k) order.push_back(k);
  for (std::size_t k = 0; k < 30; ++k) order.push_back(k);  // as after a RESET
  const Decoded d = decode_via_log(flat(recs, order), nbp->fs());
  EXPECT_EQ(d.summary.restarts, 1u);
  EXPECT_EQ(d.summary.out_of_order, 0u);
  EXPECT_EQ(d.summary.gaps, 0u);
  ASSERT_EQ(d.records.size(), 130u);
  EXPECT_EQ(d.records[99].sequence, nbp->records[99].sequence);
  EXPECT_EQ(d.records[100].sequence, nbp->records[0].sequence);
}

// ---- the command client against fake ports ----

namespace {

/// The firmware node itself behind the port seam: commands go to
/// node_on_frame, the node's queue comes back as received frames, and the
/// stream advances a block whenever the queue is empty.
class NodePort final : public canlog::Bus {
 public:
  explicit NodePort(NodeBus& nb) : nb_(nb) {}
  void send(const can::Frame& f) override {
    ++sent;
    if (!deaf) can::node_on_frame(nb_.node(), f);
  }
  canlog::RxStatus receive(canlog::Received& out, std::chrono::milliseconds) override {
    for (int i = 0; i < 8; ++i) {
      can::Frame f;
      if (can::tx_peek(nb_.node().tx, f)) {
        can::tx_pop(nb_.node().tx);
        out = canlog::Received{f, nb_.now_us(), false, "can0"};
        return canlog::RxStatus::Frame;
      }
      if (!nb_.step()) return canlog::RxStatus::End;
    }
    return canlog::RxStatus::Timeout;
  }
  std::string name() const override { return "fake0"; }
  bool deaf = false;  ///< commands vanish (the gyro does not hear them)
  int sent = 0;

 private:
  NodeBus& nb_;
};

/// Answers each command with a scripted list of frames.
class ScriptPort final : public canlog::Bus {
 public:
  std::function<std::vector<can::Frame>(const can::Frame&)> answer;
  void send(const can::Frame& f) override {
    for (const auto& a : answer(f)) queue_.push_back(a);
  }
  canlog::RxStatus receive(canlog::Received& out, std::chrono::milliseconds timeout) override {
    if (queue_.empty()) {
      std::this_thread::sleep_for(std::min(timeout, std::chrono::milliseconds(5)));
      return canlog::RxStatus::Timeout;
    }
    out = canlog::Received{queue_.front(), 0, false, "script0"};
    queue_.pop_front();
    return canlog::RxStatus::Frame;
  }
  std::string name() const override { return "script0"; }

 private:
  std::deque<can::Frame> queue_;
};

std::string what_of(const std::function<void()>& fn, CommandError::Kind* kind = nullptr) {
  try {
    fn();
  } catch (const CommandError& e) {
    if (kind) *kind = e.kind();
    return e.what();
  }
  return "";
}

}  // namespace

TEST(CanlogCommands, SetCalibrationPutsAAndBInForceAndQueryReadsThemBack) {
  NodeBus nb(8.0, 10.0, can::FrameFormat::Classic);
  nb.advance(1.0);
  NodePort port(nb);
  Decoder dec({});
  std::uint64_t received = 0;
  canlog::CommandClient client(port, std::chrono::milliseconds(2000), 250, [&](const canlog::Received& rx) {
    ++received;
    dec.on_frame(rx.frame, rx.time_us, rx.error_frame);
  });
  const std::int64_t a = 150'000'000, b = -90'000'000;
  client.set_calibration(a, b);
  EXPECT_EQ(port.sent, 3);
  EXPECT_EQ(nb.pipeline().compensation.a_q40, a);
  EXPECT_EQ(nb.pipeline().compensation.b_q40, b);
  EXPECT_TRUE(nb.pipeline().compensation.enabled);
  const canlog::QueryResult q = client.query_status();
  EXPECT_EQ(q.a_q40, a);
  EXPECT_EQ(q.b_q40, b);
  EXPECT_TRUE(q.status.flags & can::node_flags::kCompensationOn);
  EXPECT_EQ(q.status.last_refusal, 0);
  EXPECT_EQ(client.next_counter(), 254) << "counters 250..253, wrapping mod 256 from there";
  // Every frame seen while waiting went to the logger, ACKs included.
  EXPECT_EQ(dec.summary().frames, received);
  EXPECT_EQ(dec.summary().acks, 4u);
  EXPECT_EQ(dec.summary().refused, 0u);
  EXPECT_EQ(*dec.summary().param_a_q40, a);

  client.compensation_off();
  EXPECT_FALSE(nb.pipeline().compensation.enabled);
  client.start_calibration(20, 4);
  EXPECT_TRUE(nb.pipeline().cfg.estimator.enabled);
  EXPECT_EQ(nb.pipeline().cfg.estimator.sub_records, 20u);
  EXPECT_EQ(nb.pipeline().cfg.estimator.sub_windows, 4u);
  client.stop_calibration();
  EXPECT_FALSE(nb.pipeline().cfg.estimator.enabled);
  client.reset();
  EXPECT_EQ(nb.node().resets, 1u);
}

TEST(CanlogCommands, RefusalsAreErrorsThatSayWhyAndChangeNothing) {
  NodeBus nb(6.0, 10.0, can::FrameFormat::Classic);
  nb.advance(0.5);
  NodePort port(nb);
  canlog::CommandClient client(port, std::chrono::milliseconds(2000), 7);
  // Out of range: 3e-3 * 2^40 is beyond the firmware's 2e-3.
  CommandError::Kind kind{};
  std::string msg = what_of([&] { client.set_calibration(3'298'534'883LL, 0); }, &kind);
  EXPECT_EQ(kind, CommandError::Kind::Refused);
  EXPECT_EQ(msg, "the gyro refused SET_A (counter 7): a command value is out of range (field a); the a and b in force "
                 "are unchanged (they change only on an accepted APPLY_AB)");
  EXPECT_FALSE(nb.pipeline().compensation.enabled);
  EXPECT_EQ(port.sent, 1) << "nothing after the refused SET_A";
  // Busy: apply while on-device calibration runs.
  client.start_calibration(0, 0);
  msg = what_of([&] { client.set_calibration(1000, 2000); }, &kind);
  EXPECT_EQ(kind, CommandError::Kind::Refused);
  EXPECT_NE(msg.find("refused APPLY_AB (counter 11): on-device calibration is running (stop it first) (send "
                     "--stop-calibration first)"),
            std::string::npos)
      << msg;
  EXPECT_TRUE(nb.pipeline().cfg.estimator.enabled);
  EXPECT_NE(nb.pipeline().compensation.a_q40, 1000) << "the refused pair is not in force";
}

TEST(CanlogCommands, NoAckIsATimeoutThatSaysWhatWasSeen) {
  NodeBus nb(6.0, 100.0, can::FrameFormat::Classic);
  NodePort port(nb);
  port.deaf = true;
  canlog::CommandClient client(port, std::chrono::milliseconds(150), 3);
  CommandError::Kind kind{};
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = what_of([&] { client.reset(); }, &kind);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(kind, CommandError::Kind::Timeout);
  EXPECT_NE(msg.find("no ACK for RESET (counter 3) within 150 ms; the gyro sent"), std::string::npos) << msg;
  EXPECT_NE(msg.find("other frames meanwhile but no answer"), std::string::npos) << msg;
  EXPECT_GE(waited, 0.149);
  EXPECT_LT(waited, 2.0);

  ScriptPort silent;
  silent.answer = [](const can::Frame&) { return std::vector<can::Frame>{}; };
  canlog::CommandClient c2(silent, std::chrono::milliseconds(60), 0);
  const std::string m2 = what_of([&] { c2.stop_calibration(); }, &kind);
  EXPECT_EQ(kind, CommandError::Kind::Timeout);
  EXPECT_NE(m2.find("no frame at all was received meanwhile: is the gyro connected to script0"), std::string::npos) << m2;
}

TEST(CanlogCommands, OnlyTheAckWithOurOpcodeAndCounterAnswers) {
  ScriptPort port;
  int sent = 0;
  port.answer = [&](const can::Frame& cmd) {
    ++sent;
    const std::uint8_t op = cmd.data[0], counter = cmd.data[6];
    can::Frame bad_crc = can::make_ack(op, can::Refusal::None, 0, counter);
    bad_crc.data[7] ^= 0xFF;
    return std::vector<can::Frame>{
        can::make_ack(op, can::Refusal::BadCrc, 0, static_cast<std::uint8_t>(counter + 1)),  // another host's counter
        can::make_ack(static_cast<std::uint8_t>(op + 1), can::Refusal::Busy, 0, counter),    // another command
        bad_crc,                                                                             // not an ACK at all
        can::make_ack(op, can::Refusal::None, 0, counter)};
  };
  canlog::CommandClient client(port, std::chrono::milliseconds(500), 42);
  const can::Ack ack = [&] {
    can::Command c;
    c.opcode = can::Opcode::StopCalibration;
    return client.send(c);
  }();
  EXPECT_EQ(ack.counter, 42);
  EXPECT_EQ(ack.result, can::Refusal::None);
  EXPECT_EQ(client.unmatched_acks(), 2u);
  EXPECT_EQ(sent, 1) << "sent once, never repeated";

  // Only wrong ACKs: a timeout, not a false success.
  port.answer = [](const can::Frame& cmd) {
    return std::vector<can::Frame>{can::make_ack(cmd.data[0], can::Refusal::None, 0, static_cast<std::uint8_t>(cmd.data[6] ^ 1))};
  };
  CommandError::Kind kind{};
  const std::string msg = what_of([&] { client.reset(); }, &kind);
  EXPECT_EQ(kind, CommandError::Kind::Timeout) << msg;
}

TEST(CanlogCommands, QueryWithoutItsParameterFramesIsAnError) {
  ScriptPort port;
  port.answer = [](const can::Frame& cmd) {
    return std::vector<can::Frame>{can::pack_node_status({}, 1), can::make_ack(cmd.data[0], can::Refusal::None, 0, cmd.data[6])};
  };
  canlog::CommandClient client(port, std::chrono::milliseconds(500), 0);
  const std::string msg = what_of([&] { client.query_status(); });
  EXPECT_EQ(msg, "the gyro acknowledged QUERY_STATUS but its PARAM_A did not arrive before the ACK");
}

TEST(CanlogPort, LogBusCannotSendAndEnds) {
  const auto path = std::filesystem::temp_directory_path() / "rlg_canlog_port_test.log";
  {
    std::ofstream(path) << "(1.000000) can0 110#00\n";
  }
  canlog::LogBus port(path);
  canlog::Received rx;
  EXPECT_EQ(port.receive(rx, std::chrono::milliseconds(0)), canlog::RxStatus::Frame);
  EXPECT_EQ(rx.iface, "can0");
  EXPECT_EQ(port.receive(rx, std::chrono::milliseconds(0)), canlog::RxStatus::End);
  EXPECT_THROW(port.send(can::Frame{}), canlog::PortError);
  std::filesystem::remove(path);
}

TEST(CanlogPort, SocketCanFailsWithAClearReason) {
  // On a kernel without SocketCAN this is EAFNOSUPPORT; with CAN, there is no such interface.
  try {
    canlog::open_live_bus("rlgnone0");
    FAIL() << "opened a CAN interface that does not exist";
  } catch (const canlog::PortError& e) {
    const std::string m = e.what();
    const bool no_af = m.find("EAFNOSUPPORT") != std::string::npos && m.find("this kernel has no SocketCAN") != std::string::npos;
    const bool no_dev = m.find("there is no network interface \"rlgnone0\"") != std::string::npos;
    EXPECT_TRUE(no_af || no_dev) << m;
  }
  EXPECT_THROW(canlog::open_live_bus("a_name_far_too_long_for_linux"), canlog::PortError);
}
