#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "rlg/fw/crossing_error.hpp"

using namespace rlg::fw;

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr std::uint32_t kMask = kRingSamples - 1;
constexpr double kAmp = 30000;  // codes: fine quantisation (the simulator tests cover noisy 14-bit data)

/// A ring holding a harmonic dither turnaround: psi(n) = psi_c + D cos(w (n - n0)) + r (n - n0)
/// (a maximum when D > 0), ideal photodiodes of amplitude kAmp codes.
struct Scene {
  std::vector<RingEntry> ring = std::vector<RingEntry>(kRingSamples);
  double n0, D, w, psi_c;
  Scene(double n0_, double D_, double w_, double psi_c_, double rate = 0) : n0(n0_), D(D_), w(w_), psi_c(psi_c_) {
    for (std::uint32_t k = 0; k < kRingSamples; ++k) {
      const double n = static_cast<double>(k);
      const double psi = psi_c + D * std::cos(w * (n - n0)) + rate * (n - n0);
      RingEntry& e = ring[k];
      e.ch1 = static_cast<std::int16_t>(std::lround(kAmp * std::sin(psi)));
      e.ch2 = static_cast<std::int16_t>(std::lround(kAmp * std::cos(psi)));
      e.count_lo = static_cast<std::int32_t>(std::floor(4 * psi / kTwoPi));
    }
  }
};

FrontEndCorrection ideal() {
  FrontEndCorrection c;
  c.gain1 = c.gain2 = static_cast<std::int32_t>(std::lround(274877906944.0 / kAmp));
  c.valid = true;
  return c;
}

/// The tables for T = 680, stride 4 (the 2 MHz default), the 14-bit ADC.
std::unique_ptr<CrossingTables> tables(std::uint32_t T = 680, std::uint32_t s = 4, std::uint32_t margin = 16) {
  auto tb = std::make_unique<CrossingTables>();
  EXPECT_TRUE(crossing_error_init(*tb, T, s, margin, 16));
  return tb;
}

CrossingWindow window(std::uint64_t centre, int dir, double half_period, double dd_prev = 0) {
  return CrossingWindow{centre, dir, std::llround(half_period * 65536.0), 0,
                        std::llround(dd_prev / kTwoPi * 281474976710656.0)};
}

}  // namespace

