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

namespace {

/// Feed `frames` frames of kFrameSamples samples with code range `r` from
/// stream sample `n`; returns the verdict bits and the first sample they
/// concern (of the last verdict made), and moves `n` on.
struct Verdicts {
  std::uint32_t bits = 0;
  std::uint64_t from = 0;
  int made = 0;
};
Verdicts frames(SignalMonitorState& st, const ChannelRange& r, int count, std::uint64_t& n) {
  Verdicts v;
  for (int i = 0; i < count; ++i) {
    (void)signal_monitor_take(st, r);
    n += kFrameSamples;
    std::uint64_t from = 0;
    const std::uint32_t bits = signal_monitor_frame(st, n, from);
    if (from != 0 || bits != 0) {
      v.bits |= bits;
      v.from = from;
      ++v.made;
    }
  }
  return v;
}

}  // namespace

TEST(SignalMonitor, ClipAtTheRailsAndSignalLossOverSpansOfWholeFrames) {
  SignalMonitorState st;
  signal_monitor_init(st, -8192, 8191, 409, 2785);  // 14 bit, 5 % of full scale, 359 Hz at 2 MHz
  ASSERT_EQ(st.span_frames, 6u);                     // 2785 samples rounded up to 6 frames of 512
  const ChannelRange full{-6000, 6000, -5900, 5900};
  // A code at either rail of either channel is reported; inside them not.
  EXPECT_FALSE(signal_monitor_take(st, full));
  EXPECT_TRUE(signal_monitor_take(st, ChannelRange{-8192, 6000, -5900, 5900}));
  EXPECT_TRUE(signal_monitor_take(st, ChannelRange{-6000, 6000, -5900, 8191}));
  EXPECT_FALSE(signal_monitor_take(st, ChannelRange{-8191, 8190, -8191, 8190}));
  signal_monitor_init(st, -8192, 8191, 409, 2785);
  std::uint64_t n = 0;
  // A healthy signal: a verdict every 6 frames, nothing lost.
  Verdicts v = frames(st, full, 12, n);
  EXPECT_EQ(v.bits, 0u);
  EXPECT_EQ(signal_monitor_loss(st, 0), 0u);
  // Channel 2 flat for a whole span: lost, and the verdict covers that span
  // and the one before it (where the loss may have begun).
  const ChannelRange flat2{-6000, 6000, 10, 400};
  v = frames(st, flat2, 6, n);
  EXPECT_EQ(v.made, 1);
  EXPECT_EQ(v.bits, sb::kSignalLossCh2);
  EXPECT_EQ(v.from, n - 12 * kFrameSamples);
  // The verdict stands until the next one (the span after the loss).
  EXPECT_EQ(signal_monitor_loss(st, 0), sb::kSignalLossCh2);
  // The front end's own verdict adds channel 1.
  EXPECT_EQ(signal_monitor_loss(st, sb::kSignalLossCh1), sb::kSignalLossCh1 | sb::kSignalLossCh2);
  // A span with the signal back for part of it is not lost: cleared.
  for (int i = 0; i < 3; ++i) (void)frames(st, flat2, 1, n);
  v = frames(st, full, 3, n);
  EXPECT_EQ(v.bits, 0u);
  EXPECT_EQ(signal_monitor_loss(st, 0), 0u);
  // A span that saw no samples (all of it in a gap) judges nothing: the
  // last verdict stands.
  v = frames(st, flat2, 6, n);
  EXPECT_EQ(v.bits, sb::kSignalLossCh2);
  for (int i = 0; i < 6; ++i) {
    n += kFrameSamples;
    std::uint64_t from = 0;
    (void)signal_monitor_frame(st, n, from);
  }
  EXPECT_EQ(signal_monitor_loss(st, 0), sb::kSignalLossCh2);
}

TEST(SignalMonitor, FindClipGivesTheFirstAndLastClippedSample) {
  SignalMonitorState st;
  signal_monitor_init(st, -8192, 8191, 409, 2785);
  std::vector<RingEntry> ring(kRingSamples, RingEntry{100, -100, 0});
  const std::uint64_t first = 3 * kRingSamples + kRingSamples - 10;  // the piece wraps the ring
  ring[(first + 3) & kRingMask].ch2 = -8192;
  ring[(first + 17) & kRingMask].ch1 = 8191;
  std::uint64_t a = 0, b = 0;
  signal_monitor_find_clip(st, ring.data(), first, 40, a, b);
  EXPECT_EQ(a, first + 3);
  EXPECT_EQ(b, first + 17);
  signal_monitor_find_clip(st, ring.data(), first + 18, 40, a, b);
  EXPECT_GT(a, b);  // none
}

// no_valid_signal from the spans: exactly one channel lost for
// kOneLostSpans half periods in a row (a dead or railed photodiode while the
// other swings); not before, not when both stand still (a locked gyro), and
// cleared by the first span with both channels back.
TEST(SignalMonitor, OneChannelLostForEightHalfPeriodsIsNoValidSignal) {
  SignalMonitorState st;
  signal_monitor_init(st, -8192, 8191, 409, 2785);
  const ChannelRange full{-6000, 6000, -5900, 5900}, dead2{-6000, 6000, 3, 9}, still{3000, 3010, -4000, -3995};
  std::uint64_t n = 0;
  auto spans = [&](const ChannelRange& r, std::uint32_t k) {  // k whole spans of 6 frames
    std::uint32_t bits = 0;
    for (std::uint32_t i = 0; i < k; ++i) {
      bits |= frames(st, r, 6, n).bits;
      bits |= signal_monitor_loss(st, 0);
    }
    return bits;
  };
  EXPECT_EQ(spans(full, 3), 0u);
  EXPECT_EQ(spans(dead2, SignalMonitorState::kOneLostSpans - 1), sb::kSignalLossCh2);  // not yet
  EXPECT_EQ(spans(dead2, 1), sb::kSignalLossCh2 | sb::kNoValidSignal);                  // the 8th
  EXPECT_EQ(spans(full, 1), 0u);                                                        // both back: cleared
  EXPECT_EQ(spans(still, 20), sb::kSignalLossCh1 | sb::kSignalLossCh2);                 // both still: no verdict
  // Interrupted runs do not add up.
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(spans(dead2, SignalMonitorState::kOneLostSpans - 1) & sb::kNoValidSignal, 0u);
    (void)spans(still, 1);
  }
  // The front end's verdict bits pass through.
  EXPECT_EQ(signal_monitor_loss(st, sb::kNoValidSignal) & sb::kNoValidSignal, sb::kNoValidSignal);
}
