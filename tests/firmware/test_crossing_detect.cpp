#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "kernel_inputs.hpp"
#include "rlg/fw/crossing_detect.hpp"

using namespace rlg::fw;

TEST(TurnaroundTrigger, FindsEveryExtremeNearItsTrueSampleAndNoneFromChatter) {
  // Count of a dithered gyro: 4 * 66 fringes amplitude at 359 Hz, 2 MHz, with
  // one-count chatter, plus a slow input drift.
  std::mt19937 g(4);
  std::uniform_int_distribution<int> chatter(-1, 1);
  TurnaroundTriggerState st;
  trigger_init(st, 8);
  const double fs = 2e6, fd = 359.0, amp = 4 * 66.0;
  std::vector<std::pair<std::uint64_t, int>> fired;
  for (std::uint64_t n = 0; n < 200000; ++n) {
    const double t = n / fs;
    const double c = amp * std::sin(2 * M_PI * fd * t) + 12.0 * t;
    const std::int64_t count = std::llround(c) + chatter(g);
    const int f = trigger_update(st, count, n);
    if (f != 0) fired.push_back({st.reported_sample, f});
  }
  // Extremes at t = (k + 1/2) / (2 fd), 72 in 0.1 s; the first is not reported.
  ASSERT_GE(fired.size(), 70u);
  int worst = 0;
  for (const auto& [s, dir] : fired) {
    const double k = std::round(s / fs * 2 * fd - 0.5);
    const double t_true = (k + 0.5) / (2 * fd) * fs;
    worst = std::max(worst, static_cast<int>(std::fabs(s - t_true)));
    const bool is_max = static_cast<long>(k) % 2 == 0;
    EXPECT_EQ(dir, is_max ? +1 : -1);
  }
  EXPECT_LE(worst, 30);  // samples; the window analysis finds the exact instant
  EXPECT_LE(fired.size(), 72u);
}

namespace {

/// Counts of a dithered gyro (the counter's output) as ring entries: a
/// dither of `amp` counts at `period` samples, a drift, chatter, from `base`.
std::vector<std::int64_t> dither_counts(std::uint64_t n, double amp, double period, double drift, std::int64_t base,
                                        std::uint32_t seed) {
  std::mt19937 g(seed);
  std::uniform_int_distribution<int> chatter(-1, 1);
  std::vector<std::int64_t> c(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    c[i] = base + std::llround(amp * std::sin(2 * M_PI * static_cast<double>(i) / period) + drift * static_cast<double>(i)) +
           chatter(g);
  }
  return c;
}

void expect_same(const CrossingDetectState& a, const CrossingDetectState& b) {
  ASSERT_EQ(a.trigger.extreme, b.trigger.extreme);
  ASSERT_EQ(a.trigger.extreme_sample, b.trigger.extreme_sample);
  ASSERT_EQ(a.trigger.extreme_last, b.trigger.extreme_last);
  ASSERT_EQ(a.trigger.reported_sample, b.trigger.reported_sample);
  ASSERT_EQ(a.trigger.direction, b.trigger.direction);
  ASSERT_EQ(a.trigger.lo, b.trigger.lo);
  ASSERT_EQ(a.trigger.hi, b.trigger.hi);
  ASSERT_EQ(a.trigger.started, b.trigger.started);
  ASSERT_EQ(a.n_pending, b.n_pending);
  for (std::uint32_t k = 0; k < a.n_pending; ++k) {
    ASSERT_EQ(a.pending[k].centre, b.pending[k].centre);
    ASSERT_EQ(a.pending[k].direction, b.pending[k].direction);
  }
  ASSERT_EQ(a.last_fire_sample, b.last_fire_sample);
  ASSERT_EQ(a.count_at_last_fire, b.count_at_last_fire);
  // The dither frequency check.
  ASSERT_EQ(a.extreme_prev, b.extreme_prev);
  ASSERT_EQ(a.extreme_prev2, b.extreme_prev2);
  ASSERT_EQ(a.period_history, b.period_history);
  ASSERT_EQ(a.periods_off, b.periods_off);
  ASSERT_EQ(a.period_last, b.period_last);
  ASSERT_EQ(a.frequency_off, b.frequency_off);
}

}  // namespace

