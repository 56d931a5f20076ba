// FDCAN1 against the fakes: the init sequence and message RAM layout, TX
// elements as RM0433 lays them out, a full TX FIFO leaving frames queued,
// a received command reaching rlg::fw::can::node_on_frame and its ACK going
// out, bus-off recovery.
#include <gtest/gtest.h>

#include <memory>

#include "fake_mmio.hpp"
#include "rlg/fw/can_node.hpp"
#include "rlg/stm32h7/board.hpp"
#include "rlg/stm32h7/can_port.hpp"
#include "sequence.hpp"

namespace rlg::stm32h7 {
namespace {

using fake::FakeBus;
using fake::FakeMcu;
using fake::FakeReg;
using fw::can::Frame;

class FdcanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    m = std::make_unique<FakeMcu>();
    m->name_blocks(bus);
    fake::model_fdcan_init(bus, *m);
    // TX FIFO model: `tx_free` elements free, put index rotating, TXBAR consumes one.
    bus.on_read(m->fdcan1.TXFQS, [this](std::uint32_t) {
      return (tx_free == 0 ? fdcan::kTxfqsFull : 0U) | (tx_put << fdcan::kTxfqsPutShift) | tx_free;
    });
    bus.on_store(m->fdcan1.TXBAR, [this](std::uint32_t, std::uint32_t w) {
      EXPECT_EQ(w, 1U << tx_put);
      tx_put = (tx_put + 1) % canram::kTxFifoElements;
      --tx_free;
      return w;
    });
    can.attach(&m->fdcan1, &m->fdcan_ccu, &m->can_ram);
  }
  std::uint32_t ram(std::uint32_t byte_offset) const { return m->can_ram.word[byte_offset / 4].value; }
  static Frame classic(std::uint32_t id, std::uint8_t len) {
    Frame f;
    f.id = id;
    f.len = len;
    for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(0x10 + i);
    return f;
  }

  FakeBus bus;
  std::unique_ptr<FakeMcu> m;
  Fdcan<FakeReg> can;
  std::uint32_t tx_free = canram::kTxFifoElements;
  std::uint32_t tx_put = 0;
};

