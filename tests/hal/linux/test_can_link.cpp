// The SocketCAN link's state machine on a scripted port and a fake clock:
// ENOBUFS keeps frames queued and in order, ENETDOWN / bus-off / a vanished
// interface are outages the link rides out and recovers from, refused
// frames are dropped and counted, and every frame the node made is
// accounted for (sent + dropped + still queued = made). Also the
// conversion to and from the kernel's frame structs.
#include <gtest/gtest.h>

#include <linux/can.h>
#include <linux/can/error.h>

#include <cstring>
#include <memory>

#include "rlg/hal/linux/can_link.hpp"
#include "fakes.hpp"
#include "rlg/fw/can_node.hpp"

namespace {

using namespace rlg::hal::lnx;
using namespace std::chrono_literals;
namespace can = rlg::fw::can;
using rlg::test::FakeCanPort;
using rlg::test::FakeClock;

can::Frame frame(std::uint32_t id, std::uint8_t tag) {
  can::Frame f;
  f.id = id;
  f.len = 8;
  f.data[0] = tag;
  return f;
}

/// A classic record goes out as 8 frames: 0x110..0x116, then its NODE_STATUS.
constexpr std::uint32_t kFramesPerRecord = 8;

/// Frame `i` of what was sent is frame i % 8 of the record with sequence i / 8.
void expect_frame(const can::Frame& f, std::size_t i) {
  const std::size_t k = i % kFramesPerRecord;
  EXPECT_EQ(f.id, k < 7 ? 0x110U + k : can::kIdNodeStatus) << i;
  if (k < 7) {
    EXPECT_EQ(f.data[6], i / kFramesPerRecord) << "counter byte: the record's sequence, frame " << i;
  }
}

struct Rig {
  FakeClock clock;
  FakeCanPort port;
  CanLink link;
  std::unique_ptr<can::TxQueue> q = std::make_unique<can::TxQueue>();
  std::vector<can::Frame> received;
  CanLink::FrameHandler handler = [this](const can::Frame& f) { received.push_back(f); };
  std::uint64_t made = 0;  ///< frames

  Rig() : link(port, CanLinkConfig{}, clock) {
    std::string e;
    EXPECT_TRUE(link.open(e)) << e;
    can::tx_clear(*q, can::FrameFormat::Classic);
  }
  /// Queue the record with sequence `seq` (as the node does).
  void record(std::uint32_t seq) {
    rlg::fw::OutputRecord r{};
    r.sequence = seq;
    can::tx_push_record(*q, r, can::NodeStatus{}, 0);
    made += kFramesPerRecord;
  }
  std::uint64_t waiting() const { return can::tx_frames_waiting(*q); }
  std::uint64_t accounted() const {
    return port.sent.size() + q->dropped_frames + q->dropped_records * kFramesPerRecord + waiting();
  }
};

TEST(CanLink, SendsEverythingInOrder) {
  Rig r;
  for (std::uint32_t i = 0; i < 5; ++i) r.record(i);
  r.link.pump(*r.q, r.handler);
  ASSERT_EQ(r.port.sent.size(), 40U);
  for (std::size_t i = 0; i < 40; ++i) expect_frame(r.port.sent[i], i);
  EXPECT_EQ(r.waiting(), 0U);
  EXPECT_EQ(r.link.counters().frames_sent, 40U);
  EXPECT_FALSE(r.link.had_outage());
}

TEST(CanLink, EnobufsKeepsTheFrameQueuedAndRetriesNextPump) {
  Rig r;
  for (std::uint32_t i = 0; i < 3; ++i) r.record(i);
  // The device queue takes 10 frames per pump (txqueuelen 10, a slow bus).
  int budget = 10;
  r.port.send_result = [&](const can::Frame&) { return budget-- > 0 ? 0 : ENOBUFS; };
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.port.sent.size(), 10U);
  EXPECT_EQ(r.waiting(), 14U) << "the refused frame stays queued";
  EXPECT_EQ(r.link.counters().enobufs, 1U);
  EXPECT_EQ(r.link.state(), LinkState::Up) << "ENOBUFS is flow control, not an outage";
  budget = 10;
  r.link.pump(*r.q, r.handler);
  budget = 10;
  r.link.pump(*r.q, r.handler);
  ASSERT_EQ(r.port.sent.size(), 24U);
  for (std::size_t i = 0; i < 24; ++i) expect_frame(r.port.sent[i], i);
  EXPECT_EQ(r.q->dropped_frames, 0U);
}

