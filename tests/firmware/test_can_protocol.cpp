// The CAN protocol: CRC-8/AUTOSAR, record frames round trip (the 32-bit
// status and sequence), saturation, the protocol version, command parsing
// and refusals, candump lines.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>

#include "rlg/fw/can_protocol.hpp"
#include "record_expect.hpp"

using namespace rlg::fw;
using namespace rlg::fw::can;

namespace {

OutputRecord random_record(std::mt19937_64& rng, std::uint32_t seq) {
  std::uniform_int_distribution<std::int64_t> v48(-(std::int64_t{1} << 47), (std::int64_t{1} << 47) - 1);
  OutputRecord r{};
  r.sequence = seq;
  r.end_sample = (rng() >> 20) & 0xFFFF'FFFF'FFFFULL;
  r.x_q24 = v48(rng);
  r.y_q16 = v48(rng);
  r.z_q16 = v48(rng);
  r.g_q24 = v48(rng);
  r.status = static_cast<std::uint32_t>(rng()) & ~kStatusCanSaturated;  // every bit but the bus's own
  r.crossings = static_cast<std::uint32_t>(rng() % 1500);
  return r;
}

}  // namespace

TEST(Crc8Autosar, CheckValueAndFrameCoverage) {
  const char* check = "123456789";
  EXPECT_EQ(crc8_autosar(reinterpret_cast<const std::uint8_t*>(check), 9), 0xDF);
  // CRC-8/AUTOSAR of an empty message is 0x00 (init 0xFF xor 0xFF).
  EXPECT_EQ(crc8_autosar(nullptr, 0), 0x00);
  // The identifier is covered: the same data under another id fails.
  Frame f;
  f.id = kIdG;
  f.len = 8;
  seal(f, 7);
  EXPECT_TRUE(crc_ok(f));
  f.id = kIdX;
  EXPECT_FALSE(crc_ok(f));
}

TEST(RecordFrames, ClassicRoundTripBitExact) {
  std::mt19937_64 rng(5);
  RecordAssembler a;
  for (std::uint32_t seq = 0; seq < 2000; ++seq) {
    const OutputRecord r = random_record(rng, seq);
    Frame frames[kMaxFramesPerRecord];
    ASSERT_EQ(pack_record(r, FrameFormat::Classic, frames), 7u);
    OutputRecord got{};
    for (int i = 0; i < 7; ++i) {
      EXPECT_EQ(frames[i].len, 8);
      EXPECT_EQ(frames[i].data[6], seq & 0xFF) << "counter byte";
      const FeedResult res = feed(a, frames[i], got);
      EXPECT_EQ(res, i == 6 ? FeedResult::Complete : FeedResult::Pending);
    }
    rlg::test::expect_same_record(got, r);
  }
  EXPECT_EQ(a.crc_errors, 0u);
  EXPECT_EQ(a.incomplete, 0u);
}

TEST(RecordFrames, FdRoundTripFullInt64) {
  std::mt19937_64 rng(9);
  RecordAssembler a;
  for (std::uint32_t i = 0; i < 1000; ++i) {
    OutputRecord r = random_record(rng, static_cast<std::uint32_t>(rng()));
    r.x_q24 = static_cast<std::int64_t>(rng());
    r.g_q24 = static_cast<std::int64_t>(rng());
    Frame f[kMaxFramesPerRecord];
    ASSERT_EQ(pack_record(r, FrameFormat::Fd, f), 1u);
    EXPECT_EQ(f[0].len, 64);
    EXPECT_EQ(f[0].data[48], kProtocolVersion);
    EXPECT_TRUE(f[0].flags & kFlagFd);
    OutputRecord got{};
    ASSERT_EQ(feed(a, f[0], got), FeedResult::Complete);
    rlg::test::expect_same_record(got, r);
  }
}

TEST(RecordFrames, Int48SaturatesAndSaysSo) {
  OutputRecord r{};
  r.x_q24 = std::int64_t{1} << 50;
  r.g_q24 = -(std::int64_t{1} << 49);
  r.status = 0x3;
  Frame f[kMaxFramesPerRecord];
  pack_record(r, FrameFormat::Classic, f);
  RecordAssembler a;
  OutputRecord got{};
  for (int i = 0; i < 7; ++i) feed(a, f[i], got);
  EXPECT_EQ(got.x_q24, (std::int64_t{1} << 47) - 1);
  EXPECT_EQ(got.g_q24, -(std::int64_t{1} << 47));
  EXPECT_EQ(got.status, 0x3u | kStatusCanSaturated);
}

