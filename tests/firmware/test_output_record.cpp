// Stage 7, the output record (output_record.hpp): status bits raised at a
// sample land in exactly the periods that hold it, a range flags every period
// it meets and no other, a gap flags the periods that meet it (the one the
// stream resumes in included), a taken slot starts clean, a period without a
// valid signal claims no crossings, and held instants leave in order once
// their verdicts are final, none lost when the hold is full.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "rlg/fw/output_record.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg::fw;

namespace {

constexpr std::uint32_t kPeriod = 100;

/// The status of the periods ending at kPeriod, 2 kPeriod, ... n kPeriod.
std::vector<std::uint32_t> take_all(RecordStatusState& st, int n) {
  std::vector<std::uint32_t> out;
  for (int k = 1; k <= n; ++k) {
    std::uint32_t status = 0, crossings = 0;
    record_take(st, static_cast<std::uint64_t>(k) * kPeriod, status, crossings);
    out.push_back(status);
  }
  return out;
}

SyncOutput instant(std::uint64_t at) { return SyncOutput{at, 1 << 24, 1 << 16, -(1 << 16), false, false, false}; }

}  // namespace

TEST(OutputRecord, AFlagLandsInThePeriodOfItsSampleAndARangeInEveryPeriodItMeets) {
  RecordStatusState st;
  record_status_init(st, kPeriod, 0);
  record_flag(st, 199, status_bits::kAdcClip);          // the last sample of period 1
  record_flag(st, 200, status_bits::kCounterSkip);      // the first of period 2
  record_flag_range(st, 350, 401, status_bits::kSignalLossCh1);  // periods 3 and 4 (400 is period 4's first)
  record_flag_range(st, 500, 600, status_bits::kSignalLossCh2);  // period 5 only: `until` is not in the range
  record_flag(st, 700, 0);                              // no bits: nothing
  const auto s = take_all(st, 8);
  EXPECT_EQ(s, (std::vector<std::uint32_t>{0, status_bits::kAdcClip, status_bits::kCounterSkip,
                                           status_bits::kSignalLossCh1, status_bits::kSignalLossCh1,
                                           status_bits::kSignalLossCh2, 0, 0}));
}

TEST(OutputRecord, ATakenSlotStartsCleanAndARangeLongerThanTheRingFlagsEverySlot) {
  RecordStatusState st;
  record_status_init(st, kPeriod, 0);
  record_flag(st, 50, status_bits::kDitherStopped);
  record_count_crossing(st, 60);
  record_count_crossing(st, 70);
  std::uint32_t status = 0, crossings = 0;
  record_take(st, kPeriod, status, crossings);
  EXPECT_EQ(status, status_bits::kDitherStopped);
  EXPECT_EQ(crossings, 2u);
  // The same slot, kSlots periods later: clean.
  record_take(st, (RecordStatusState::kSlots + 1) * std::uint64_t{kPeriod}, status, crossings);
  EXPECT_EQ(status, 0u);
  EXPECT_EQ(crossings, 0u);
  // A range of 3 kSlots periods (a long stop) flags every slot of the ring: none of its periods escapes.
  record_status_init(st, kPeriod, 0);
  record_flag_range(st, 0, 3 * RecordStatusState::kSlots * std::uint64_t{kPeriod}, status_bits::kAboveDitherBias);
  const auto s = take_all(st, static_cast<int>(RecordStatusState::kSlots));
  for (std::uint32_t v : s) EXPECT_EQ(v, status_bits::kAboveDitherBias);
}

