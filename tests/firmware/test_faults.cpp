// Each fault condition is provoked in the simulator and shows up in the
// status word, with no crash and no lost record (sequence numbers continuous).
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "fw_sim_harness.hpp"
#include "rlg/sim/scenario.hpp"

using namespace rlg;
namespace sb = rlg::fw::status_bits;

namespace {

sim::Scenario paper(double d) {
  sim::Scenario s = sim::load_scenario("paper");
  s.duration_s = d;
  return s;
}

/// Records are numbered 0, 1, 2, ... and there are at least `min_count`.
void expect_continuous(const std::vector<fw::OutputRecord>& r, std::size_t min_count) {
  ASSERT_GE(r.size(), min_count);
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].sequence, i);
    if (i > 0) {
      EXPECT_EQ(r[i].end_sample, r[i - 1].end_sample + 2000000u);
    }
  }
}

std::uint32_t all_status(const std::vector<fw::OutputRecord>& r, std::size_t from = 1) {
  std::uint32_t s = 0;
  for (std::size_t i = from; i < r.size(); ++i) s |= r[i].status;
  return s;
}

}  // namespace

TEST(Faults, CleanRunHasNoFlags) {
  const sim::Scenario s = paper(6);
  const auto h = test::run_firmware(s, test::config_for(s));
  expect_continuous(h.records, 4);
  for (const auto& r : h.records) EXPECT_EQ(r.status, 0u) << r.sequence;
}

TEST(Faults, AdcClippingIsFlagged) {
  sim::Scenario s = paper(6);
  s.ch1.amplitude_v = 1.15;  // beyond the +-1 V range
  const auto h = test::run_firmware(s, test::config_for(s));
  expect_continuous(h.records, 4);
  for (const auto& r : h.records) EXPECT_TRUE(r.status & sb::kAdcClip) << r.sequence;
}

TEST(Faults, LostPhotodiodeSignalIsFlagged) {
  sim::Scenario s = paper(6);
  s.ch2.amplitude_v = 0.0;
  const auto h = test::run_firmware(s, test::config_for(s));
  expect_continuous(h.records, 3);
  const std::uint32_t st = all_status(h.records, 0);
  EXPECT_TRUE(st & sb::kSignalLossCh2);
  EXPECT_FALSE(st & sb::kSignalLossCh1);
  EXPECT_TRUE(st & sb::kFrontEndNotReady);
}

TEST(Faults, StoppedDitherIsFlaggedAndRecordsContinue) {
  sim::Scenario s = paper(6);
  s.dither_peak_beat_hz = 0.0;
  s.noise_injection_percent = 0.0;
  const auto h = test::run_firmware(s, test::config_for(s));
  expect_continuous(h.records, 3);
  for (const auto& r : h.records) {
    EXPECT_TRUE(r.status & sb::kDitherStopped) << r.sequence;
    EXPECT_TRUE(r.status & sb::kNoTurnaroundSync) << r.sequence;
    EXPECT_FALSE(r.status & sb::kAboveDitherBias) << r.sequence;
  }
}

TEST(Faults, InputAboveTheDitherBiasIsFlagged) {
  sim::Scenario s = paper(6);
  s.input_kind = sim::InputKind::Constant;
  s.constant_rate_deg_per_h = sim::rad_per_s_to_deg_per_h(1.3 * 150e3 / sim::derive(s).scale_factor_fringes_per_rad);
  const auto h = test::run_firmware(s, test::config_for(s));
  expect_continuous(h.records, 3);
  for (const auto& r : h.records) {
    EXPECT_TRUE(r.status & sb::kAboveDitherBias) << r.sequence;
    EXPECT_FALSE(r.status & sb::kDitherStopped) << r.sequence;
  }
  // Even so the counter follows the input: 1.3 x 150 kHz of beat is 780,000 counts per second.
  for (const auto& r : h.records) EXPECT_NEAR(r.x_q24 / 16777216.0, 4 * 1.3 * 150e3, 2e3) << r.sequence;
}