TEST_F(FdcanTest, InitClassicProgramsTimingFiltersAndMessageRam) {
  ASSERT_EQ(can.init({}, 10), FdcanStatus::Ok);
  const auto& c = m->fdcan1;
  EXPECT_EQ(c.NBTP.value, 0x3E00'7E1FU);   // NSJW 32, NBRP 1, NTSEG1 127, NTSEG2 32: 500 kbit/s at 80 MHz
  EXPECT_EQ(fake::count_writes(bus, c.DBTP), 0U);
  EXPECT_EQ(m->fdcan_ccu.CCFG.value, fdcan::kCcfgBcc);
  EXPECT_EQ(c.SIDFC.value, 0x0001'0000U);  // 1 standard filter at 0x000
  EXPECT_EQ(c.XIDFC.value, 0U);
  EXPECT_EQ(c.GFC.value, 0x28U);           // reject non-matching standard and extended
  EXPECT_EQ(c.RXF0C.value, 0x0008'0010U);  // 8 elements at 0x010
  EXPECT_EQ(c.RXESC.value, 0x777U);        // 64-byte data fields
  EXPECT_EQ(c.TXBC.value, 0x2000'0250U);   // 32-element FIFO at 0x250
  EXPECT_EQ(c.TXESC.value, 7U);
  EXPECT_EQ(ram(0x000), 0x0940'014FU);     // SFT range, SFEC FIFO 0, 0x140..0x14F
  EXPECT_EQ(c.CCCR.value, 0U);             // running, classic
  // Configuration happens inside INIT + CCE: the first two CCCR writes.
  ASSERT_GE(bus.log.size(), 2U);
  EXPECT_EQ(bus.log[0].reg, &c.CCCR);
  EXPECT_EQ(bus.log[0].value, fdcan::kCccrInit);
  EXPECT_EQ(bus.log[1].value, fdcan::kCccrInit | fdcan::kCccrCce);
  EXPECT_LT(fake::first_write(bus, c.NBTP), fake::first_write(bus, c.CCCR, 2));
}

TEST_F(FdcanTest, InitFdEnablesBitRateSwitchWithDelayCompensation) {
  FdcanConfig cfg;
  cfg.fd = true;
  ASSERT_EQ(can.init(cfg, 10), FdcanStatus::Ok);
  EXPECT_EQ(m->fdcan1.DBTP.value, 0x0080'1C99U);  // TDC, DBRP 1, DTSEG1 29, DTSEG2 10, DSJW 10: 2 Mbit/s
  EXPECT_EQ(m->fdcan1.TDCR.value, 30U << 8);      // offset at the sample point
  EXPECT_EQ(m->fdcan1.CCCR.value, fdcan::kCccrFdoe | fdcan::kCccrBrse);
}

TEST_F(FdcanTest, InitThatNeverEntersInitIsReported) {
  bus.on_store(m->fdcan1.CCCR, [](std::uint32_t, std::uint32_t) { return 0U; });
  EXPECT_EQ(can.init({}, 10), FdcanStatus::InitNotEntered);
  EXPECT_EQ(fake::count_writes(bus, m->fdcan1.NBTP), 0U);
}

TEST_F(FdcanTest, ClassicFrameElement) {
  ASSERT_EQ(can.init({}, 10), FdcanStatus::Ok);
  tx_put = 3;
  Frame f = classic(0x110, 8);
  ASSERT_EQ(can.send(f), SendResult::Sent);
  const std::uint32_t e = canram::kTxFifo + 3 * canram::kElementBytes;
  EXPECT_EQ(ram(e), 0x110U << 18);       // standard id in T0[28:18]
  EXPECT_EQ(ram(e + 4), 8U << 16);       // DLC 8, no FDF/BRS
  EXPECT_EQ(ram(e + 8), 0x1312'1110U);   // data little-endian
  EXPECT_EQ(ram(e + 12), 0x1716'1514U);
  EXPECT_EQ(m->fdcan1.TXBAR.value, 1U << 3);
}

TEST_F(FdcanTest, FdFrameElementWithBitRateSwitch) {
  FdcanConfig cfg;
  cfg.fd = true;
  ASSERT_EQ(can.init(cfg, 10), FdcanStatus::Ok);
  Frame f = classic(fw::can::kIdRecordFd, fw::can::kRecordFdLength);
  f.flags = fw::can::kFlagFd | fw::can::kFlagBrs;
  ASSERT_EQ(can.send(f), SendResult::Sent);
  const std::uint32_t e = canram::kTxFifo;
  EXPECT_EQ(ram(e + 4), (15U << 16) | fdcan::kT1Fdf | fdcan::kT1Brs);  // DLC 15 = 64 bytes
  EXPECT_EQ(ram(e + 8 + 60), 0x4F4E'4D4CU);                            // last data word
}

TEST_F(FdcanTest, FdFrameOnAClassicControllerIsDroppedAndCounted) {
  ASSERT_EQ(can.init({}, 10), FdcanStatus::Ok);
  auto q = std::make_unique<fw::can::TxQueue>();
  Frame fd = classic(fw::can::kIdRecordFd, 64);
  fd.flags = fw::can::kFlagFd;
  const Frame ok = classic(0x111, 8);
  fw::can::tx_push(*q, &fd, 1);
  fw::can::tx_push(*q, &ok, 1);
  EXPECT_EQ(can.pump_tx(*q), 1U);
  EXPECT_EQ(can.counters().tx_invalid, 1U);
  EXPECT_EQ(fw::can::tx_frames_waiting(*q), 0U);
}

TEST_F(FdcanTest, FullTxFifoLeavesFramesQueued) {
  ASSERT_EQ(can.init({}, 10), FdcanStatus::Ok);
  auto q = std::make_unique<fw::can::TxQueue>();
  fw::can::tx_clear(*q, fw::can::FrameFormat::Classic);
  ASSERT_TRUE(fw::can::tx_push_record(*q, fw::OutputRecord{}, fw::can::NodeStatus{}, 0));  // 7 frames + NODE_STATUS
  tx_free = 0;
  const std::size_t before = bus.log.size();
  EXPECT_EQ(can.pump_tx(*q), 0U);
  EXPECT_EQ(fw::can::tx_frames_waiting(*q), 8U);  // nothing lost
  EXPECT_EQ(bus.log.size(), before);       // nothing written: no element, no TXBAR
  EXPECT_EQ(can.counters().tx_fifo_full, 1U);
  tx_free = 2;                             // the bus took two
  EXPECT_EQ(can.pump_tx(*q), 2U);
  EXPECT_EQ(fw::can::tx_frames_waiting(*q), 6U);
  Frame next;
  ASSERT_TRUE(fw::can::tx_peek(*q, next));
  EXPECT_EQ(next.id, 0x112U);              // in order: the third frame is next
  tx_free = 32;
  EXPECT_EQ(can.pump_tx(*q), 6U);
  EXPECT_EQ(can.counters().tx_frames, 8U);
}

class FdcanNodeTest : public FdcanTest {
 protected:
  void SetUp() override {
    FdcanTest::SetUp();
    pipeline = std::make_unique<fw::PipelineState>();
    node = std::make_unique<fw::can::NodeState>();
    ASSERT_EQ(fw::pipeline_init(*pipeline, board::boot_config(), fw::RecordSink{}), fw::Status::Ok);
    ASSERT_EQ(fw::can::node_init(*node, *pipeline, fw::can::FrameFormat::Classic), fw::Status::Ok);
    ASSERT_EQ(can.init({}, 10), FdcanStatus::Ok);
    bus.on_store(m->fdcan1.RXF0A, [this](std::uint32_t, std::uint32_t w) {
      EXPECT_EQ(w, rx_get);
      rx_get = (rx_get + 1) % canram::kRxFifo0Elements;
      --rx_fill;
      return w;
    });
    bus.on_read(m->fdcan1.RXF0S, [this](std::uint32_t) { return (rx_get << fdcan::kRxf0sGetShift) | rx_fill; });
  }
  /// Put a received frame into RX FIFO 0 as the controller would.
  void deliver(const Frame& f, bool extended = false) {
    const std::uint32_t idx = (rx_get + rx_fill) % canram::kRxFifo0Elements;
    const std::uint32_t w = (canram::kRxFifo0 + idx * canram::kElementBytes) / 4;
    m->can_ram.word[w].value = extended ? (fdcan::kT0Xtd | f.id) : (f.id << 18);
    m->can_ram.word[w + 1].value = static_cast<std::uint32_t>(f.len) << 16;
    for (std::uint32_t i = 0; i < 2; ++i) {
      std::uint32_t v = 0;
      for (std::uint32_t k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(f.data[4 * i + k]) << (8 * k);
      m->can_ram.word[w + 2 + i].value = v;
    }
    ++rx_fill;
  }
  std::unique_ptr<fw::PipelineState> pipeline;
  std::unique_ptr<fw::can::NodeState> node;
  std::uint32_t rx_get = 2;  // the FIFO's get index is wherever the controller left it
  std::uint32_t rx_fill = 0;
};

TEST_F(FdcanNodeTest, ReceivedCommandReachesTheNodeAndItsAckGoesOut) {
  fw::can::Command cmd;
  cmd.opcode = fw::can::Opcode::SetA;
  cmd.value_q40 = 12345;
  cmd.counter = 0x42;
  deliver(fw::can::make_command(cmd));
  EXPECT_EQ(can.pump_rx(*node), 1U);
  EXPECT_EQ(rx_fill, 0U);  // acknowledged in the FIFO (RXF0A = get index 2)
  EXPECT_TRUE(node->staged_a);
  EXPECT_EQ(node->staged_a_q40, 12345);
  EXPECT_EQ(node->commands_accepted, 1U);
  ASSERT_EQ(fw::can::tx_frames_waiting(node->tx), 1U);
  EXPECT_EQ(can.pump_tx(node->tx), 1U);
  const std::uint32_t e = canram::kTxFifo;
  EXPECT_EQ(ram(e) >> 18, fw::can::kIdAck);
  fw::can::Ack ack;
  Frame sent;
  sent.id = fw::can::kIdAck;
  sent.len = 8;
  for (std::uint32_t i = 0; i < 8; ++i) sent.data[i] = static_cast<std::uint8_t>(ram(e + 8 + (i & ~3U)) >> (8 * (i % 4)));
  ASSERT_TRUE(fw::can::unpack_ack(sent, ack));
  EXPECT_EQ(ack.result, fw::can::Refusal::None);
  EXPECT_EQ(ack.counter, 0x42);
}

TEST_F(FdcanNodeTest, CorruptCommandIsRefusedAndChangesNothing) {
  fw::can::Command cmd;
  cmd.opcode = fw::can::Opcode::SetB;
  cmd.value_q40 = 777;
  Frame f = fw::can::make_command(cmd);
  f.data[7] ^= 0x01;  // CRC byte
  deliver(f);
  can.pump_rx(*node);
  EXPECT_FALSE(node->staged_b);
  EXPECT_EQ(node->commands_refused, 1U);
  EXPECT_EQ(node->last_refusal, fw::can::Refusal::BadCrc);
}

TEST_F(FdcanNodeTest, FramesOfOthersAreIgnored) {
  deliver(classic(0x7FF, 8));
  deliver(classic(0x140, 8), /*extended=*/true);
  EXPECT_EQ(can.pump_rx(*node), 2U);
  EXPECT_EQ(node->commands_accepted + node->commands_refused, 0U);
  EXPECT_EQ(fw::can::tx_frames_waiting(node->tx), 0U);
}

TEST_F(FdcanNodeTest, RxFifoOverflowIsCounted) {
  m->fdcan1.IR.value = fdcan::kIrRf0l;
  bus.on_store(m->fdcan1.IR, [](std::uint32_t old, std::uint32_t w) { return old & ~w; });
  can.pump_rx(*node);
  EXPECT_EQ(can.counters().rx_lost, 1U);
  EXPECT_EQ(m->fdcan1.IR.value, 0U);
}

TEST_F(FdcanNodeTest, BusOffRestartsAndIsReportedInTheNodeStatus) {
  EXPECT_FALSE(can.check_bus(*node));
  m->fdcan1.PSR.value = fdcan::kPsrBo;
  m->fdcan1.CCCR.value = fdcan::kCccrInit;  // the core entered INIT on bus-off
  EXPECT_TRUE(can.check_bus(*node));
  EXPECT_EQ(m->fdcan1.CCCR.value & fdcan::kCccrInit, 0U);
  EXPECT_TRUE(node->bus_recovered);
  EXPECT_EQ(can.counters().bus_off, 1U);
  EXPECT_NE(fw::can::node_status(*node).flags & fw::can::node_flags::kBusRecovered, 0);
}

TEST_F(FdcanNodeTest, ControllerLeftInInitIsRestartedWithoutCountingABusOff) {
  m->fdcan1.CCCR.value = fdcan::kCccrInit | fdcan::kCccrCce;
  EXPECT_TRUE(can.check_bus(*node));
  EXPECT_EQ(m->fdcan1.CCCR.value, 0U);
  EXPECT_EQ(can.counters().bus_off, 0U);
  EXPECT_FALSE(node->bus_recovered);
}

}  // namespace
}  // namespace rlg::stm32h7