TEST(RecordFrames, EverySingleBitErrorIsCaught) {
  std::mt19937_64 rng(1);
  const OutputRecord r = random_record(rng, 77);
  Frame f[kMaxFramesPerRecord];
  pack_record(r, FrameFormat::Classic, f);
  int caught = 0, total = 0;
  for (int k = 0; k < 7; ++k) {
    for (int bit = 0; bit < 64; ++bit) {
      Frame bad = f[k];
      bad.data[bit / 8] ^= static_cast<std::uint8_t>(1U << (bit % 8));
      RecordAssembler a;
      OutputRecord got{};
      ++total;
      if (feed(a, bad, got) == FeedResult::BadCrc) ++caught;
      EXPECT_EQ(a.crc_errors, 1u);
    }
  }
  EXPECT_EQ(caught, total);
}

TEST(RecordFrames, TheFull32BitSequenceTravelsInAnyOrder) {
  // No unwrapping: classic frames carry all 32 bits (counter + SequenceHigh),
  // so sequences far apart, around 2^24 and at 2^32 - 1, come back exact.
  RecordAssembler a;
  std::mt19937_64 rng(3);
  const std::uint32_t sequences[] = {0xFFFF'FFFFU, (1U << 24) - 1, 1U << 24, 5, 0x8000'0000U, (1U << 24) + 0x1234};
  for (std::uint32_t seq : sequences) {
    const OutputRecord r = random_record(rng, seq);
    Frame f[kMaxFramesPerRecord];
    pack_record(r, FrameFormat::Classic, f);
    OutputRecord got{};
    for (int i = 0; i < 7; ++i) feed(a, f[i], got);
    EXPECT_EQ(got.sequence, seq);
  }
}

TEST(RecordFrames, ARecordOfAnotherVersionIsRefusedWholeAndCounted) {
  std::mt19937_64 rng(8);
  const OutputRecord r = random_record(rng, 300), next = random_record(rng, 301);
  for (const FrameFormat format : {FrameFormat::Classic, FrameFormat::Fd}) {
    Frame f[kMaxFramesPerRecord], g[kMaxFramesPerRecord];
    const std::uint32_t n = pack_record(r, format, f);
    pack_record(next, format, g);
    // Version 3: the byte after the sequence (classic) or byte 48 (FD), resealed so only the version is wrong.
    Frame& versioned = f[n - 1];
    versioned.data[format == FrameFormat::Fd ? 48 : 3] = 3;
    seal(versioned, versioned.data[versioned.len - 2]);
    RecordAssembler a;
    OutputRecord got{};
    got.sequence = 12345;
    for (std::uint32_t i = 0; i + 1 < n; ++i) EXPECT_EQ(feed(a, f[i], got), FeedResult::Pending);
    EXPECT_EQ(feed(a, f[n - 1], got), FeedResult::UnknownVersion);
    EXPECT_EQ(got.sequence, 12345u) << "nothing of it decoded";
    EXPECT_EQ(a.unknown_version, 1u);
    EXPECT_EQ(a.last_unknown_version, 3);
    EXPECT_EQ(a.incomplete, 0u) << "refused, not incomplete";
    FeedResult last = FeedResult::NotRecord;
    for (std::uint32_t i = 0; i < n; ++i) last = feed(a, g[i], got);
    EXPECT_EQ(last, FeedResult::Complete) << "the next record of this version decodes";
    rlg::test::expect_same_record(got, next);
  }
}

TEST(RecordFrames, MissingFrameAbandonsTheRecord) {
  std::mt19937_64 rng(4);
  RecordAssembler a;
  OutputRecord got{};
  const OutputRecord r0 = random_record(rng, 10), r1 = random_record(rng, 11);
  Frame f0[kMaxFramesPerRecord], f1[kMaxFramesPerRecord];
  pack_record(r0, FrameFormat::Classic, f0);
  pack_record(r1, FrameFormat::Classic, f1);
  for (int i = 0; i < 7; ++i) {
    if (i != 3) {
      EXPECT_NE(feed(a, f0[i], got), FeedResult::Complete);
    }
  }
  int complete = 0;
  for (int i = 0; i < 7; ++i) complete += feed(a, f1[i], got) == FeedResult::Complete;
  EXPECT_EQ(complete, 1);
  EXPECT_EQ(a.incomplete, 1u);
  rlg::test::expect_same_record(got, r1);
}

TEST(Commands, RoundTripOfEveryOpcode) {
  Command c;
  c.counter = 42;
  c.opcode = Opcode::SetA;
  c.value_q40 = -123456789;
  ParseResult p = parse_command(make_command(c));
  ASSERT_TRUE(p.for_us);
  EXPECT_EQ(p.refusal, Refusal::None);
  EXPECT_EQ(p.command.value_q40, -123456789);
  EXPECT_EQ(p.command.counter, 42);
  c.opcode = Opcode::StartCalibration;
  c.sub_records = 300;
  c.sub_windows = 4;
  p = parse_command(make_command(c));
  EXPECT_EQ(p.refusal, Refusal::None);
  EXPECT_EQ(p.command.sub_records, 300);
  EXPECT_EQ(p.command.sub_windows, 4);
  c.sub_records = 0;
  c.sub_windows = 0;
  p = parse_command(make_command(c));
  EXPECT_EQ(p.command.sub_records, 75) << "0 means the default";
  EXPECT_EQ(p.command.sub_windows, 8);
  for (Opcode o : {Opcode::StopCalibration, Opcode::Reset, Opcode::QueryStatus}) {
    c.opcode = o;
    EXPECT_EQ(parse_command(make_command(c)).refusal, Refusal::None);
  }
  c.opcode = Opcode::ApplyAb;
  c.flag = 1;
  EXPECT_EQ(parse_command(make_command(c)).command.flag, 1);
}

