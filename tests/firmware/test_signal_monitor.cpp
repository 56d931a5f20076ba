#include <gtest/gtest.h>

#include <vector>

#include "kernel_inputs.hpp"
#include "rlg/fw/signal_monitor.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg::fw;
namespace sb = rlg::fw::status_bits;

// The portable range kernel against the plain reference: the same extremes
// for every length and alignment, on every edge input.
TEST(SignalMonitor, RangeKernelEqualsTheReferenceBitForBit) {
  const std::uint64_t pairs = 6000;
  std::uint64_t compared = 0;
  for (const auto& input : rlg::test::edge_inputs(pairs)) {
    for (const auto& sp : rlg::test::all_splits(pairs)) {
      SCOPED_TRACE(input.name + ", " + sp.name);
      std::uint64_t done = 0;
      for (const std::uint32_t n : sp.blocks) {
        ChannelRange fast, ref;
        channel_range_reset(fast);
        channel_range_reset(ref);
        channel_range_block(input.codes.data() + 2 * done, n, fast);
        channel_range_ref(input.codes.data() + 2 * done, n, ref);
        ASSERT_EQ(fast.lo1, ref.lo1) << "block at pair " << done;
        ASSERT_EQ(fast.hi1, ref.hi1);
        ASSERT_EQ(fast.lo2, ref.lo2);
        ASSERT_EQ(fast.hi2, ref.hi2);
        done += n;
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 10000u);
  // A kernel that tracked one channel for both would fail here.
  const std::int16_t two[4] = {-5, 900, 7, -900};
  ChannelRange r;
  channel_range_reset(r);
  channel_range_block(two, 2, r);
  EXPECT_EQ(r.lo1, -5);
  EXPECT_EQ(r.hi1, 7);
  EXPECT_EQ(r.lo2, -900);
  EXPECT_EQ(r.hi2, 900);
}

TEST(SignalMonitor, ClipAndSignalLossAndSkipsAreRaisedWhereTheyHappen) {
  SignalMonitorState st;
  signal_monitor_init(st, -8192, 8191, 409, 2785);  // 14 bit, 5 % of full scale, 359 Hz at 2 MHz
  ChannelRange full{-6000, 6000, -5900, 5900};
  // A healthy signal: nothing.
  for (int i = 0; i < 10; ++i) EXPECT_EQ(signal_monitor_block(st, full, 1024, 0), 0u);
  EXPECT_EQ(signal_monitor_loss(st, 0), 0u);
  // A code at a rail: adc_clip in that block only.
  ChannelRange clip{-8192, 6000, -5900, 5900};
  EXPECT_EQ(signal_monitor_block(st, clip, 1024, 0), sb::kAdcClip);
  EXPECT_EQ(signal_monitor_block(st, full, 1024, 0), 0u);
  // Channel 2 flat for a whole half period (2785 samples): lost after the span closes.
  ChannelRange flat2{-6000, 6000, 10, 400};
  std::uint32_t loss = 0;
  for (int i = 0; i < 6; ++i) {
    (void)signal_monitor_block(st, flat2, 1024, 0);
    loss |= signal_monitor_loss(st, 0);
  }
  EXPECT_EQ(loss, sb::kSignalLossCh2);
  // The front end's own verdict adds channel 1.
  EXPECT_EQ(signal_monitor_loss(st, sb::kSignalLossCh1), sb::kSignalLossCh1 | sb::kSignalLossCh2);
  // The signal comes back: cleared after the next whole span.
  for (int i = 0; i < 6; ++i) (void)signal_monitor_block(st, full, 1024, 0);
  EXPECT_EQ(signal_monitor_loss(st, 0), 0u);
  // A two-quadrant jump in a block: counter_skip once.
  EXPECT_EQ(signal_monitor_block(st, full, 1024, 1), sb::kCounterSkip);
  EXPECT_EQ(signal_monitor_block(st, full, 1024, 1), 0u);
}

// no_valid_signal from the spans: exactly one channel lost for
// kOneLostSpans half periods in a row (a dead or railed photodiode while the
// other swings); not before, not when both stand still (a locked gyro), and
// cleared by the first span with both channels back.
TEST(SignalMonitor, OneChannelLostForEightHalfPeriodsIsNoValidSignal) {
  SignalMonitorState st;
  signal_monitor_init(st, -8192, 8191, 409, 2785);
  const ChannelRange full{-6000, 6000, -5900, 5900}, dead2{-6000, 6000, 3, 9}, still{3000, 3010, -4000, -3995};
  auto spans = [&](const ChannelRange& r, std::uint32_t n) {  // n whole spans of 2785 samples, in blocks of 557
    std::uint32_t bits = 0;
    for (std::uint32_t i = 0; i < 5 * n; ++i) {
      (void)signal_monitor_block(st, r, 557, 0);
      bits |= signal_monitor_loss(st, 0);
    }
    return bits;
  };
  EXPECT_EQ(spans(full, 3), 0u);
  EXPECT_EQ(spans(dead2, SignalMonitorState::kOneLostSpans - 1), sb::kSignalLossCh2);  // not yet
  EXPECT_EQ(spans(dead2, 1), sb::kSignalLossCh2 | sb::kNoValidSignal);                  // the 8th
  EXPECT_EQ(spans(full, 1) & sb::kNoValidSignal, sb::kNoValidSignal);                   // the span closing still says so
  EXPECT_EQ(signal_monitor_loss(st, 0), 0u);                                            // then it is gone
  EXPECT_EQ(spans(still, 20), sb::kSignalLossCh1 | sb::kSignalLossCh2);                 // both still: no verdict
  // Interrupted runs do not add up.
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(spans(dead2, SignalMonitorState::kOneLostSpans - 1) & sb::kNoValidSignal, 0u);
    (void)spans(still, 1);
  }
  // The front end's verdict bits pass through.
  EXPECT_EQ(signal_monitor_loss(st, sb::kNoValidSignal) & sb::kNoValidSignal, sb::kNoValidSignal);
}
