// The spidev ADC source against the fake front end: the start-up sequence,
// refusals, block accounting (lost, corrupt, spurious, counter jumps,
// index wrap), splitting, and the firmware fed through it: records equal
// an in-process run bit for bit, and a FIFO overrun is flagged as a gap in
// exactly the record period that holds it.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "rlg/hal/linux/adc_source.hpp"
#include "fakes.hpp"
#include "pipeline_setup.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/hal/run_loop.hpp"
#include "rlg/hal/sim/adc_source.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"

namespace {

using namespace rlg::hal::lnx;
namespace wire = rlg::hal::wire;
using rlg::test::FakeClock;
using rlg::test::FakeDrdyBackend;
using rlg::test::FakeFrontEnd;

/// A deterministic 14-bit stream: code of channel c at pair i.
std::int16_t code(std::uint64_t i, int c) { return static_cast<std::int16_t>(static_cast<int>((i * 7 + 3 * c) % 16000) - 8000); }

void ramp(std::uint64_t first, std::span<std::int16_t> out) {
  for (std::size_t k = 0; k < out.size() / 2; ++k) {
    out[2 * k] = code(first + k, 0);
    out[2 * k + 1] = code(first + k, 1);
  }
}

struct Rig {
  FakeClock clock;
  FakeFrontEnd fe{ramp};
  FakeDrdyBackend* be = nullptr;
  DataReady drdy;
  AdcConfig cfg;
  std::unique_ptr<SpidevAdcSource> src;