namespace {

/// The simulator's stream in blocks of 1000 pairs, with one block lost and
/// one delivered twice (what a front end's overrun and a driver's retry do).
class FaultySource {
 public:
  FaultySource(const sim::Scenario& s, std::uint64_t lost_at, std::uint64_t repeat_at)
      : sim_(s), lost_at_(lost_at), repeat_at_(repeat_at) {}
  hal::AdcRead read(std::span<std::int16_t> buf) {
    hal::AdcRead r;
    if (repeat_pending_) {  // the same block again
      repeat_pending_ = false;
      for (std::size_t i = 0; i < 2000; ++i) buf[i] = last_[i];
      r.pairs = 1000;
      r.first_sample = n_ - 1000;
      r.end = n_ >= kEnd;
      return r;
    }
    sim_.generate(buf.first(2000));
    if (n_ == lost_at_) {  // this block is lost: the next one arrives in its place
      n_ += 1000;
      sim_.generate(buf.first(2000));
    }
    for (std::size_t i = 0; i < 2000; ++i) last_[i] = buf[i];
    r.pairs = 1000;
    r.first_sample = n_;
    repeat_pending_ = n_ == repeat_at_;
    n_ += 1000;
    r.end = n_ >= kEnd && !repeat_pending_;
    return r;
  }
  double sample_rate_hz() const { return sim_.scenario().sample_rate_hz; }
  int bits() const { return sim_.scenario().adc_bits; }
  std::int64_t total_pairs() const { return -1; }

 private:
  static constexpr std::uint64_t kEnd = 14'000'000;
  sim::Simulator sim_;
  std::uint64_t lost_at_, repeat_at_, n_ = 0;
  bool repeat_pending_ = false;
  std::int16_t last_[2000]{};
};
static_assert(hal::AdcSource<FaultySource>);

}  // namespace

TEST(Faults, MissingAndRepeatedBlocksAreFlaggedInTheirRecordOnly) {
  const sim::Scenario s = paper(7);
  auto st = std::make_unique<fw::PipelineState>();
  std::vector<fw::OutputRecord> recs;
  ASSERT_EQ(fw::pipeline_init(*st, test::config_for(s), fw::RecordSink{[](void* c, const fw::OutputRecord& r) {
              static_cast<std::vector<fw::OutputRecord>*>(c)->push_back(r);
            }, &recs}), fw::Status::Ok);
  const std::uint64_t gap_at = 2'500'000, repeat_at = 4'500'000;
  FaultySource src(s, gap_at, repeat_at);
  std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
  const hal::RunEnd e = hal::run_blocks(src, *st, buf);
  ASSERT_EQ(e.status, fw::Status::Ok);
  EXPECT_EQ(e.pairs, 14'000'000u - 1000u + 1000u);  // one block lost, one delivered twice
  expect_continuous(recs, 5);
  for (const auto& r : recs) {
    const bool gap_here = (r.end_sample > gap_at && r.end_sample - 2'000'000 <= gap_at) ||
                          (r.end_sample > repeat_at && r.end_sample - 2'000'000 <= repeat_at);
    EXPECT_EQ((r.status & sb::kSampleGap) != 0, gap_here) << r.sequence;
  }
}

namespace {

/// The simulator's stream in 1000-pair blocks with the samples [a, b) lost.
class GapSource {
 public:
  GapSource(const sim::Scenario& s, std::uint64_t a, std::uint64_t b)
      : sim_(s), a_(a), b_(b), end_(static_cast<std::uint64_t>(sim_.total_samples())) {}
  hal::AdcRead read(std::span<std::int16_t> buf) {
    for (;;) {
      hal::AdcRead r;
      r.first_sample = n_;
      r.pairs = 1000;
      sim_.generate(buf.first(2000));
      n_ += 1000;
      r.end = n_ >= end_;
      if (r.first_sample >= a_ && r.first_sample < b_ && !r.end) continue;  // lost
      return r;
    }
  }
  double sample_rate_hz() const { return sim_.scenario().sample_rate_hz; }
  int bits() const { return sim_.scenario().adc_bits; }
  std::int64_t total_pairs() const { return -1; }

