#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rlg/fw/sync_lowpass.hpp"

using namespace rlg::fw;

__extension__ typedef __int128 int128;  // GCC's, for the exact reference products

TEST(SyncLowpass, SameBoxcarAndInterpolationForXYZGiveExactIncrementsOfALinearSignal) {
  SyncLowpassState st;
  sync_init(st, 1000, 4);
  std::vector<SyncOutput> outs;
  // Samples every 139.325 samples of a linear signal: X = 3 counts/period, Y = Z = same shape.
  for (int k = 0; k < 500; ++k) {
    const double t = 17.0 + 139.325 * k;
    const auto tq = static_cast<std::int64_t>(t * 65536.0);
    const std::int64_t x = static_cast<std::int64_t>(t / 1000.0 * 3.0 * 16777216.0);
    sync_add(st, SyncSample{tq, x, x / 256, x / 256}, [&](const SyncOutput& o) { outs.push_back(o); });
  }
  ASSERT_GE(outs.size(), 60u);
  EXPECT_TRUE(outs[0].first);
  for (std::size_t i = 1; i < outs.size(); ++i) {
    EXPECT_FALSE(outs[i].from_counter);
    EXPECT_EQ(outs[i].instant, outs[i - 1].instant + 1000);
    EXPECT_NEAR(outs[i].x_q24 / 16777216.0, 3.0, 1e-6);
    EXPECT_EQ(outs[i].y_q16, outs[i].z_q16);                 // same filter, same result
    EXPECT_NEAR(outs[i].y_q16 * 256.0, outs[i].x_q24, 300.0);  // and the same delay as X
  }
}

TEST(SyncLowpass, FallsBackToCounterSnapshotsWhenNoSamplesCome) {
  SyncLowpassState st;
  sync_init(st, 1000, 1);
  std::vector<SyncOutput> outs;
  for (std::uint64_t n = 1000; n <= 5000; n += 1000) {
    sync_snapshot(st, CounterSnapshot{n, static_cast<std::int64_t>(n) << 24});
  }
  sync_expire(st, 4500, [&](const SyncOutput& o) { outs.push_back(o); });
  ASSERT_EQ(outs.size(), 4u);  // instants 1000..4000
  for (std::size_t i = 1; i < outs.size(); ++i) {
    EXPECT_TRUE(outs[i].from_counter);
    EXPECT_EQ(outs[i].x_q24, 1000LL << 24);
  }
  EXPECT_EQ(st.next_out, 5000u);
}

TEST(SyncLowpass, BoxcarCutsWhiteNoiseBySqrtM) {
  auto run = [](std::uint32_t m) {
    SyncLowpassState st;
    sync_init(st, 13930, m);
    std::uint64_t seed = 12345;
    double s2 = 0;
    int n = 0;
    for (int k = 0; k < 20000; ++k) {
      seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
      const double noise = (static_cast<double>(seed >> 11) * 0x1.0p-53 - 0.5) * 0.1;  // counts, uniform
      const auto t = static_cast<std::int64_t>(1393.0 * k * 65536.0);
      sync_add(st, SyncSample{t, static_cast<std::int64_t>(noise * 16777216.0), 0, 0}, [&](const SyncOutput& o) {
        if (!o.first) { s2 += std::pow(o.x_q24 / 16777216.0, 2); ++n; }
      });
    }
    return std::sqrt(s2 / n);
  };
  const double r1 = run(1), r8 = run(8);
  EXPECT_NEAR(r1 / r8, std::sqrt(8.0), 0.5);
}