// A harmonic dither turnaround is the model itself: the dither-free phase is
// psi_c to the quantisation's 1e-5 rad (the degree-6 polynomial the unit had
// was 2e-3 off here), psi'' to 1e-6, the instant to 0.01 sample.
TEST(CrossingError, RecoversInstantCurvaturePhaseAndDitherFreeAngle) {
  const auto tb = tables();
  std::vector<std::int32_t> scratch(2 * CrossingTables::kMaxJ + 1);
  const double half_period = 2785.5;  // samples
  const double w = M_PI / half_period;
  int n = 0;
  for (double frac : {0.0, 0.3, -0.45, 1.2}) {
    for (double D : {+418.0, -418.0}) {
      for (double dd_prev : {0.0, std::fabs(D) * w * w}) {
        const double n0 = 2000 + frac;
        Scene sc(n0, D, w, 1234.567);
        const auto r = crossing_analyse(*tb, sc.ring.data(), kMask, window(2003, D > 0 ? -1 : +1, half_period, dd_prev),
                                        sc.ring[2003].count_lo, ideal(), true, scratch.data());
        SCOPED_TRACE(::testing::Message() << "offset " << frac << ", D " << D << ", previous psi'' " << dd_prev);
        ASSERT_TRUE(r.valid);
        ++n;
        EXPECT_EQ(r.direction, D > 0 ? -1 : +1);
        // Without a previous turnaround the window is half the widest (no unwrap prediction).
        EXPECT_EQ(r.half_width, dd_prev > 0 ? 680U : 320U);  // the widest level within J / 2 = 85: 80 points
        EXPECT_NEAR(r.t0_q16 / 65536.0, n0, 0.01) << "samples";
        const double psi_dd = r.dd_q48 / 281474976710656.0 * kTwoPi;
        EXPECT_NEAR(psi_dd / (-D * w * w), 1.0, dd_prev > 0 ? 1e-6 : 1e-5);
        const double phase = r.phase_q32 / 4294967296.0 * kTwoPi;
        EXPECT_NEAR(phase, 1234.567 + D, 1e-4) << "rad";
        // Dither-free: the dither's centre, at the centre sample (within 8 samples of the trigger's).
        EXPECT_NEAR(r.dither_free_q32 / 4294967296.0 * kTwoPi, 1234.567, dd_prev > 0 ? 5e-5 : 5e-4) << "rad";
        EXPECT_LE(r.centre > 2003 ? r.centre - 2003 : 2003 - r.centre, 8U);
        EXPECT_LE(std::fabs(static_cast<double>(r.centre) - n0), 1.0) << "the refined centre";
        // S = sqrt(2 pi / |psi''|) in samples, and the eq. 5 terms.
        const double S = std::sqrt(kTwoPi / std::fabs(D * w * w));
        EXPECT_NEAR(r.s_q16 / 65536.0 / S, 1.0, 1e-5);
        const double sh1 = std::sin(1234.567 + D), sh2 = std::cos(1234.567 + D);
        const double p1 = D > 0 ? S * sh1 : S * sh2;
        const double p2 = D > 0 ? S * sh2 : -S * sh1;
        EXPECT_NEAR(r.p1_q16 / 65536.0, p1, 2e-3);
        EXPECT_NEAR(r.p2_q16 / 65536.0, p2, 2e-3);
      }
    }
  }
  EXPECT_EQ(n, 16);
}

// The dither-free phase depends on w: c0 = phi(0) - B moves by 2 B dw / w.
// A half period 1e-5 off moves it by 2 x 418 x 1e-5 rad: the estimator uses
// the measured half period, not the nominal one.
TEST(CrossingError, DitherFreePhaseFollowsTheHalfPeriodAsTheModelSays) {
  const auto tb = tables();
  std::vector<std::int32_t> scratch(2 * CrossingTables::kMaxJ + 1);
  const double H = 2785.5, w = M_PI / H, D = 418.0;
  Scene sc(2000, D, w, 1234.567);
  const auto at = [&](double h) {
    const auto r = crossing_analyse(*tb, sc.ring.data(), kMask, window(2000, -1, h, D * w * w), sc.ring[2000].count_lo,
                                    ideal(), true, scratch.data());
    EXPECT_TRUE(r.valid);
    return r.dither_free_q32 / 4294967296.0 * kTwoPi;
  };
  const double d = at(H * (1 + 1e-5)) - at(H);
  // B (the cosine's coefficient) is +D for a maximum; H larger: w smaller: c0 = phi(0) - B and B ~ curvature / w^2 grows.
  EXPECT_NEAR(d, -2 * D * 1e-5, 0.1 * 2 * D * 1e-5);
}

TEST(CrossingError, RefusesAWindowWithoutATurnaround) {
  const auto tb = tables();
  std::vector<std::int32_t> scratch(2 * CrossingTables::kMaxJ + 1);
  Scene sc(2000, 0.0, 0.001, 1.0, 0.3);  // a plain ramp: no extreme
  const auto r = crossing_analyse(*tb, sc.ring.data(), kMask, window(2000, 0, 2785.5), sc.ring[2000].count_lo, ideal(),
                                  true, scratch.data());
  EXPECT_FALSE(r.valid);
}

TEST(CrossingError, TablesRefuseSizesOutOfRange) {
  CrossingTables tb;
  EXPECT_FALSE(crossing_error_init(tb, 680, 3, 16, 14));   // T not a multiple of the stride
  EXPECT_FALSE(crossing_error_init(tb, 1028, 4, 16, 14));  // 257 points per side
  EXPECT_FALSE(crossing_error_init(tb, 680, 0, 16, 14));
  EXPECT_FALSE(crossing_error_init(tb, 680, 4, 16, 17));
  EXPECT_TRUE(crossing_error_init(tb, 1024, 4, 16, 14));
  EXPECT_EQ(tb.levels, 31U);  // 16, 24, ..., 248, 256
  EXPECT_EQ(tb.level[tb.levels - 1].J, 256U);
}

