// Host unit test of the ADC emulator's device side: the frame encoder against
// hal/adc-wire-protocol.md byte for byte, the front end's registers, FIFO,
// DRDY and injected faults, and spidev's ioctl rounds as CUSE plays them.
#include <cerrno>
#include <cstring>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>
#include <linux/spi/spidev.h>

#include "adc_device.hpp"
#include "adc_frame.hpp"
#include "spidev_model.hpp"

namespace rlg::vm {
namespace {

std::span<const std::uint8_t> bytes(std::string_view s) { return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}; }

std::uint16_t be16(const std::vector<std::uint8_t>& f, std::size_t at) {
  return static_cast<std::uint16_t>((f[at] << 8) | f[at + 1]);
}
std::uint32_t be32(const std::vector<std::uint8_t>& f, std::size_t at) {
  return (std::uint32_t{f[at]} << 24) | (std::uint32_t{f[at + 1]} << 16) | (std::uint32_t{f[at + 2]} << 8) | f[at + 3];
}

TEST(AdcFrame, CrcKnownVectors) {
  EXPECT_EQ(crc16_ccitt_false(bytes("123456789")), 0x29B1);  // the catalogue's check value
  EXPECT_EQ(crc16_ccitt_false({}), 0xFFFF);                  // init, no xor-out
}

TEST(AdcFrame, ByteLayoutOfTheDocument) {
  // flags OVERRUN|CLIP, counter 0x01020304, index 0xA0B0C0D0, pairs (1, -2), (0x1234, -32768).
  const std::vector<std::int16_t> pairs{1, -2, 0x1234, -32768};
  const auto f = encode_frame({0x03, 0x01020304, 0xA0B0C0D0}, pairs);
  // CRC of the 24 bytes before it, from Python's binascii.crc_hqx(data, 0xFFFF)
  // (an independent CRC-16/CCITT-FALSE).
  const std::vector<std::uint8_t> expected{0xA5, 0x5A, 0x01, 0x03, 0x01, 0x02, 0x03, 0x04, 0xA0, 0xB0,
                                           0xC0, 0xD0, 0x00, 0x02, 0x00, 0x00, 0x00, 0x01, 0xFF, 0xFE,
                                           0x12, 0x34, 0x80, 0x00, 0x58, 0x82};
  EXPECT_EQ(f, expected);
  EXPECT_EQ(frame_bytes(2), 26U);
  EXPECT_EQ(frame_bytes(512), 2066U);  // the document's block size
  EXPECT_LE(frame_bytes(kWatermarkMax), 4096U - 1);  // opcode + frame fit one spidev message
}

TEST(AdcFrame, HeaderOnlyFrame) {
  const auto f = encode_frame({kFlagNotRunning, 7, 0x70}, {});
  const std::vector<std::uint8_t> expected{0xA5, 0x5A, 0x01, 0x04, 0, 0, 0, 7, 0, 0, 0, 0x70, 0, 0, 0, 0, 0xD0, 0x67};
  EXPECT_EQ(f, expected);
}

// A source whose pair p is (p, -p) modulo the 14-bit range.
struct CountingSource {
  std::uint32_t total;
  std::uint32_t next = 0;
  std::uint32_t operator()(std::span<std::int16_t> buf) {
    std::uint32_t n = 0;
    for (; n < buf.size() / 2 && next < total; ++n, ++next) {
      buf[2 * n] = static_cast<std::int16_t>(next % 4000);
      buf[2 * n + 1] = static_cast<std::int16_t>(-static_cast<int>(next % 4000));
    }
    return n;
  }
};

std::vector<std::uint8_t> write_reg(AdcDevice& d, Register r, std::uint16_t v) {
  const std::uint8_t mosi[] = {0x02, static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(v >> 8),
                               static_cast<std::uint8_t>(v)};
  return d.transaction(mosi);
}
std::uint16_t read_reg(AdcDevice& d, Register r) {
  const std::uint8_t mosi[] = {0x03, static_cast<std::uint8_t>(r), 0, 0};
  const auto miso = d.transaction(mosi);
  return static_cast<std::uint16_t>((miso[2] << 8) | miso[3]);
}
// The block a host reads: opcode then frame_bytes(n) dummy bytes; returns the frame.
std::vector<std::uint8_t> read_block(AdcDevice& d, std::size_t pairs) {
  std::vector<std::uint8_t> mosi(1 + frame_bytes(pairs), 0x00);
  mosi[0] = 0x0B;
  auto miso = d.transaction(mosi);
  return {miso.begin() + 1, miso.end()};
}
bool crc_ok(const std::vector<std::uint8_t>& f) {
  const std::size_t body = f.size() - 2;
  return crc16_ccitt_false({f.data(), body}) == be16(f, body);
}

struct Rig {
  explicit Rig(AdcDevice::Config cfg, std::uint32_t total = 100000)
      : src{total}, dev(std::move(cfg), [this](std::span<std::int16_t> b) { return src(b); },
                        [this](bool level) { drdy.push_back(level); }, [this] { ++finished; }) {}
  void start(std::uint16_t watermark) {
    write_reg(dev, Register::kWatermark, watermark);
    write_reg(dev, Register::kCtrl, kCtrlFifoReset);
    write_reg(dev, Register::kCtrl, kCtrlRun);
  }
  CountingSource src;
  std::vector<bool> drdy;
  int finished = 0;
  AdcDevice dev;
};

TEST(AdcDevice, Registers) {
  Rig r({});
  EXPECT_EQ(read_reg(r.dev, Register::kId), 0x524C);
  EXPECT_EQ(read_reg(r.dev, Register::kBits), 14);
  EXPECT_EQ(read_reg(r.dev, Register::kRateKhz), 2000);
  EXPECT_EQ(read_reg(r.dev, Register::kWatermark), 512);
  EXPECT_EQ(read_reg(r.dev, Register::kOverruns), 0);
  EXPECT_EQ(read_reg(r.dev, Register::kFifoDepth), 0) << "paced: no FIFO depth to report";
  write_reg(r.dev, Register::kWatermark, 15);    // below the range
  write_reg(r.dev, Register::kWatermark, 1017);  // above it
  write_reg(r.dev, Register::kId, 0x1234);       // read-only
  EXPECT_EQ(read_reg(r.dev, Register::kWatermark), 512);
  EXPECT_EQ(read_reg(r.dev, Register::kId), 0x524C);
  EXPECT_EQ(r.dev.stats().bad_register_writes, 3U);
  write_reg(r.dev, Register::kWatermark, 16);
  EXPECT_EQ(read_reg(r.dev, Register::kWatermark), 16);
  write_reg(r.dev, Register::kCtrl, kCtrlFifoReset | kCtrlRun);
  EXPECT_EQ(read_reg(r.dev, Register::kCtrl), kCtrlRun);  // FIFO_RESET clears itself
  // A write cut short changes nothing.
  const std::uint8_t short_write[] = {0x02, 0x02, 0x00};
  r.dev.transaction(short_write);
  EXPECT_EQ(read_reg(r.dev, Register::kWatermark), 16);
}

TEST(AdcDevice, PacedStreamOneDrdyEdgePerBlock) {
  Rig r({});
  r.start(16);
  ASSERT_EQ(r.drdy, std::vector<bool>{true});
  for (std::uint32_t k = 0; k < 20; ++k) {
    const auto f = read_block(r.dev, 16);
    ASSERT_EQ(f[0], 0xA5);
    ASSERT_EQ(f[1], 0x5A);
    ASSERT_EQ(f[2], 1);
    ASSERT_EQ(f[3], 0) << "block " << k;
    ASSERT_EQ(be32(f, 4), k);
    ASSERT_EQ(be32(f, 8), 16 * k);
    ASSERT_EQ(be16(f, 12), 16);
    ASSERT_TRUE(crc_ok(f));
    for (std::uint32_t i = 0; i < 16; ++i) {
      const std::uint32_t p = 16 * k + i;
      ASSERT_EQ(static_cast<std::int16_t>(be16(f, 16 + 4 * i)), static_cast<std::int16_t>(p % 4000));
      ASSERT_EQ(static_cast<std::int16_t>(be16(f, 18 + 4 * i)), -static_cast<int>(p % 4000));
    }
  }
  // Low after each read, high when the next block closes: 21 rises, 20 falls.
  ASSERT_EQ(r.drdy.size(), 41U);
  for (std::size_t i = 0; i < r.drdy.size(); ++i) EXPECT_EQ(r.drdy[i], i % 2 == 0);
  EXPECT_EQ(r.dev.stats().drdy_rises, 21U);
}

TEST(AdcDevice, ClockedFifoReportsItsDepth) {
  AdcDevice::Config cfg;
  cfg.fifo_blocks = 6;
  Rig r(cfg);
  EXPECT_EQ(read_reg(r.dev, Register::kFifoDepth), 6);
}

TEST(AdcDevice, InjectedDropIsACounterAndIndexJumpWithOverrun) {
  AdcDevice::Config cfg;
  cfg.drops[3] = 2;
  Rig r(cfg);
  r.start(16);
  std::vector<std::uint32_t> counters;
  for (int k = 0; k < 6; ++k) {
    const auto f = read_block(r.dev, 16);
    ASSERT_TRUE(crc_ok(f));
    counters.push_back(be32(f, 4));
    EXPECT_EQ(be32(f, 8), 16 * be32(f, 4));
    EXPECT_EQ(f[3] & kFlagOverrun, be32(f, 4) == 5 ? kFlagOverrun : 0) << "frame " << be32(f, 4);
    // The samples of the lost blocks are gone: the block's data is its true position.
    EXPECT_EQ(be16(f, 16), static_cast<std::uint16_t>(be32(f, 8) % 4000));
  }
  EXPECT_EQ(counters, (std::vector<std::uint32_t>{0, 1, 2, 5, 6, 7}));
  EXPECT_EQ(read_reg(r.dev, Register::kOverruns), 1);
  const auto s = r.dev.stats();
  EXPECT_EQ(s.blocks_dropped, 2U);
  EXPECT_EQ(s.overrun_events, 1U);
  EXPECT_EQ(s.pairs_consumed, 16U * 9);  // 0..7 and the one now ready
  // A FIFO_RESET zeroes the counters and OVERRUNS; the drop is not replayed.
  write_reg(r.dev, Register::kCtrl, kCtrlFifoReset);
  EXPECT_EQ(read_reg(r.dev, Register::kOverruns), 0);
  write_reg(r.dev, Register::kCtrl, kCtrlRun);
  for (std::uint32_t k = 0; k < 6; ++k) EXPECT_EQ(be32(read_block(r.dev, 16), 4), k);
}

TEST(AdcDevice, CorruptedCrcOnlyThere) {
  AdcDevice::Config cfg;
  cfg.corrupt_crc = {4};
  Rig r(cfg);
  r.start(32);
  for (std::uint32_t k = 0; k < 8; ++k) {
    const auto f = read_block(r.dev, 32);
    EXPECT_EQ(crc_ok(f), k != 4) << "frame " << k;
    EXPECT_EQ(be32(f, 4), k);
  }
  EXPECT_EQ(r.dev.stats().crc_corrupted, 1U);
}

TEST(AdcDevice, ReadsWithoutABlockGiveHeaderOnlyFrames) {
  Rig r({}, 40);
  const auto idle = read_block(r.dev, 16);  // before RUN
  EXPECT_EQ(idle[3], kFlagNotRunning);
  EXPECT_EQ(be16(idle, 12), 0);
  EXPECT_TRUE(crc_ok({idle.begin(), idle.begin() + 18}));
  EXPECT_EQ(idle[18], 0x00);  // past the frame MISO is zero
  r.start(16);
  EXPECT_EQ(be16(read_block(r.dev, 16), 12), 16);
  EXPECT_EQ(r.finished, 0);
  EXPECT_EQ(be16(read_block(r.dev, 16), 12), 16);
  // 40 pairs: 2 blocks, the 8 left over are never delivered; then the end.
  EXPECT_EQ(r.finished, 1);
  const auto empty = read_block(r.dev, 16);
  EXPECT_EQ(empty[3], 0);
  EXPECT_EQ(be16(empty, 12), 0);
  EXPECT_EQ(be32(empty, 4), 2U);
  EXPECT_EQ(be32(empty, 8), 32U);
  const auto s = r.dev.stats();
  EXPECT_EQ(s.spurious_reads, 1U);
  EXPECT_EQ(s.not_running_reads, 1U);
  EXPECT_TRUE(s.finished);
  EXPECT_EQ(s.pairs_consumed, 40U);
  EXPECT_EQ(r.finished, 1);
  EXPECT_FALSE(r.dev.drdy());
}

TEST(AdcDevice, ShortBlockReadLosesTheRest) {
  Rig r({});
  r.start(16);
  const std::uint8_t mosi[1 + 20] = {0x0B};
  r.dev.transaction(mosi);
  EXPECT_EQ(r.dev.stats().short_block_reads, 1U);
  EXPECT_EQ(be32(read_block(r.dev, 16), 4), 1U);
}

TEST(AdcDevice, ClockedFifoOverflowsWhenNotRead) {
  AdcDevice::Config cfg;
  cfg.fifo_blocks = 2;
  Rig r(cfg);
  r.start(16);
  EXPECT_TRUE(r.drdy.empty());  // clocked: nothing until a tick
  for (int i = 0; i < 5; ++i) r.dev.tick();
  EXPECT_EQ(r.drdy, std::vector<bool>{true});  // stays high while the FIFO holds a block
  EXPECT_EQ(be32(read_block(r.dev, 16), 4), 0U);
  EXPECT_TRUE(r.dev.drdy());
  EXPECT_EQ(be32(read_block(r.dev, 16), 4), 1U);
  EXPECT_FALSE(r.dev.drdy());
  r.dev.tick();
  const auto f = read_block(r.dev, 16);
  EXPECT_EQ(be32(f, 4), 5U);
  EXPECT_EQ(be32(f, 8), 80U);
  EXPECT_EQ(f[3], kFlagOverrun);
  EXPECT_EQ(read_reg(r.dev, Register::kOverruns), 1);
  EXPECT_EQ(r.dev.stats().blocks_dropped, 3U);
}

TEST(AdcDevice, ClipFlagAtTheRails) {
  AdcDevice::Config cfg;
  cfg.bits = 12;
  std::uint32_t calls = 0;
  AdcDevice d(cfg, [&](std::span<std::int16_t> b) {
    std::fill(b.begin(), b.end(), std::int16_t{0});
    if (calls++ == 1) b[5] = 2047;  // the 12-bit upper rail
    return static_cast<std::uint32_t>(b.size() / 2);
  });
  write_reg(d, Register::kWatermark, 16);
  write_reg(d, Register::kCtrl, kCtrlRun);
  EXPECT_EQ(read_block(d, 16)[3], 0);
  EXPECT_EQ(read_block(d, 16)[3], kFlagClip);
  EXPECT_EQ(read_block(d, 16)[3], 0);
}

TEST(AdcDevice, MaxBlocksEndsTheStream) {
  AdcDevice::Config cfg;
  cfg.max_blocks = 3;
  Rig r(cfg);
  r.start(16);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(be16(read_block(r.dev, 16), 12), 16);
  EXPECT_EQ(r.finished, 1);
  EXPECT_EQ(be16(read_block(r.dev, 16), 12), 0);
}

// ---- spidev rounds ----

constexpr std::uint64_t kArg = 0x7ffd0000;
constexpr std::uint64_t kTx = 0x7ffd1000;
constexpr std::uint64_t kRx = 0x7ffd2000;

std::vector<std::uint8_t> as_bytes(const std::vector<spi_ioc_transfer>& x) {
  std::vector<std::uint8_t> b(x.size() * sizeof(spi_ioc_transfer));
  std::memcpy(b.data(), x.data(), b.size());
  return b;
}

spi_ioc_transfer xfer(std::uint64_t tx, std::uint64_t rx, std::uint32_t len, std::uint8_t cs_change = 0) {
  spi_ioc_transfer t{};
  t.tx_buf = tx;
  t.rx_buf = rx;
  t.len = len;
  t.cs_change = cs_change;
  return t;
}

// Plays the CUSE rounds of SPI_IOC_MESSAGE(N): returns the final step and the number of rounds.
std::pair<IoctlStep, int> play(SpidevModel& m, const std::vector<spi_ioc_transfer>& x,
                               const std::vector<std::vector<std::uint8_t>>& tx_data, bool compat = false) {
  const auto cmd = static_cast<std::uint32_t>(_IOC(_IOC_WRITE, SPI_IOC_MAGIC, 0, x.size() * sizeof(spi_ioc_transfer)));
  std::vector<std::uint8_t> in;
  std::size_t out = 0;
  for (int round = 1; round <= 5; ++round) {
    IoctlStep s = m.ioctl(cmd, kArg, compat, in, out);
    if (s.kind != IoctlStep::Kind::kRetry) return {s, round};
    // The kernel copies what was asked for: the array, then each tx buffer.
    in.clear();
    const auto array = as_bytes(x);
    std::size_t tx_i = 0;
    for (const auto& b : s.in) {
      if (b.address == kArg) {
        in.insert(in.end(), array.begin(), array.begin() + static_cast<std::ptrdiff_t>(b.bytes));
      } else {
        const auto& d = tx_data.at(tx_i++);
        EXPECT_EQ(d.size(), b.bytes);
        in.insert(in.end(), d.begin(), d.end());
      }
    }
    out = 0;
    for (const auto& b : s.out) out += b.bytes;
  }
  ADD_FAILURE() << "more than 5 rounds";
  return {};
}

TEST(SpidevModel, BlockReadIsThreeRounds) {
  Rig r({});
  SpidevModel m(r.dev);
  r.start(512);
  const std::uint32_t len = frame_bytes(512);
  const auto [s, rounds] = play(m, {xfer(kTx, 0, 1), xfer(0, kRx, len)}, {{0x0B}});
  EXPECT_EQ(rounds, 3);
  ASSERT_EQ(s.kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(s.result, static_cast<int>(1 + len));
  ASSERT_EQ(s.data.size(), len);
  EXPECT_TRUE(crc_ok(s.data));
  EXPECT_EQ(be16(s.data, 12), 512);
  EXPECT_EQ(m.stats().messages, 1U);
  EXPECT_EQ(m.stats().transactions, 1U);
}

TEST(SpidevModel, RegisterReadAcrossTwoTransfersAndCsChange) {
  Rig r({});
  SpidevModel m(r.dev);
  // One CS# assertion over two transfers: the value arrives in the second.
  auto [s, rounds] = play(m, {xfer(kTx, 0, 2), xfer(0, kRx, 2)}, {{0x03, 0x00}});
  ASSERT_EQ(s.kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(s.data, (std::vector<std::uint8_t>{0x52, 0x4C}));
  // cs_change after the first transfer ends the transaction: the second one
  // starts a new transaction whose opcode is a dummy 0x00.
  std::tie(s, rounds) = play(m, {xfer(kTx, 0, 2, 1), xfer(0, kRx, 2)}, {{0x03, 0x00}});
  ASSERT_EQ(s.kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(s.data, (std::vector<std::uint8_t>{0x00, 0x00}));
  EXPECT_EQ(r.dev.stats().unknown_opcodes, 1U);
}

TEST(SpidevModel, BufsizLimitCountsAlignedBuffers) {
  Rig r({});
  SpidevModel m(r.dev);
  auto [s, rounds] = play(m, {xfer(0, kRx, 4096)}, {});
  EXPECT_EQ(s.kind, IoctlStep::Kind::kReply);
  std::tie(s, rounds) = play(m, {xfer(0, kRx, 4097)}, {});
  EXPECT_EQ(s.kind, IoctlStep::Kind::kError);
  EXPECT_EQ(s.error, EMSGSIZE);
  EXPECT_EQ(rounds, 2);  // refused from the array, before any data moved
  // 2049 + 2041 = 4090 bytes, but aligned to 8 they need 2056 + 2048 > 4096.
  std::tie(s, rounds) = play(m, {xfer(0, kRx, 2049), xfer(0, kRx + 4096, 2041)}, {});
  EXPECT_EQ(s.error, EMSGSIZE);
  // tx and rx each have their own 4096 bytes.
  std::tie(s, rounds) = play(m, {xfer(kTx, kRx, 4096)}, {std::vector<std::uint8_t>(4096, 0)});
  EXPECT_EQ(s.kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(m.stats().emsgsize, 2U);
}

TEST(SpidevModel, CompatClientPointersUseTheLow32Bits) {
  Rig r({});
  SpidevModel m(r.dev);
  // A 32-bit client's pointers with garbage above bit 31 (as a sign-extended
  // value would have): the retry must name the low 32 bits only.
  const std::uint64_t garbage = 0xFFFFFFFF00000000ULL;
  const auto cmd = static_cast<std::uint32_t>(SPI_IOC_MESSAGE(1));
  const auto array = as_bytes({xfer(garbage | kTx, garbage | kRx, 4)});
  const IoctlStep s = m.ioctl(cmd, kArg, true, array, 0);
  ASSERT_EQ(s.kind, IoctlStep::Kind::kRetry);
  ASSERT_EQ(s.in.size(), 2U);
  EXPECT_EQ(s.in[1].address, kTx);
  ASSERT_EQ(s.out.size(), 1U);
  EXPECT_EQ(s.out[0].address, kRx);
}

TEST(SpidevModel, ModeBitsAndSpeed) {
  Rig r({});
  SpidevModel m(r.dev);
  const auto wr = [&](unsigned long cmd, std::vector<std::uint8_t> v) {
    EXPECT_EQ(m.ioctl(static_cast<std::uint32_t>(cmd), kArg, false, {}, 0).kind, IoctlStep::Kind::kRetry);
    return m.ioctl(static_cast<std::uint32_t>(cmd), kArg, false, v, 0);
  };
  const auto rd = [&](unsigned long cmd, std::size_t size) {
    EXPECT_EQ(m.ioctl(static_cast<std::uint32_t>(cmd), kArg, false, {}, 0).kind, IoctlStep::Kind::kRetry);
    return m.ioctl(static_cast<std::uint32_t>(cmd), kArg, false, {}, size).data;
  };
  EXPECT_EQ(rd(SPI_IOC_RD_MODE, 1), std::vector<std::uint8_t>{0});
  EXPECT_EQ(wr(SPI_IOC_WR_MODE, {SPI_MODE_3}).kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(rd(SPI_IOC_RD_MODE, 1), std::vector<std::uint8_t>{SPI_MODE_3});
  // The front end speaks mode 0 only: in mode 3 it does not answer.
  auto [s, rounds] = play(m, {xfer(kTx, 0, 2), xfer(0, kRx, 2)}, {{0x03, 0x00}});
  EXPECT_EQ(s.data, (std::vector<std::uint8_t>{0xFF, 0xFF}));
  EXPECT_EQ(m.stats().bad_mode_transactions, 1U);
  EXPECT_EQ(wr(SPI_IOC_WR_MODE, {SPI_3WIRE}).error, EINVAL);  // not a mode of this controller
  EXPECT_EQ(m.mode(), std::uint32_t{SPI_MODE_3});                // unchanged by the refusal
  const std::uint32_t dual = SPI_TX_DUAL;
  std::vector<std::uint8_t> v(4);
  std::memcpy(v.data(), &dual, 4);
  EXPECT_EQ(wr(SPI_IOC_WR_MODE32, v).kind, IoctlStep::Kind::kReply);  // dropped with a warning, as spi_setup does
  EXPECT_EQ(rd(SPI_IOC_RD_MODE32, 4), std::vector<std::uint8_t>(4, 0));
  const std::uint32_t high_bit = 0x80000000U;
  std::memcpy(v.data(), &high_bit, 4);
  EXPECT_EQ(wr(SPI_IOC_WR_MODE32, v).error, EINVAL);  // outside spidev's mask
  EXPECT_EQ(wr(SPI_IOC_WR_BITS_PER_WORD, {16}).error, EINVAL);
  EXPECT_EQ(wr(SPI_IOC_WR_BITS_PER_WORD, {0}).kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(rd(SPI_IOC_RD_BITS_PER_WORD, 1), std::vector<std::uint8_t>{8});
  EXPECT_EQ(wr(SPI_IOC_WR_MAX_SPEED_HZ, {0, 0, 0, 0}).error, EINVAL);
  const std::uint32_t hz = 24000000;
  std::memcpy(v.data(), &hz, 4);
  EXPECT_EQ(wr(SPI_IOC_WR_MAX_SPEED_HZ, v).kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(rd(SPI_IOC_RD_MAX_SPEED_HZ, 4), v);
  EXPECT_EQ(rd(SPI_IOC_RD_LSB_FIRST, 1), std::vector<std::uint8_t>{0});
}

TEST(SpidevModel, RefusedRequests) {
  Rig r({});
  SpidevModel m(r.dev);
  EXPECT_EQ(m.ioctl(static_cast<std::uint32_t>(_IOR('T', 1, int)), kArg, false, {}, 0).error, ENOTTY);
  EXPECT_EQ(m.ioctl(static_cast<std::uint32_t>(_IOC(_IOC_WRITE, SPI_IOC_MAGIC, 0, 33)), kArg, false, {}, 0).error,
            EINVAL);
  EXPECT_EQ(m.ioctl(static_cast<std::uint32_t>(_IOC(_IOC_WRITE, SPI_IOC_MAGIC, 9, 4)), kArg, false, {}, 0).error,
            ENOTTY);
  const IoctlStep zero = m.ioctl(static_cast<std::uint32_t>(SPI_IOC_MESSAGE(0)), kArg, false, {}, 0);
  EXPECT_EQ(zero.kind, IoctlStep::Kind::kReply);
  EXPECT_EQ(zero.result, 0);
  // A transfer in 16-bit words: the controller does 8 only.
  auto x = xfer(0, kRx, 4);
  x.bits_per_word = 16;
  EXPECT_EQ(play(m, {x}, {}).first.error, EINVAL);
  std::vector<std::uint8_t> data;
  EXPECT_EQ(m.read(4097, data), -EMSGSIZE);
  EXPECT_EQ(m.read(4, data), 4);
}

}  // namespace
}  // namespace rlg::vm