 private:
  sim::Simulator sim_;
  std::uint64_t a_, b_, end_, n_ = 0;
};
static_assert(hal::AdcSource<GapSource>);

/// Run with [a, b) lost; every record whose period [end - P, end) meets
/// [a, b] (the missing samples and the one the stream resumes at) carries
/// sample_gap, and no other.
void expect_gap_flags(std::uint64_t a, std::uint64_t b, int want_flagged) {
  const sim::Scenario s = paper(6);
  auto st = std::make_unique<fw::PipelineState>();
  std::vector<fw::OutputRecord> recs;
  ASSERT_EQ(fw::pipeline_init(*st, test::config_for(s), fw::RecordSink{[](void* c, const fw::OutputRecord& r) {
              static_cast<std::vector<fw::OutputRecord>*>(c)->push_back(r);
            }, &recs}), fw::Status::Ok);
  GapSource src(s, a, b);
  std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
  ASSERT_EQ(hal::run_blocks(src, *st, buf).status, fw::Status::Ok);
  ASSERT_GE(recs.size(), 4u);
  int flagged = 0;
  for (const auto& r : recs) {
    const std::uint64_t S = r.end_sample - 2'000'000, E = r.end_sample;
    const bool spans = a < E && b >= S;
    const bool has = (r.status & sb::kSampleGap) != 0;
    flagged += has;
    EXPECT_EQ(has, spans) << "record " << r.sequence << " samples " << S << ".." << E;
  }
  EXPECT_EQ(flagged, want_flagged);
}

}  // namespace

TEST(Faults, GapEndingOnAPeriodBoundaryFlagsThePeriodItEmptiesAndTheOneItResumesIn) {
  // 2 blocks lost just before the 4,000,000 boundary: the period [2M, 4M)
  // misses them, the counter restarts in [4M, 6M).
  expect_gap_flags(3'998'000, 4'000'000, 2);
}

TEST(Faults, GapOverSeveralPeriodsFlagsEveryPeriodItTouches) {
  expect_gap_flags(4'500'000, 8'500'000, 3);
}

TEST(Faults, GapOverMorePeriodsThanTheStatusRingFlagsEveryOne) {
  // 100 records/s: 0.46 s lost touch 24 periods of 10 ms, more than the
  // 16 status slots; every one of their records is flagged.
  const sim::Scenario s = paper(1.0);
  fw::PipelineConfig cfg = test::config_for(s);
  cfg.output_rate_millihz = 100'000;
  auto st = std::make_unique<fw::PipelineState>();
  std::vector<fw::OutputRecord> recs;
  ASSERT_EQ(fw::pipeline_init(*st, cfg, fw::RecordSink{[](void* c, const fw::OutputRecord& r) {
              static_cast<std::vector<fw::OutputRecord>*>(c)->push_back(r);
            }, &recs}), fw::Status::Ok);
  const std::uint64_t a = 1'001'000, b = 1'461'000;
  GapSource src(s, a, b);
  std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
  ASSERT_EQ(hal::run_blocks(src, *st, buf).status, fw::Status::Ok);
  int flagged = 0;
  for (const auto& r : recs) {
    const std::uint64_t S = r.end_sample - 20'000, E = r.end_sample;
    const bool spans = a < E && b >= S;
    const bool has = (r.status & sb::kSampleGap) != 0;
    flagged += has;
    EXPECT_EQ(has, spans) << "record " << r.sequence << " samples " << S << ".." << E;
  }
  EXPECT_EQ(flagged, 24) << "1,000,000..1,480,000: periods 50..73";
}
