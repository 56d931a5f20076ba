// Front-end start-up over polled SPI, against a fake front end that answers
// on MISO as hal/adc-wire-protocol.md says (register reads big-endian in
// bytes 2-3, writes applied when the transaction ends).
#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "fake_mmio.hpp"
#include "rlg/stm32h7/board.hpp"
#include "rlg/stm32h7/frontend.hpp"
#include "sequence.hpp"

namespace rlg::stm32h7 {
namespace {

using fake::FakeBus;
using fake::FakeMcu;
using fake::FakeReg;

/// The device side: registers, the transaction in progress, the log of
/// complete transactions.
struct FakeFrontEnd {
  std::array<std::uint16_t, 7> regs{hal::wire::kIdValue, 0, 512, 14, 2000, 0, 8};  // FIFO_DEPTH 8 blocks
  std::vector<std::array<std::uint8_t, 4>> transactions;
  std::array<std::uint8_t, 4> cur{};
  unsigned pos = 0;
  std::uint8_t miso = 0;
  bool selected = false;
  int fifo_resets = 0;

  void attach(FakeBus& bus, FakeMcu& m) {
    bus.on_store(m.gpio[kPortD].BSRR, [this](std::uint32_t, std::uint32_t w) {
      if (w & (1U << 30)) {  // CS# low: a transaction begins
        selected = true;
        pos = 0;
      }
      if (w & (1U << 14)) {  // CS# high: it ends
        if (selected && pos == 4) finish();
        selected = false;
      }
      return 0U;
    });
    bus.on_write8(m.spi1.TXDR, [this](std::uint8_t b) { clock_byte(b); });
    bus.on_read8(m.spi1.RXDR, [this]() { return miso; });
    m.spi1.SR.value = spi::kSrTxp | spi::kSrRxp | spi::kSrEot;
  }
  void clock_byte(std::uint8_t b) {
    if (!selected || pos >= 4) return;
    cur[pos] = b;
    miso = 0;
    if (cur[0] == hal::wire::kOpRead && (pos == 2 || pos == 3) && cur[1] < regs.size()) {
      const std::uint16_t v = regs[cur[1]];
      miso = static_cast<std::uint8_t>(pos == 2 ? v >> 8 : v);
    }
    ++pos;
  }
  void finish() {
    transactions.push_back(cur);
    if (cur[0] == hal::wire::kOpWrite && cur[1] < regs.size()) {
      const auto v = static_cast<std::uint16_t>((cur[2] << 8) | cur[3]);
      if (cur[1] == hal::wire::kRegCtrl && (v & hal::wire::kCtrlFifoReset)) {
        ++fifo_resets;
        regs[cur[1]] = static_cast<std::uint16_t>(v & ~hal::wire::kCtrlFifoReset);  // self-clearing
      } else if (cur[1] == hal::wire::kRegWatermark || cur[1] == hal::wire::kRegCtrl) {
        regs[cur[1]] = v;
      }
    }
  }
};

class FrontEndTest : public ::testing::Test {
 protected:
  void SetUp() override {
    m = std::make_unique<FakeMcu>();
    m->name_blocks(bus);
    dev.attach(bus, *m);
    spi_init(m->spi1);
  }
  FrontEnd<FakeReg> fe() { return FrontEnd<FakeReg>(m->spi1, m->gpio[kPortD], {board::kCs.pin}, 100); }
  FakeBus bus;
  std::unique_ptr<FakeMcu> m;
  FakeFrontEnd dev;
};

using Tx = std::array<std::uint8_t, 4>;

TEST_F(FrontEndTest, StartReadsIdentityThenSetsWatermarkResetsAndRuns) {
  FrontEndInfo info;
  ASSERT_EQ(fe().start({512, 14, 2000, 3}, info), FrontEndStatus::Ok);
  const std::vector<Tx> want = {
      {0x03, 0x00, 0x00, 0x00},  // ID
      {0x03, 0x03, 0x00, 0x00},  // BITS
      {0x03, 0x04, 0x00, 0x00},  // RATE_KHZ
      {0x02, 0x02, 0x02, 0x00},  // WATERMARK = 512
      {0x03, 0x02, 0x00, 0x00},  // read back
      {0x03, 0x06, 0x00, 0x00},  // FIFO_DEPTH (in blocks of that watermark)
      {0x02, 0x01, 0x00, 0x02},  // CTRL = FIFO_RESET
      {0x02, 0x01, 0x00, 0x01},  // CTRL = RUN
  };
  EXPECT_EQ(dev.transactions, want);
  EXPECT_EQ(info.id, 0x524C);
  EXPECT_EQ(info.bits, 14);
  EXPECT_EQ(info.rate_khz, 2000);
  EXPECT_EQ(info.fifo_depth, 8);
  EXPECT_EQ(dev.regs[hal::wire::kRegCtrl], hal::wire::kCtrlRun);
  EXPECT_EQ(dev.fifo_resets, 1);
}

TEST_F(FrontEndTest, EveryDataRegisterAccessIsEightBit) {
  FrontEndInfo info;
  ASSERT_EQ(fe().start({512, 14, 2000}, info), FrontEndStatus::Ok);
  std::size_t tx_bytes = 0;
  for (const fake::Access& a : bus.log) {
    if (a.reg == &m->spi1.TXDR) {
      EXPECT_TRUE(a.byte) << "a 32-bit TXDR write would pack four frames";
      ++tx_bytes;
    }
  }
  EXPECT_EQ(tx_bytes, 8U * 4U);
  // TSIZE = 4 for every transaction, written while SPE = 0.
  for (std::size_t i = 0; i < bus.log.size(); ++i) {
    if (bus.log[i].reg == &m->spi1.CR2) {
      EXPECT_EQ(bus.log[i].value, 4U);
    }
  }
}

TEST_F(FrontEndTest, WrongIdRefusesWithoutWritingAnything) {
  dev.regs[hal::wire::kRegId] = 0xFFFF;  // MISO pulled high: nothing there
  FrontEndInfo info;
  EXPECT_EQ(fe().start({512, 14, 2000}, info), FrontEndStatus::BadId);
  ASSERT_EQ(dev.transactions.size(), 1U);
  EXPECT_EQ(dev.regs[hal::wire::kRegCtrl], 0);
}

TEST_F(FrontEndTest, ConfigurationMismatchesAreRefused) {
  FrontEndInfo info;
  dev.regs[hal::wire::kRegBits] = 16;
  EXPECT_EQ(fe().start({512, 14, 2000}, info), FrontEndStatus::BitsMismatch);
  dev.regs[hal::wire::kRegBits] = 14;
  dev.regs[hal::wire::kRegRateKhz] = 1000;
  EXPECT_EQ(fe().start({512, 14, 2000}, info), FrontEndStatus::RateMismatch);
  EXPECT_EQ(dev.regs[hal::wire::kRegCtrl], 0);  // never started
  EXPECT_EQ(fe().start({8, 14, 1000}, info), FrontEndStatus::WatermarkInvalid);
}

TEST_F(FrontEndTest, TheImageNeedsAFifoOfThreeBlocksForItsWorstBlock) {
  // 2 x (13,600 + 88,600) cycles at 400 MHz = 511 us against 256 us blocks of
  // 512 pairs at 2 MSPS: 1 + ceil(511 / 256) blocks, as the Linux binding's formula.
  EXPECT_EQ(board::kFifoBridgeUs, 511U);
  EXPECT_EQ(board::kMinFifoBlocks, 3U);
}

TEST_F(FrontEndTest, AFifoShallowerThanTheWorstBlockNeedsIsRefusedAndNotStarted) {
  FrontEndInfo info;
  dev.regs[hal::wire::kRegFifoDepth] = 2;
  EXPECT_EQ(fe().start({512, 14, 2000, board::kMinFifoBlocks}, info), FrontEndStatus::FifoTooShallow);
  EXPECT_EQ(info.fifo_depth, 2);
  EXPECT_EQ(dev.regs[hal::wire::kRegCtrl], 0) << "never started";
  EXPECT_EQ(dev.fifo_resets, 0);
  // One block deeper is enough; a front end that does not report its depth
  // (FIFO_DEPTH reads 0, hal/adc-wire-protocol.md) starts, as on Linux.
  for (const std::uint16_t depth : {std::uint16_t{3}, std::uint16_t{0}}) {
    dev.regs[hal::wire::kRegFifoDepth] = depth;
    EXPECT_EQ(fe().start({512, 14, 2000, board::kMinFifoBlocks}, info), FrontEndStatus::Ok) << depth;
    EXPECT_EQ(info.fifo_depth, depth);
    EXPECT_EQ(dev.regs[hal::wire::kRegCtrl], hal::wire::kCtrlRun);
    EXPECT_TRUE(fe().stop());
  }
}

TEST_F(FrontEndTest, SpiTimeoutReleasesChipSelectAndDisablesTheSpi) {
  m->spi1.SR.value = 0;  // TXP never comes
  FrontEndInfo info;
  EXPECT_EQ(fe().start({512, 14, 2000}, info), FrontEndStatus::SpiError);
  EXPECT_EQ(m->spi1.CR1.value & spi::kCr1Spe, 0U);
  std::uint32_t last_cs = 0;
  for (const auto& x : bus.log) {
    if (x.reg == &m->gpio[kPortD].BSRR) last_cs = x.value;
  }
  EXPECT_EQ(last_cs, 1U << 14);  // CS# high again
}

}  // namespace
}  // namespace rlg::stm32h7