TEST(OutputRecord, AGapFlagsThePeriodsItMeetsTheResumingOneIncludedAndManyGapsMergeRatherThanVanish) {
  RecordStatusState st;
  record_status_init(st, kPeriod, 0);
  record_gap(st, 120, 250);  // missing [120, 250), resumes at 250: periods 1 and 2
  record_gap(st, 480, 500);  // resumes at 500, the first sample of period 5: periods 4 and 5
  auto s = take_all(st, 7);
  EXPECT_EQ(s, (std::vector<std::uint32_t>{0, status_bits::kSampleGap, status_bits::kSampleGap, 0,
                                           status_bits::kSampleGap, status_bits::kSampleGap, 0}));
  EXPECT_EQ(st.gaps, 0u);  // behind every later period: gone
  // More gaps pending than the state holds: the last ones merge, so every period they meet is still flagged.
  record_status_init(st, kPeriod, 0);
  const std::uint64_t from[6] = {105, 305, 505, 705, 905, 1105};
  for (std::uint64_t f : from) record_gap(st, f, f + 10);
  s = take_all(st, 13);
  for (std::uint64_t f : from) EXPECT_EQ(s[f / kPeriod], status_bits::kSampleGap) << f;
  EXPECT_EQ(s[0], 0u);
  EXPECT_EQ(s[2], 0u);  // before the merged range
  EXPECT_EQ(s[12], 0u);
}

TEST(OutputRecord, ARecordCarriesItsPeriodAndClaimsNoCrossingsWithoutAValidSignal) {
  RecordStatusState st;
  record_status_init(st, kPeriod, 0);
  OutputRecord r{};
  SyncOutput base = instant(kPeriod);
  base.first = true;
  EXPECT_FALSE(record_make(st, base, 0, r));  // the base instant: no record, its slot taken
  record_count_crossing(st, 150);
  record_flag(st, 150, status_bits::kCrossingRejected);
  SyncOutput o = instant(2 * kPeriod);
  o.from_counter = true;
  ASSERT_TRUE(record_make(st, o, 7, r));
  EXPECT_EQ(r, (OutputRecord{7, 2 * kPeriod, 1 << 24, 1 << 16, -(1 << 16), 1 << 24,
                             status_bits::kCrossingRejected | status_bits::kNoTurnaroundSync, 1}));
  record_count_crossing(st, 250);
  record_flag(st, 260, status_bits::kNoValidSignal);
  o = instant(3 * kPeriod);
  o.settling = true;
  ASSERT_TRUE(record_make(st, o, 8, r));
  EXPECT_EQ(r.x_q24, 1 << 24);  // X and the flags stay
  EXPECT_EQ(r.y_q16, 0);
  EXPECT_EQ(r.z_q16, 0);
  EXPECT_EQ(r.crossings, 0u);
  EXPECT_EQ(r.status, status_bits::kNoValidSignal | status_bits::kSettling);
}

TEST(OutputRecord, HeldInstantsLeaveInOrderWhenFinalAndAFullHoldLosesNone) {
  RecordStatusState st;
  record_status_init(st, kPeriod, 2 * kPeriod);  // two periods of verdicts
  std::vector<std::uint64_t> out;
  auto make = [&](const SyncOutput& o) { out.push_back(o.instant); };
  record_hold(st, instant(100), 150, make);
  record_hold(st, instant(200), 250, make);
  EXPECT_TRUE(out.empty());
  record_hold(st, instant(300), 300, make);  // 100 + 200 <= 300: the first is final
  EXPECT_EQ(out, (std::vector<std::uint64_t>{100}));
  record_release(st, 499, make);             // 200 final, 300 not yet
  EXPECT_EQ(out, (std::vector<std::uint64_t>{100, 200}));
  record_release(st, 500, make);
  EXPECT_EQ(out, (std::vector<std::uint64_t>{100, 200, 300}));
  // More instants than the hold has room for, none final: the oldest go out as they are, in order, none lost.
  out.clear();
  record_status_init(st, kPeriod, 1000000);
  const std::uint32_t n = RecordStatusState::kHeld + 5;
  for (std::uint32_t k = 1; k <= n; ++k) record_hold(st, instant(k * std::uint64_t{kPeriod}), k * kPeriod, make);
  ASSERT_EQ(out.size(), 5u);
  for (std::uint32_t k = 0; k < 5; ++k) EXPECT_EQ(out[k], (k + 1) * std::uint64_t{kPeriod});
  record_release(st, 2000000, make);
  ASSERT_EQ(out.size(), n);
  for (std::uint32_t k = 0; k < n; ++k) EXPECT_EQ(out[k], (k + 1) * std::uint64_t{kPeriod});
}