// The block kernel (32-bit compares, the extreme kept as ring pointers)
// against trigger_update() on every 4th sample: the same state after every
// block, for every split, on a dithered count, a count sitting still (no
// signal), a count running one way (above the dither bias), the direction
// reversed (swapped channels), and counts crossing the int32 wrap of the
// ring's low 32 bits.
TEST(TurnaroundTrigger, BlockKernelEqualsTheReferenceBitForBit) {
  const std::uint64_t n = 40000;
  struct Case {
    const char* name;
    std::vector<std::int64_t> counts;
  };
  std::vector<Case> cases;
  cases.push_back({"dithered", dither_counts(n, 4 * 66.0, 5570, 0.01, 3, 1)});
  cases.push_back({"standing still", std::vector<std::int64_t>(n, 17)});
  cases.push_back({"running one way", dither_counts(n, 0.0, 5570, 0.39, 0, 2)});
  {
    auto c = dither_counts(n, 4 * 66.0, 5570, 0.01, 3, 3);
    for (auto& v : c) v = -v;
    cases.push_back({"reversed", c});
  }
  cases.push_back({"across the int32 wrap", dither_counts(n, 4 * 66.0, 5570, 0.01, (1LL << 31) - 300, 4)});
  cases.push_back({"fast dither, short half periods", dither_counts(n, 40.0, 400, 0.0, -1000, 5)});
  std::uint64_t fired = 0;
  for (const auto& c : cases) {
    for (const auto& sp : rlg::test::all_splits(n)) {
      SCOPED_TRACE(std::string(c.name) + ", " + sp.name);
      CrossingDetectState fast, ref;
      crossing_detect_init(fast, 8, 2785);
      crossing_detect_init(ref, 8, 2785);
      std::vector<RingEntry> ring(kRingSamples);
      const std::uint64_t first0 = 5;  // not a multiple of 4: the kernel's first fed offset is not 0
      std::uint64_t done = 0;
      std::int64_t count_base = c.counts[0];
      for (const std::uint32_t b : sp.blocks) {
        for (std::uint32_t i = 0; i < b; ++i) {
          const std::int64_t v = c.counts[done + i];
          ring[(first0 + done + i) & kRingMask] = RingEntry{0, 0, static_cast<std::int32_t>(static_cast<std::uint32_t>(v))};
        }
        trigger_block(fast, ring.data(), first0 + done, b, count_base);
        trigger_block_ref(ref, ring.data(), first0 + done, b, count_base);
        expect_same(fast, ref);
        if (HasFatalFailure()) return;
        // The pipeline takes the windows; keep the queue from filling.
        fast.n_pending = ref.n_pending = 0;
        done += b;
        count_base = c.counts[done - 1];
      }
      fired += fast.last_fire_sample != 0 ? 1 : 0;
    }
  }
  EXPECT_GT(fired, 10u);  // the dithered cases did fire
}

TEST(TurnaroundTrigger, TheWatchdogTellsAStoppedDitherFromAnInputAboveTheBias) {
  CrossingDetectState st;
  crossing_detect_init(st, 8, 2785);
  // Fired at sample 1000 with count 50.
  st.last_fire_sample = 1000;
  st.count_at_last_fire = 50;
  EXPECT_EQ(turnaround_watchdog(st, 1000 + 4 * 2785, 60, false), 0u);  // not yet four half periods
  EXPECT_EQ(turnaround_watchdog(st, 1001 + 4 * 2785, 60, false), rlg::fw::status_bits::kDitherStopped);
  EXPECT_EQ(turnaround_watchdog(st, 1001 + 4 * 2785, 50 + 257, false), rlg::fw::status_bits::kAboveDitherBias);
  EXPECT_EQ(turnaround_watchdog(st, 1001 + 4 * 2785, 50 - 257, false), rlg::fw::status_bits::kAboveDitherBias);
}