TEST(CanLink, InterfaceDownQueuesThenDropsWholeRecordsThenRecovers) {
  Rig r;
  bool down = false;
  r.port.send_result = [&](const can::Frame&) { return down ? ENETDOWN : 0; };
  r.record(0);
  r.link.pump(*r.q, r.handler);
  ASSERT_EQ(r.port.sent.size(), 8U);
  // ip link set can0 down, for 12 s, with a record every 10 ms and a pump
  // every 256 us (one ADC block): 1,200 records.
  down = true;
  int sends_while_down = 0;
  std::uint32_t seq = 1;
  for (int block = 0; block < 46'875; ++block) {
    if (block % 39 == 0) r.record(seq++);
    const int before = r.port.sends;
    r.link.pump(*r.q, r.handler);
    sends_while_down += r.port.sends - before;
    r.clock.advance(256us);
  }
  EXPECT_EQ(r.link.state(), LinkState::Down);
  EXPECT_TRUE(r.link.had_outage());
  EXPECT_EQ(r.link.counters().netdown, 1U);
  // Probed at the back-off: after 10, 20, 40, 80, 160 ms, then every 200 ms:
  // 5 + 58 tries in 12 s, not one per block (46,875).
  EXPECT_LE(sends_while_down, 65);
  EXPECT_GE(sends_while_down, 63);
  // The queue holds 1,024 records; the rest were dropped whole.
  EXPECT_EQ(r.q->record_count, can::TxQueue::kRecordCapacity);
  EXPECT_EQ(r.q->dropped_records, seq - 1 - can::TxQueue::kRecordCapacity);
  EXPECT_EQ(r.q->dropped_frames, 0U);
  EXPECT_EQ(r.accounted(), r.made);
  // Back up: the next probe sends, the queue drains, records go on.
  down = false;
  for (int block = 0; block < 4000 && r.waiting() > 0; ++block) {
    r.link.pump(*r.q, r.handler);
    r.clock.advance(256us);
  }
  EXPECT_EQ(r.waiting(), 0U);
  EXPECT_EQ(r.link.state(), LinkState::Up);
  EXPECT_EQ(r.link.counters().recoveries, 1U);
  EXPECT_EQ(r.accounted(), r.made);
  // What was sent after the outage starts with the oldest queued record, whole.
  ASSERT_GT(r.port.sent.size(), 16U);
  for (std::size_t i = 8; i < 16; ++i) expect_frame(r.port.sent[i], i);
}

TEST(CanLink, VanishedInterfaceIsReopenedByName) {
  Rig r;
  int state = 0;  // 0 present, 1 gone
  r.port.send_result = [&](const can::Frame&) { return state == 1 ? ENODEV : 0; };
  r.port.open_result = [&](const std::string&) { return state == 1 ? ENODEV : 0; };
  r.record(0);
  state = 1;
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.link.state(), LinkState::Closed);
  EXPECT_FALSE(r.port.is_open()) << "the socket of a gone interface is closed";
  EXPECT_EQ(r.waiting(), 8U) << "the frame that failed is still queued";
  const int opens = r.port.opens;
  for (int i = 0; i < 100; ++i) {
    r.link.pump(*r.q, r.handler);
    r.clock.advance(1ms);
  }
  // 100 ms closed: re-opens at 10, 30, 70 ms (back-off 10, 20, 40, 80): 3 tries, not 100.
  EXPECT_EQ(r.port.opens - opens, 3);
  state = 0;
  for (int i = 0; i < 2000 && r.link.state() != LinkState::Up; ++i) {
    r.link.pump(*r.q, r.handler);
    r.clock.advance(1ms);
  }
  EXPECT_EQ(r.link.state(), LinkState::Up);
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.waiting(), 0U);
  EXPECT_EQ(r.port.sent.size(), 8U);
  EXPECT_EQ(r.link.counters().gone, 1U);
  EXPECT_GE(r.link.counters().reopen_failures, 2U);
}

TEST(CanLink, BusOffFromAnErrorFrameUntilTheControllerRestarts) {
  Rig r;
  CanRx busoff;
  busoff.error_frame = true;
  busoff.error_class = can_err::kBusOff;
  r.port.rx.push_back(busoff);
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.link.state(), LinkState::BusOff);
  EXPECT_TRUE(r.link.had_outage());
  EXPECT_TRUE(r.received.empty()) << "error frames are not commands";
  // In bus-off the kernel queues a few frames, then ENOBUFS.
  int budget = 10;
  r.port.send_result = [&](const can::Frame&) { return budget-- > 0 ? 0 : ENOBUFS; };
  r.record(1);
  r.record(2);
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.waiting(), 6U);
  CanRx restarted;
  restarted.error_frame = true;
  restarted.error_class = can_err::kRestarted;
  r.port.rx.push_back(restarted);
  budget = 100;
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.link.state(), LinkState::Up);
  EXPECT_EQ(r.waiting(), 0U);
  EXPECT_EQ(r.link.counters().busoff, 1U);
  EXPECT_EQ(r.link.counters().recoveries, 1U);
  EXPECT_EQ(r.link.counters().rx_error_frames, 2U);
}