TEST(Commands, RefusalsNameTheReason) {
  Command c;
  c.opcode = Opcode::SetB;
  c.value_q40 = 1000;
  Frame good = make_command(c);

  Frame f = good;
  f.data[3] ^= 0x10;
  EXPECT_EQ(parse_command(f).refusal, Refusal::BadCrc);

  f = good;
  f.len = 7;
  EXPECT_EQ(parse_command(f).refusal, Refusal::BadLength);

  f = good;
  f.flags = kFlagFd;
  EXPECT_EQ(parse_command(f).refusal, Refusal::BadFormat);

  f = good;
  f.id = 0x145;
  seal(f, 1);
  const ParseResult unknown_id = parse_command(f);
  EXPECT_TRUE(unknown_id.for_us);
  EXPECT_EQ(unknown_id.refusal, Refusal::UnknownId);

  f = good;
  f.data[0] = 0x33;
  seal(f, 1);
  EXPECT_EQ(parse_command(f).refusal, Refusal::UnknownOpcode);

  c.value_q40 = 2'199'023'256LL;  // just beyond 2e-3 * 2^40
  const ParseResult big = parse_command(make_command(c));
  EXPECT_EQ(big.refusal, Refusal::ValueOutOfRange);
  EXPECT_EQ(big.detail, 2u) << "field b";
  c.value_q40 = 2'199'023'255LL;
  EXPECT_EQ(parse_command(make_command(c)).refusal, Refusal::None);

  c = Command{};
  c.opcode = Opcode::StartCalibration;
  c.sub_windows = 17;
  EXPECT_EQ(parse_command(make_command(c)).refusal, Refusal::ValueOutOfRange);
  c.sub_windows = 8;
  c.sub_records = 1;
  EXPECT_EQ(parse_command(make_command(c)).refusal, Refusal::ValueOutOfRange);

  c = Command{};
  c.opcode = Opcode::Reset;
  f = make_command(c);
  f.data[1] = 0x00;  // no reset key
  seal(f, 0);
  EXPECT_EQ(parse_command(f).refusal, Refusal::ValueOutOfRange);

  c.opcode = Opcode::QueryStatus;
  f = make_command(c);
  f.data[4] = 1;  // reserved byte
  seal(f, 0);
  EXPECT_EQ(parse_command(f).refusal, Refusal::BadFormat);

  // Not ours: record ids, the ACK id, extended ids.
  f = good;
  f.id = kIdG;
  EXPECT_FALSE(parse_command(f).for_us);
  f.id = kIdAck;
  EXPECT_FALSE(parse_command(f).for_us);
  f = good;
  f.flags = kFlagEff;
  EXPECT_FALSE(parse_command(f).for_us);
  for (int r = 0; r <= 8; ++r) EXPECT_GT(std::strlen(refusal_text(static_cast<Refusal>(r))), 5u);
}

TEST(Ack, PackUnpack) {
  const Frame f = make_ack(0x03, Refusal::NotStaged, 2, 9);
  Ack a;
  ASSERT_TRUE(unpack_ack(f, a));
  EXPECT_EQ(a.opcode, 0x03);
  EXPECT_EQ(a.result, Refusal::NotStaged);
  EXPECT_EQ(a.detail, 2u);
  EXPECT_EQ(a.counter, 9);
  Frame bad = f;
  bad.data[2] ^= 1;
  EXPECT_FALSE(unpack_ack(bad, a));
}

TEST(Candump, LinesAsCandumpWritesThem) {
  Frame f;
  f.id = 0x110;
  f.len = 8;
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(0x10 * i + i);
  char buf[200];
  std::size_t n = format_candump_line(f, 1'436'509'053'650'713ULL, "vcan0", buf, sizeof buf);
  EXPECT_EQ(std::string(buf, n), "(1436509053.650713) vcan0 110#0011223344556677");
  f.flags = kFlagFd | kFlagBrs;
  f.len = 12;
  n = format_candump_line(f, 5, "can1", buf, sizeof buf);
  EXPECT_EQ(std::string(buf, n), "(0.000005) can1 110##1001122334455667700000000");
  f.flags = kFlagEff;
  f.id = 0x1ABCDEF;
  f.len = 1;
  n = format_candump_line(f, 0, "c", buf, sizeof buf);
  EXPECT_EQ(std::string(buf, n), "(0.000000) c 01ABCDEF#00");
  EXPECT_EQ(format_candump_line(f, 0, "c", buf, 10), 0u) << "too small a buffer is refused";
}