// The interpolation's product in two halves equals the exact one (a
// 128-bit reference) for every difference up to 2^48 and every fraction,
// where the plain 64-bit product overflowed from 2^63 on: X moving 512
// counts or more between sync samples (an input near half the dither bias;
// noise analysed before the front end's verdict). Under UBSan: no overflow.
TEST(SyncLowpass, InterpolationIsExactForLargeStepsToo) {
  std::uint64_t state = 12345;
  auto next = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return state;
  };
  for (int i = 0; i < 200000; ++i) {
    const int bits = 1 + static_cast<int>(next() % 48);
    const auto mag = static_cast<std::int64_t>(next() >> (64 - bits));
    const std::int64_t d = (next() & 1) ? mag : -mag;
    const auto f = static_cast<std::int64_t>(next() % ((1ULL << 30) + 1));
    const int128 exact = (static_cast<int128>(d) * f) >> 30;  // floor: arithmetic shift
    ASSERT_EQ(detail::times_q30(d, f), static_cast<std::int64_t>(exact)) << d << " " << f;
  }
  for (const std::int64_t d : {std::int64_t{0}, std::int64_t{1}, std::int64_t{-1}, std::int64_t{1} << 33, -(std::int64_t{1} << 33),
                               (std::int64_t{1} << 48) - 1, -(std::int64_t{1} << 48)}) {
    for (const std::int64_t f : {std::int64_t{0}, std::int64_t{1}, std::int64_t{1} << 29, std::int64_t{1} << 30}) {
      EXPECT_EQ(detail::times_q30(d, f), static_cast<std::int64_t>((static_cast<int128>(d) * f) >> 30)) << d << " " << f;
    }
  }
  // Through the filter: X jumping 10,000 counts between two sync samples
  // gives the instant between them its exact linear share.
  SyncLowpassState st;
  sync_init(st, 1000, 1);
  std::vector<SyncOutput> outs;
  auto add = [&](double t, double x_counts) {
    sync_add(st, SyncSample{static_cast<std::int64_t>(t * 65536.0), static_cast<std::int64_t>(x_counts * 16777216.0), 0, 0},
             [&](const SyncOutput& o) { outs.push_back(o); });
  };
  add(900.0, 0.0);
  add(1100.0, 0.0);  // instant 1000: the base
  add(1900.0, 0.0);
  add(2100.0, 1e4);  // instant 2000 halfway
  ASSERT_EQ(outs.size(), 2u);
  EXPECT_TRUE(outs[0].first);
  EXPECT_NEAR(outs[1].x_q24 / 16777216.0, 5000.0, 1e-6);
}

// A half period's change of X beyond 512 counts (2^33 in Q.24: an input at
// half the dither bias changes X by ~557 counts between turnarounds): the
// interpolation's (difference x fraction) product must not overflow. The
// old form, ((xb - xa) * f) >> 30 with f in Q.30, wrapped the int64 product
// and put a +-1024-count glitch into the records.
TEST(SyncLowpass, InterpolatesHalfPeriodChangesBeyond512CountsExactly) {
  for (const double counts_per_half : {511.0, 557.25, 3000.0, -2500.5, 100000.0}) {
    SyncLowpassState st;
    sync_init(st, 1000, 1);
    std::vector<SyncOutput> outs;
    const double half = 2785.515;  // samples
    for (int k = 0; k < 40; ++k) {
      const double t = 123.0 + half * k;
      const auto x = static_cast<std::int64_t>(counts_per_half * k * 16777216.0);
      sync_add(st, SyncSample{static_cast<std::int64_t>(t * 65536.0), x, 0, 0},
               [&](const SyncOutput& o) { outs.push_back(o); });
    }
    ASSERT_GE(outs.size(), 100u);
    for (std::size_t i = 1; i < outs.size(); ++i) {
      // A linear X: every 1000-sample record has the same increment (to the
      // Q.30 fraction's resolution: 2^-30 of the difference at each of the two instants).
      const double expected = counts_per_half * 1000.0 / half;
      EXPECT_NEAR(outs[i].x_q24 / 16777216.0, expected, 1e-5 + 2.5e-9 * std::fabs(counts_per_half))
          << counts_per_half << " counts per half period, record " << i;
    }
  }
}