namespace {

/// The trigger (block kernel) on `counts` in blocks of 1024, nominal half
/// period `half`: the bits the watchdog gives after each block (with the
/// front end's correction held), OR'ed, and the block after which
/// kDitherFrequencyOff first came (-1 never).
struct FrequencyRun {
  std::uint32_t bits = 0;
  std::int64_t first_off = -1;
  CrossingDetectState st;
};
FrequencyRun run_frequency_check(const std::vector<std::int64_t>& counts, std::uint32_t half) {
  FrequencyRun out;
  crossing_detect_init(out.st, 8, half);
  std::vector<RingEntry> ring(kRingSamples);
  std::int64_t base = counts[0];
  for (std::uint64_t done = 0; done < counts.size();) {
    const auto b = static_cast<std::uint32_t>(std::min<std::uint64_t>(1024, counts.size() - done));
    for (std::uint32_t i = 0; i < b; ++i) {
      ring[(done + i) & kRingMask] = RingEntry{0, 0, static_cast<std::int32_t>(static_cast<std::uint32_t>(counts[done + i]))};
    }
    trigger_block(out.st, ring.data(), done, b, base);
    out.st.n_pending = 0;
    done += b;
    base = counts[done - 1];
    const std::uint32_t bits = turnaround_watchdog(out.st, done, base, true);
    out.bits |= bits;
    if ((bits & rlg::fw::status_bits::kDitherFrequencyOff) && out.first_off < 0) out.first_off = static_cast<std::int64_t>(done);
  }
  return out;
}

}  // namespace

// The dither frequency check on the trigger's extremes: a dither 4.5 % off
// its nominal frequency passes, 5.5 % (either way), half and twice the
// nominal are off -- after 12 regular whole periods -- and the check says
// what it measured; turnarounds at random intervals (noise) are never a
// wrong frequency; nor is a stopped dither; and without the front end's
// correction the bit is held back.
TEST(TurnaroundTrigger, TheDitherFrequencyCheckFlagsMoreThanFivePercentOff) {
  const std::uint32_t half = 2785;  // 359 Hz at 2 MHz
  const double nominal_period = 2.0 * half;
  struct Case {
    const char* name;
    double frequency_ratio;  // measured / nominal
    bool off;
  };
  for (const Case c : {Case{"on nominal", 1.0, false}, Case{"4.5 % fast", 1.045, false}, Case{"4.5 % slow", 0.955, false},
                       Case{"5.5 % fast", 1.055, true}, Case{"5.5 % slow", 0.945, true}, Case{"half", 0.5, true},
                       Case{"twice", 2.0, true}}) {
    SCOPED_TRACE(c.name);
    const double period = nominal_period / c.frequency_ratio;
    const FrequencyRun r = run_frequency_check(dither_counts(static_cast<std::uint64_t>(40 * period), 4 * 66.0, period, 0.002, 0, 7), half);
    EXPECT_EQ((r.bits & rlg::fw::status_bits::kDitherFrequencyOff) != 0, c.off);
    EXPECT_NEAR(static_cast<double>(dither_measured_millihz(r.st, 2'000'000)) / 1000.0, 359.066 * c.frequency_ratio,
                0.005 * 359.066 * c.frequency_ratio);  // one whole period, to the trigger's 4 samples
    if (c.off) {
      // Twelve whole periods counted against it, and two firings to begin: 14 periods and a block.
      EXPECT_LE(static_cast<double>(r.first_off), 14 * period + 1024 + 2 * half);
    }
  }
  // Turnarounds of noise: a random walk of the count, extremes at random intervals.
  {
    std::mt19937 g(9);
    std::uniform_int_distribution<int> step(-1, 1);
    std::vector<std::int64_t> walk(2'000'000);
    std::int64_t v = 0;
    for (auto& w : walk) w = v += step(g);
    const FrequencyRun r = run_frequency_check(walk, half);
    EXPECT_GT(r.st.period_history, 0u);  // it did see (off-band) periods
    EXPECT_EQ(r.bits & rlg::fw::status_bits::kDitherFrequencyOff, 0u);
  }
  // A stopped dither: no firing, the watchdog speaks instead.
  {
    const FrequencyRun r = run_frequency_check(std::vector<std::int64_t>(100'000, 5), half);
    EXPECT_EQ(r.bits, rlg::fw::status_bits::kDitherStopped);
  }
  // Held back without the front end's correction (the turnarounds may be noise's).
  {
    const double period = nominal_period / 2.0;
    FrequencyRun r = run_frequency_check(dither_counts(static_cast<std::uint64_t>(40 * period), 4 * 66.0, period, 0, 0, 3), half);
    ASSERT_TRUE(r.st.frequency_off);
    EXPECT_EQ(turnaround_watchdog(r.st, static_cast<std::uint64_t>(40 * period), 0, false), 0u);
  }
}