// The analysis kernel (the fold about the centre in three register passes,
// the 32-bit correction products) against its plain reference form (the
// saturating correction on every point, the seven dot products over the
// unfolded window): the same result, field for field. Fold lengths J = 1, 3,
// 8, 11 (the loops' tails), 16, 85, 170, 256 at strides 1, 2, 4; random
// turnaround offsets, phases, amplitudes and input rates (seeded); the edge
// inputs: offsets beyond the fast correction's range (2^30 in Q.8), codes at
// full scale (clipped), a quadrature and gains at the limit of the 32-bit
// path, a phase beyond the fold's +-64 fringes, a zero half period, and a
// window that shrinks for a turnaround far off the dither extreme.
TEST(CrossingError, KernelEqualsTheReferenceBitForBit) {
  std::vector<std::int32_t> s1(2 * CrossingTables::kMaxJ + 1), s2(2 * CrossingTables::kMaxJ + 1);
  std::uint64_t seed = 0x9E3779B97F4A7C15ULL;
  const auto rnd = [&seed]() {  // uniform in [0, 1)
    seed ^= seed << 13;
    seed ^= seed >> 7;
    seed ^= seed << 17;
    return static_cast<double>(seed >> 11) / 9007199254740992.0;
  };
  int compared = 0, valid = 0;
  struct Size {
    std::uint32_t J, s;
  };
  for (const Size z : {Size{1, 4}, Size{3, 4}, Size{8, 2}, Size{11, 1}, Size{16, 4}, Size{85, 4}, Size{170, 4},
                       Size{170, 2}, Size{256, 4}, Size{256, 1}}) {
    CrossingTables tb;
    ASSERT_TRUE(crossing_error_init(tb, z.J * z.s, z.s, 16, 16));
    const double T = z.J * z.s;
    for (int trial = 0; trial < 24; ++trial) {
      const double H = 4 * T + 20 + 3000 * rnd();
      const double w = M_PI / H;
      double D = (rnd() < 0.5 ? -1 : 1) * (40 + 600 * rnd());
      const double frac = 6 * rnd() - 3;
      const double rate = trial % 5 == 4 ? 0.9 : (trial % 7 == 3 ? 0.02 * rnd() : 0.0);
      if (trial == 5) D = -3000;  // the phase runs beyond the fold's range
      Scene sc(2000 + frac, D, w, 100 * rnd(), rate);
      FrontEndCorrection c = ideal();
      const int kind = trial % 6;
      if (kind == 1) {
        c.off1_q8 = 37 * 256 + 11;
        c.off2_q8 = -12 * 256;
        c.tan_q30 = 1 << 22;
      }
      if (kind == 2) c.off1_q8 = (1 << 30) + 5;  // beyond the 32-bit path's range
      if (kind == 3) {
        c.gain1 = c.gain2 = (std::int32_t{1} << 30);  // amplitudes of a few codes: every code saturates the Q.28 range
        c.sec_q30 = (1 << 30) + (1 << 29);
        c.tan_q30 = -(1 << 29) - 7;
      }
      if (kind == 4) {
        for (auto& e : sc.ring) e.ch1 = e.ch1 > 29000 ? 32767 : (e.ch1 < -29000 ? -32768 : e.ch1);  // clipped at full scale
      }
      const double hp = trial == 7 ? 0.0 : H * (1 + 1e-4 * (rnd() - 0.5));
      const double dd_prev = trial % 3 == 0 ? 0.0 : std::fabs(D) * w * w * (1 + 0.01 * (rnd() - 0.5));
      for (int dir : {0, -1, +1}) {
        CrossingWindow win = window(2003, dir, hp, dd_prev);
        if (trial % 4 == 1) win.turn_offset_q16 = std::llround((T / 4 + 40 * rnd()) * 65536.0);  // a shrunk window
        const auto a = crossing_analyse(tb, sc.ring.data(), kMask, win, sc.ring[2003].count_lo, c, trial % 8 != 6,
                                        s1.data());
        const auto b = crossing_analyse_ref(tb, sc.ring.data(), kMask, win, sc.ring[2003].count_lo, c, trial % 8 != 6,
                                            s2.data());
        SCOPED_TRACE(::testing::Message() << "J " << z.J << ", stride " << z.s << ", trial " << trial << ", direction "
                                          << dir);
        ASSERT_EQ(a.valid, b.valid);
        ++compared;
        if (!a.valid) continue;
        ++valid;
        EXPECT_EQ(a.t0_q16, b.t0_q16);
        EXPECT_EQ(a.centre, b.centre);
        EXPECT_EQ(a.half_width, b.half_width);
        EXPECT_EQ(a.direction, b.direction);
        EXPECT_EQ(a.dd_q48, b.dd_q48);
        EXPECT_EQ(a.s_q16, b.s_q16);
        EXPECT_EQ(a.sin_h1_q30, b.sin_h1_q30);
        EXPECT_EQ(a.sin_h2_q30, b.sin_h2_q30);
        EXPECT_EQ(a.phase_q32, b.phase_q32);
        EXPECT_EQ(a.dither_free_q32, b.dither_free_q32);
        EXPECT_EQ(a.p1_q16, b.p1_q16);
        EXPECT_EQ(a.p2_q16, b.p2_q16);
      }
    }
  }
  EXPECT_EQ(compared, 10 * 24 * 3);
  EXPECT_GT(valid, compared / 4);
}