  explicit Rig(AdcConfig c = {}) : drdy(backend(this), DataReadyConfig{}, clock), cfg(c) {}
  static std::unique_ptr<GpioEdgeBackend> backend(Rig* r) {
    auto b = std::make_unique<FakeDrdyBackend>(r->fe, r->clock);
    r->be = b.get();
    return b;
  }
  void start() {
    std::string error;
    ASSERT_TRUE(drdy.open(error)) << error;
    src = std::make_unique<SpidevAdcSource>(fe, drdy, cfg);
    ASSERT_TRUE(src->start(error)) << error;
  }
  /// Read until `pairs` pairs came (or `max_reads` reads), checking the
  /// content of every piece against the stream at its stated index.
  std::vector<rlg::hal::AdcRead> read_pairs(std::uint64_t pairs, std::size_t span_pairs = 1024, bool check = true) {
    const int max_reads = 100000;
    std::vector<rlg::hal::AdcRead> out;
    std::vector<std::int16_t> buf(2 * span_pairs);
    std::uint64_t got = 0;
    for (int i = 0; i < max_reads && got < pairs; ++i) {
      const rlg::hal::AdcRead r = src->read(buf);
      if (r.pairs == 0) continue;
      for (std::uint32_t k = 0; check && k < r.pairs; ++k) {
        EXPECT_EQ(buf[2 * k], code(r.first_sample + k, 0)) << "pair " << r.first_sample + k;
        EXPECT_EQ(buf[2 * k + 1], code(r.first_sample + k, 1)) << "pair " << r.first_sample + k;
      }
      got += r.pairs;
      out.push_back(r);
    }
    return out;
  }
};

TEST(SpidevAdcSource, StartUpSequenceOfTheWireDoc) {
  Rig rig;
  rig.start();
  using T = FakeFrontEnd::Transaction;
  const std::vector<T> want = {{wire::kOpRead, wire::kRegId, 0x524C},        {wire::kOpRead, wire::kRegBits, 14},
                               {wire::kOpRead, wire::kRegRateKhz, 2000},     {wire::kOpWrite, wire::kRegWatermark, 512},
                               {wire::kOpRead, wire::kRegWatermark, 512},    {wire::kOpRead, wire::kRegFifoDepth, 4},
                               {wire::kOpWrite, wire::kRegCtrl, wire::kCtrlFifoReset},
                               {wire::kOpWrite, wire::kRegCtrl, wire::kCtrlRun}};
  ASSERT_EQ(rig.fe.log.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(rig.fe.log[i].op, want[i].op) << i;
    EXPECT_EQ(rig.fe.log[i].addr, want[i].addr) << i;
    EXPECT_EQ(rig.fe.log[i].value, want[i].value) << i;
  }
  EXPECT_TRUE(rig.fe.running());
  EXPECT_EQ(rig.src->fifo_depth(), 4) << "FIFO_DEPTH as read at start-up";
  EXPECT_EQ(rig.src->stop(), 0);
  EXPECT_FALSE(rig.fe.running());
}

std::string start_error(FakeFrontEnd& fe, AdcConfig cfg) {
  FakeClock clock;
  DataReady drdy(std::make_unique<FakeDrdyBackend>(fe, clock), DataReadyConfig{}, clock);
  SpidevAdcSource src(fe, drdy, cfg);
  std::string error;
  EXPECT_FALSE(src.start(error));
  EXPECT_FALSE(fe.running()) << "sampling must not start after a refusal";
  return error;
}

TEST(SpidevAdcSource, RefusesAFrontEndThatDoesNotMatch) {
  {
    FakeFrontEnd fe{ramp};
    fe.id = 0xFFFF;  // MISO stuck high: nothing there
    EXPECT_NE(start_error(fe, {}).find("ID register reads 0xFFFF, expected 0x524C"), std::string::npos);
  }
  {
    FakeFrontEnd fe{ramp};
    fe.bits = 16;
    EXPECT_NE(start_error(fe, {}).find("BITS = 16, the configuration 14"), std::string::npos);
  }
  {
    FakeFrontEnd fe{ramp};
    fe.rate_khz = 1000;
    EXPECT_NE(start_error(fe, {}).find("RATE_KHZ = 1000 (1000000 Hz), the configuration 2000000 Hz"), std::string::npos);
  }
  {
    FakeFrontEnd fe{ramp};  // takes at most 1016
    AdcConfig c;
    c.watermark = 2000;
    c.max_message_bytes = 65536;
    EXPECT_NE(start_error(fe, c).find("did not take WATERMARK = 2000 (reads 1016"), std::string::npos);
  }
  {
    FakeFrontEnd fe{ramp};
    AdcConfig c;
    c.watermark = 1020;  // 1 + 16 + 4080 + 2 = 4099 bytes > 4096
    EXPECT_NE(start_error(fe, c).find("outside [16, 1019]"), std::string::npos);
  }
  {
    FakeFrontEnd fe{ramp};
    fe.max_message = 2048;  // the driver's bufsiz is smaller than the configuration thinks
    EXPECT_NE(start_error(fe, {}).find("driver takes 2048"), std::string::npos);
  }
  {
    FakeFrontEnd fe{ramp};
    fe.fail_next_spi = EIO;
    EXPECT_NE(start_error(fe, {}).find("reading register ID: Input/output error"), std::string::npos);
  }
}

TEST(SpidevAdcSource, CleanStreamIsContiguous) {
  Rig rig;
  rig.start();
  const auto reads = rig.read_pairs(100 * 512);
  std::uint64_t next = 0;
  for (const auto& r : reads) {
    EXPECT_EQ(r.first_sample, next);
    EXPECT_EQ(r.pairs, 512U);
    next = r.first_sample + r.pairs;
  }
  const AdcCounters& c = rig.src->counters();
  EXPECT_EQ(c.blocks, 100U);
  EXPECT_EQ(c.pairs, 100U * 512);
  EXPECT_EQ(c.lost_blocks + c.crc_errors + c.sample_gaps + c.spurious_reads + c.index_mismatches, 0U);
  EXPECT_EQ(rig.fe.block_reads, 100U) << "one SPI block read per block";
}

TEST(SpidevAdcSource, OverrunShowsAsAGapWithItsLostBlocks) {
  Rig rig;
  rig.start();
  rig.read_pairs(10 * 512);
  rig.fe.drop_next_blocks = 3;
  const auto reads = rig.read_pairs(10 * 512);
  ASSERT_FALSE(reads.empty());
  // The first block after the overrun starts 3 blocks later than expected.
  EXPECT_EQ(reads.front().first_sample, (10U + 3U) * 512U);
  for (std::size_t i = 1; i < reads.size(); ++i) EXPECT_EQ(reads[i].first_sample, reads[i - 1].first_sample + 512);
  const AdcCounters& c = rig.src->counters();
  EXPECT_EQ(c.lost_blocks, 3U);
  EXPECT_EQ(c.overrun_flags, 1U);
  EXPECT_EQ(c.sample_gaps, 1U);
  EXPECT_EQ(c.crc_errors, 0U);
}

TEST(SpidevAdcSource, HostFallingBehindOverflowsTheFifo) {
  // The host does not read for 7 block periods; the FIFO holds 4 blocks:
  // 3 are lost. The 4 buffered come out back to back on the DRDY level
  // (no edges between them), then the gap.
  Rig rig;
  rig.start();
  for (int i = 0; i < 7; ++i) rig.fe.produce();
  const auto reads = rig.read_pairs(5 * 512);
  ASSERT_EQ(reads.size(), 5U);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(reads[static_cast<std::size_t>(i)].first_sample, static_cast<std::uint64_t>(i) * 512);
  EXPECT_EQ(reads[4].first_sample, 7U * 512);
  EXPECT_EQ(rig.src->counters().lost_blocks, 3U);
  EXPECT_GE(rig.drdy.counters().level_ready, 3U);
}

TEST(SpidevAdcSource, CorruptFrameIsDiscardedAndCountedAsLost) {
  Rig rig;
  rig.start();
  rig.read_pairs(5 * 512);
  rig.fe.corrupt_next = true;
  const auto reads = rig.read_pairs(5 * 512);
  EXPECT_EQ(reads.front().first_sample, 6U * 512) << "block 5 was corrupt";
  const AdcCounters& c = rig.src->counters();
  EXPECT_EQ(c.crc_errors, 1U);
  EXPECT_EQ(c.lost_blocks, 1U) << "the corrupt block is a lost block";
  EXPECT_EQ(c.sample_gaps, 1U);
  EXPECT_NE(rig.src->last_error().find("CRC-16 mismatch"), std::string::npos);
}

TEST(SpidevAdcSource, CounterJumpWithoutLossAndBadIndexAreFlagged) {
  Rig rig;
  rig.start();
  rig.read_pairs(3 * 512);
  rig.fe.skip_counter_next = true;  // counter +2, index continuous: a front-end inconsistency
  rig.read_pairs(2 * 512);
  EXPECT_EQ(rig.src->counters().lost_blocks, 2U);
  EXPECT_GE(rig.src->counters().index_mismatches, 1U);
  const std::uint64_t mism = rig.src->counters().index_mismatches;
  Rig rig2;
  rig2.start();
  rig2.read_pairs(3 * 512);
  rig2.fe.bad_index_next = true;  // the header says one pair later than the data is
  const auto reads = rig2.read_pairs(512, 1024, false);
  EXPECT_EQ(reads.back().first_sample, 3U * 512 + 1);
  EXPECT_EQ(rig2.src->counters().sample_gaps, 1U);
  EXPECT_EQ(rig2.src->counters().index_mismatches, 1U);
  EXPECT_GE(mism, 1U);
}

TEST(SpidevAdcSource, SpuriousReadAndNotRunningAreCountedNotPassedOn) {
  Rig rig;
  rig.start();
  rig.be->spurious_edges = 1;  // a DRDY edge with no block behind it
  std::vector<std::int16_t> buf(2048);
  const rlg::hal::AdcRead r = rig.src->read(buf);
  EXPECT_EQ(r.pairs, 0U);
  EXPECT_EQ(rig.src->last_event(), AdcEvent::Empty);
  EXPECT_EQ(rig.src->counters().spurious_reads, 1U);
  rig.read_pairs(512);
  EXPECT_EQ(rig.src->counters().blocks, 1U);
  // Sampling stopped (CTRL = 0): NOT_RUNNING frames, no data, not spurious.
  ASSERT_EQ(rig.src->stop(), 0);
  rig.be->spurious_edges = 2;
  for (int i = 0; i < 2; ++i) EXPECT_EQ(rig.src->read(buf).pairs, 0U);
  EXPECT_EQ(rig.src->counters().not_running, 2U);
  EXPECT_EQ(rig.src->counters().spurious_reads, 1U);
}

TEST(SpidevAdcSource, SpiErrorIsCountedAndTheStreamGoesOn) {
  Rig rig;
  rig.start();
  rig.read_pairs(512);
  rig.fe.produce();
  rig.fe.fail_next_spi = EIO;
  std::vector<std::int16_t> buf(2048);
  EXPECT_EQ(rig.src->read(buf).pairs, 0U);
  EXPECT_EQ(rig.src->last_event(), AdcEvent::SpiError);
  EXPECT_EQ(rig.src->counters().spi_errors, 1U);
  // The block stayed in the FIFO (the message failed before it was read).
  const auto reads = rig.read_pairs(512);
  EXPECT_EQ(reads.front().first_sample, 512U);
}

TEST(SpidevAdcSource, TimeoutIsTenBlockPeriods) {
  AdcConfig c;
  Rig rig(c);
  rig.fe.total_pairs = 512;
  rig.start();
  rig.read_pairs(512);
  const auto t0 = rig.clock.now();
  std::vector<std::int16_t> buf(2048);
  EXPECT_EQ(rig.src->read(buf).pairs, 0U);
  EXPECT_EQ(rig.src->last_event(), AdcEvent::Timeout);
  EXPECT_EQ(rig.clock.now() - t0, std::chrono::microseconds(2560)) << "10 x 512 pairs at 2 MHz";
  EXPECT_EQ(rig.src->counters().drdy_timeouts, 1U);
}

TEST(SpidevAdcSource, BlocksLongerThanTheFirmwareTakesAreSplit) {
  AdcConfig c;
  c.watermark = 2000;
  c.max_message_bytes = 16384;  // spidev.bufsiz=16384
  Rig rig(c);
  rig.fe.watermark_max = 4000;
  rig.start();
  const auto reads = rig.read_pairs(3 * 2000, 4096);
  ASSERT_EQ(reads.size(), 6U);
  for (std::size_t i = 0; i < reads.size(); ++i) {
    EXPECT_EQ(reads[i].pairs, i % 2 == 0 ? 1024U : 976U) << i;
    EXPECT_EQ(reads[i].first_sample, (i / 2) * 2000 + (i % 2) * 1024) << i;
  }
  EXPECT_EQ(rig.src->counters().blocks, 3U);
  EXPECT_EQ(rig.src->counters().pieces, 6U);
  // A caller with a smaller buffer gets smaller pieces.
  Rig small;
  small.start();
  const auto pieces = small.read_pairs(2 * 512, 300);
  ASSERT_EQ(pieces.size(), 4U);
  EXPECT_EQ(pieces[0].pairs, 300U);
  EXPECT_EQ(pieces[1].pairs, 212U);
  EXPECT_EQ(pieces[1].first_sample, 300U);
  EXPECT_EQ(pieces[2].first_sample, 512U);
}

TEST(SpidevAdcSource, SampleIndexUnwrapsPast32Bits) {
  Rig rig;
  rig.start();
  // 20 blocks before the 32-bit index wraps (a front end up for ~35 min).
  const std::uint64_t start = (1ULL << 32) - 20 * 512;
  rig.fe.sample_index = start;
  rig.fe.frame_counter = static_cast<std::uint32_t>(start / 512);
  const auto reads = rig.read_pairs(40 * 512);
  ASSERT_EQ(reads.size(), 40U);
  EXPECT_EQ(reads.front().first_sample, start);
  EXPECT_EQ(reads.back().first_sample, start + 39 * 512);
  EXPECT_GT(reads.back().first_sample, 1ULL << 32);
  EXPECT_EQ(rig.src->counters().sample_gaps, 0U);
  EXPECT_EQ(rig.src->counters().index_mismatches, 0U);
}

// ---- the firmware through the source ----

rlg::sim::Scenario paper(double seconds) {
  std::filesystem::path base;
  nlohmann::json doc = rlg::sim::scenario_document("paper", &base);
  doc["duration_s"] = seconds;
  return rlg::sim::parse_scenario(doc, base);
}

rlg::fw::PipelineConfig config_for(const rlg::sim::Scenario& s) {
  rlg::host::FirmwareSettings fs = rlg::host::settings_for(s.sample_rate_hz, s.adc_bits, s.dither_frequency_hz);
  fs.output_rate_hz = 100;
  return rlg::host::pipeline_config(fs);
}

struct Records {
  std::vector<rlg::fw::OutputRecord> v;
  static void add(void* ctx, const rlg::fw::OutputRecord& r) { static_cast<Records*>(ctx)->v.push_back(r); }
};

std::vector<rlg::fw::OutputRecord> run_direct(const rlg::sim::Scenario& s) {
  rlg::hal::SimAdcSource src(s);
  Records rec;
  auto st = std::make_unique<rlg::fw::PipelineState>();
  EXPECT_EQ(rlg::fw::pipeline_init(*st, config_for(s), rlg::fw::RecordSink{&Records::add, &rec}), rlg::fw::Status::Ok);
  std::vector<std::int16_t> buf(2 * rlg::fw::kMaxBlockSamples);
  EXPECT_EQ(rlg::hal::run_blocks(src, *st, buf).status, rlg::fw::Status::Ok);
  return rec.v;
}

/// The firmware fed by the simulator through the fake front end and the
/// spidev source; `fault` runs before every read.
std::vector<rlg::fw::OutputRecord> run_through_source(const rlg::sim::Scenario& s, std::uint32_t watermark,
                                                      const std::function<void(FakeFrontEnd&, std::uint64_t)>& fault,
                                                      AdcCounters* counters = nullptr) {
  rlg::sim::Simulator sim(s);
  FakeClock clock;
  FakeFrontEnd fe([&](std::uint64_t, std::span<std::int16_t> out) { sim.generate(out); });
  fe.total_pairs = static_cast<std::uint64_t>(sim.total_samples());
  DataReady drdy(std::make_unique<FakeDrdyBackend>(fe, clock), DataReadyConfig{}, clock);
  std::string error;
  EXPECT_TRUE(drdy.open(error));
  AdcConfig c;
  c.watermark = watermark;
  c.bits = s.adc_bits;
  SpidevAdcSource src(fe, drdy, c);
  EXPECT_TRUE(src.start(error)) << error;
  Records rec;
  auto st = std::make_unique<rlg::fw::PipelineState>();
  EXPECT_EQ(rlg::fw::pipeline_init(*st, config_for(s), rlg::fw::RecordSink{&Records::add, &rec}), rlg::fw::Status::Ok);
  std::vector<std::int16_t> buf(2 * rlg::fw::kMaxBlockSamples);
  // The fault runs before every read: the first one here, the others between blocks.
  std::uint64_t reads = 0;
  if (fault) fault(fe, reads);
  const rlg::hal::RunEnd e = rlg::hal::run_blocks(src, *st, buf, [&](const rlg::hal::AdcRead& r) {
    if (r.pairs == 0 && src.last_event() == AdcEvent::Timeout && fe.exhausted() && fe.queued() == 0) return false;
    if (fault) fault(fe, ++reads);
    return true;
  });
  EXPECT_EQ(e.status, rlg::fw::Status::Ok);
  if (counters) *counters = src.counters();
  return rec.v;
}

bool same(const rlg::fw::OutputRecord& a, const rlg::fw::OutputRecord& b) {
  return a.sequence == b.sequence && a.end_sample == b.end_sample && a.x_q24 == b.x_q24 && a.y_q16 == b.y_q16 &&
         a.z_q16 == b.z_q16 && a.g_q24 == b.g_q24 && a.status == b.status && a.crossings == b.crossings;
}

TEST(SpidevAdcSourceWithFirmware, RecordsEqualAnInProcessRunBitForBit) {
  const rlg::sim::Scenario s = paper(1.5);
  const auto direct = run_direct(s);
  ASSERT_GE(direct.size(), 140U);
  for (const std::uint32_t wm : {512U, 1016U, 37U}) {
    AdcCounters c;
    const auto via = run_through_source(s, wm, nullptr, &c);
    ASSERT_EQ(via.size(), direct.size()) << "watermark " << wm;
    for (std::size_t i = 0; i < direct.size(); ++i) ASSERT_TRUE(same(via[i], direct[i])) << "watermark " << wm << ", record " << i;
    EXPECT_EQ(c.lost_blocks + c.crc_errors + c.sample_gaps, 0U);
  }
}

TEST(SpidevAdcSourceWithFirmware, OverrunIsFlaggedInItsRecordPeriodOnly) {
  const rlg::sim::Scenario s = paper(1.5);
  const auto direct = run_direct(s);
  // Lose 2 blocks of 512 after about 1.0 s (read 3906).
  AdcCounters c;
  const auto via = run_through_source(s, 512, [](FakeFrontEnd& fe, std::uint64_t reads) {
    if (reads == 3906) fe.drop_next_blocks = 2;
  }, &c);
  EXPECT_EQ(c.lost_blocks, 2U);
  ASSERT_EQ(via.size(), direct.size()) << "the record sequence goes on";
  int flagged = 0;
  for (std::size_t i = 0; i < via.size(); ++i) {
    EXPECT_EQ(via[i].sequence, direct[i].sequence);
    if (via[i].status & rlg::fw::status_bits::kSampleGap) {
      ++flagged;
      // The missing samples [gap_first, gap_end) overlap this record's
      // period (20,000 samples at 100 Hz).
      const std::uint64_t gap_first = 3906ULL * 512, gap_end = 3908ULL * 512;
      EXPECT_LE(via[i].end_sample - 20000, gap_end) << i;
      EXPECT_GE(via[i].end_sample, gap_first) << i;
    } else if (via[i].end_sample < 3906ULL * 512) {
      EXPECT_TRUE(same(via[i], direct[i])) << "before the gap nothing differs, record " << i;
    }
  }
  EXPECT_GE(flagged, 1);
  EXPECT_LE(flagged, 2) << "only the period(s) holding the gap";
}

}  // namespace