TEST(CanLink, RefusedFrameIsDroppedAndCountedNotRetriedForever) {
  Rig r;
  r.port.send_result = [&](const can::Frame& f) { return f.id == can::kIdZ ? EINVAL : 0; };
  r.record(0);
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.port.sent.size(), 7U);
  EXPECT_EQ(r.waiting(), 0U);
  EXPECT_EQ(r.q->dropped_frames, 1U) << "reported in the node status (frames_dropped)";
  EXPECT_EQ(r.link.counters().frames_refused, 1U);
  EXPECT_EQ(r.accounted(), r.made);
  EXPECT_NE(r.link.last_error().find("frame 0x113 refused: Invalid argument"), std::string::npos) << r.link.last_error();
}

TEST(CanLink, ReceivedFramesGoToTheHandlerAndEndAnOutage) {
  Rig r;
  r.port.rx_errors.push_back(-ENETDOWN);  // the socket reports the interface going down once
  r.link.pump(*r.q, r.handler);
  EXPECT_EQ(r.link.state(), LinkState::Down);
  CanRx cmd;
  cmd.frame = frame(0x140, 0x07);
  r.port.rx.push_back(cmd);
  r.link.pump(*r.q, r.handler);
  ASSERT_EQ(r.received.size(), 1U);
  EXPECT_EQ(r.received[0].id, 0x140U);
  EXPECT_EQ(r.link.state(), LinkState::Up) << "traffic from the bus: it is back";
}

TEST(CanLink, FlushGivesUpAtTheDeadline) {
  Rig r;
  r.record(0);
  r.port.send_result = [](const can::Frame&) { return ENOBUFS; };
  const auto t0 = r.clock.now();
  EXPECT_FALSE(r.link.flush(*r.q, t0 + 500ms));
  EXPECT_EQ(r.clock.now() - t0, 500ms);
  EXPECT_EQ(r.waiting(), 8U);
  r.port.send_result = nullptr;
  EXPECT_TRUE(r.link.flush(*r.q, r.clock.now() + 500ms));
  EXPECT_EQ(r.port.sent.size(), 8U);
}

TEST(CanLink, NodeCommandIsAnsweredThroughTheLink) {
  // The daemon's wiring: received frames to node_on_frame, its ACK out.
  FakeClock clock;
  FakeCanPort port;
  CanLink link(port, CanLinkConfig{}, clock);
  std::string e;
  ASSERT_TRUE(link.open(e));
  auto pipeline = std::make_unique<rlg::fw::PipelineState>();
  auto node = std::make_unique<can::NodeState>();
  ASSERT_EQ(rlg::fw::pipeline_init(*pipeline, rlg::fw::PipelineConfig{}, rlg::fw::RecordSink{}), rlg::fw::Status::Ok);
  ASSERT_EQ(can::node_init(*node, *pipeline, can::FrameFormat::Classic), rlg::fw::Status::Ok);
  can::Command c;
  c.opcode = can::Opcode::QueryStatus;
  c.counter = 42;
  CanRx rx;
  rx.frame = can::make_command(c);
  port.rx.push_back(rx);
  // Receive first, then send: the answer goes out in the same pump.
  link.pump(node->tx, [&](const can::Frame& f) { can::node_on_frame(*node, f); });
  ASSERT_EQ(port.sent.size(), 4U);  // NODE_STATUS, PARAM_A, PARAM_B, ACK
  can::Ack ack;
  ASSERT_TRUE(can::unpack_ack(port.sent.back(), ack));
  EXPECT_EQ(ack.counter, 42);
  EXPECT_EQ(ack.result, can::Refusal::None);
}

// ---- the kernel's frame layout ----