// The fine phase anchored on the count: in its own quadrant, the turn
// nearest the counted one, whatever the count's quadrant; a count two
// quadrants off (a counter skip counted as nothing) anchors two up, so a
// run of samples keeps one fixed offset and its phase steps are the fine
// phase's (the fringe is never left to the noise).
TEST(CrossingError, TheFinePhaseAnchorsOnItsOwnQuadrantNearestTheCount) {
  for (const std::int64_t count : {-9LL, -1LL, 0LL, 5LL, 1'000'003LL}) {
    for (std::uint32_t q = 0; q < 4; ++q) {
      for (const std::uint32_t within : {1U << 20, 1U << 29, (1U << 30) - (1U << 20)}) {
        const std::uint32_t bam = (q << 30) + within;
        const std::int64_t phase = anchored_phase_q32(count, bam);
        EXPECT_EQ(static_cast<std::uint32_t>(phase), bam);  // the fine phase itself, mod a fringe
        const std::int64_t quadrant = phase >> 30;          // floor, in counts
        const std::int64_t d = quadrant - count;
        EXPECT_GE(d, -1) << count << " " << q;
        EXPECT_LE(d, 2) << count << " " << q;
        EXPECT_EQ(static_cast<std::uint32_t>(quadrant) & 3U, q);
      }
    }
  }
  // A count two quadrants behind its samples, with the fine phase drifting
  // across a quadrant boundary and back: every step of the anchored phase is
  // the fine phase's step.
  const std::int64_t count = 40;  // quadrant 0, the samples in quadrant 2
  std::int64_t last = anchored_phase_q32(count, 2U << 30);
  for (int k = 1; k < 200; ++k) {
    const std::uint32_t bam = (2U << 30) + static_cast<std::uint32_t>((k % 50 - 25) * (1 << 24));
    const std::int64_t phase = anchored_phase_q32(count + (k % 50 > 25 ? 1 : 0), bam);
    const std::int64_t step = phase - last;
    EXPECT_LT(step < 0 ? -step : step, std::int64_t{1} << 31) << k;  // never a fringe jump
    last = phase;
  }
}