TEST(SocketCanWire, ClassicFrameLayout) {
  can::Frame f = frame(0x111, 0xAB);
  f.len = 8;
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(0x10 + i);
  std::uint8_t buf[CANFD_MTU];
  ASSERT_EQ(to_wire(f, buf), CAN_MTU);
  can_frame cf;
  std::memcpy(&cf, buf, CAN_MTU);
  EXPECT_EQ(cf.can_id, 0x111U);
  EXPECT_EQ(cf.len, 8);
  EXPECT_EQ(cf.data[7], 0x17);
  CanRx back;
  ASSERT_TRUE(from_wire(buf, CAN_MTU, back));
  EXPECT_FALSE(back.error_frame);
  EXPECT_EQ(back.frame.id, 0x111U);
  EXPECT_EQ(back.frame.flags, 0);
  EXPECT_EQ(0, std::memcmp(back.frame.data, f.data, 8));
}

TEST(SocketCanWire, FdFrameWithBitRateSwitch) {
  can::Frame f;
  f.id = can::kIdRecordFd;
  f.len = can::kRecordFdLength;
  f.flags = can::kFlagFd | can::kFlagBrs;
  for (int i = 0; i < 64; ++i) f.data[i] = static_cast<std::uint8_t>(i * 3);
  std::uint8_t buf[CANFD_MTU];
  ASSERT_EQ(to_wire(f, buf), CANFD_MTU);
  canfd_frame cf;
  std::memcpy(&cf, buf, CANFD_MTU);
  EXPECT_EQ(cf.can_id, can::kIdRecordFd);
  EXPECT_EQ(cf.len, 64);
  EXPECT_EQ(cf.flags & CANFD_BRS, CANFD_BRS);
  EXPECT_EQ(cf.data[63], 189);
  CanRx back;
  ASSERT_TRUE(from_wire(buf, CANFD_MTU, back));
  EXPECT_EQ(back.frame.flags, can::kFlagFd | can::kFlagBrs);
  EXPECT_EQ(back.frame.len, 64);
  EXPECT_EQ(0, std::memcmp(back.frame.data, f.data, 64));
  // A received frame from a node in error-passive state carries ESI (and
  // the kernel's FDF mark, which is not a flag of ours).
  cf.flags = CANFD_ESI | CANFD_FDF;
  std::memcpy(buf, &cf, CANFD_MTU);
  ASSERT_TRUE(from_wire(buf, CANFD_MTU, back));
  EXPECT_EQ(back.frame.flags, can::kFlagFd | can::kFlagEsi);
}

TEST(SocketCanWire, ExtendedRemoteAndErrorFrames) {
  can_frame cf{};
  cf.can_id = 0x1ABC0140U | CAN_EFF_FLAG;
  cf.len = 8;
  CanRx rx;
  ASSERT_TRUE(from_wire(reinterpret_cast<const std::uint8_t*>(&cf), CAN_MTU, rx));
  EXPECT_EQ(rx.frame.id, 0x1ABC0140U);
  EXPECT_EQ(rx.frame.flags, can::kFlagEff);
  cf.can_id = 0x140U | CAN_RTR_FLAG;
  ASSERT_TRUE(from_wire(reinterpret_cast<const std::uint8_t*>(&cf), CAN_MTU, rx));
  EXPECT_EQ(rx.frame.flags, can::kFlagRtr);
  cf.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL;
  cf.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  ASSERT_TRUE(from_wire(reinterpret_cast<const std::uint8_t*>(&cf), CAN_MTU, rx));
  EXPECT_TRUE(rx.error_frame);
  EXPECT_EQ(rx.error_class, can_err::kBusOff | can_err::kController);
  EXPECT_EQ(rx.frame.data[1], CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_FALSE(from_wire(reinterpret_cast<const std::uint8_t*>(&cf), 15, rx)) << "neither CAN_MTU nor CANFD_MTU";
  can::Frame too_long;
  too_long.len = 9;
  std::uint8_t buf[CANFD_MTU];
  EXPECT_EQ(to_wire(too_long, buf), 0U);
}

TEST(SocketCanPort, OpenFailureSaysWhy) {
  // On the development and CI kernels there is no SocketCAN at all; in the
  // VM there is, but no interface of this name.
  auto port = make_socketcan_port();
  std::string error;
  const int e = port->open("rlgnone0", CanPortOptions{}, error);
  EXPECT_NE(e, 0);
  EXPECT_FALSE(port->is_open());
  if (e == EAFNOSUPPORT) {
    EXPECT_NE(error.find("modprobe can-raw"), std::string::npos) << error;
  } else {
    EXPECT_NE(error.find("'rlgnone0'"), std::string::npos) << error;
  }
  EXPECT_NE(port->open("a-name-longer-than-15", CanPortOptions{}, error), 0);
  EXPECT_NE(error.find("longer than 15"), std::string::npos) << error;
  EXPECT_EQ(port->send(frame(0x110, 0)), EBADF);
}

}  // namespace
