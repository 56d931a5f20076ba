#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "rlg/fw/frontend_filter.hpp"

using namespace rlg::fw;

namespace {

struct Truth {
  double o1, o2, a1, a2, eps;
};

/// Feed points of a Lissajous ellipse with noise, the phase advancing
/// irregularly (as a dithered beat does), until the estimator solves.
void feed(FrontEndState& st, const Truth& t, double noise, std::mt19937& g) {
  std::normal_distribution<double> n(0, noise);
  double psi = 0.1;
  for (int i = 0; i < 40000 && st.solves == 0; ++i) {
    psi += 0.37 + 0.3 * std::sin(i * 0.001);
    const auto x = static_cast<std::int16_t>(std::lround(t.o1 + t.a1 * std::sin(psi) + n(g)));
    const auto y = static_cast<std::int16_t>(std::lround(t.o2 + t.a2 * std::cos(psi + t.eps) + n(g)));
    frontend_accumulate(st, x, y);
    frontend_step(st);
  }
}

}  // namespace

TEST(FrontEndFilter, EstimatesOffsetsGainsAndQuadratureError) {
  std::mt19937 g(5);
  for (const Truth t : {Truth{98.3, -65.5, 6553.6, 6389.8, 0.5 * M_PI / 180},
                        Truth{-300, 420, 5000, 5600, 2.0 * M_PI / 180},
                        Truth{0, 0, 1500, 1400, -1.0 * M_PI / 180}}) {
    FrontEndState st;
    frontend_init(st, 14);
    feed(st, t, 2.5, g);
    ASSERT_TRUE(st.corr.valid);
    EXPECT_NEAR(st.corr.off1_q8 / 256.0, t.o1, 0.1);
    EXPECT_NEAR(st.corr.off2_q8 / 256.0, t.o2, 0.1);
    EXPECT_NEAR(st.corr.amp1_codes / t.a1, 1.0, 1e-4);
    EXPECT_NEAR(st.corr.amp2_codes / t.a2, 1.0, 1e-4);
    EXPECT_NEAR(st.corr.quad_error_rad, t.eps, 1e-4);
    // The correction maps a sample back onto the unit circle at its phase.
    double worst = 0;
    for (double psi = 0; psi < 6.28; psi += 0.01) {
      const auto x = static_cast<std::int16_t>(std::lround(t.o1 + t.a1 * std::sin(psi)));
      const auto y = static_cast<std::int16_t>(std::lround(t.o2 + t.a2 * std::cos(psi + t.eps)));
      std::int32_t s = 0, c = 0;
      frontend_apply(st.corr, x, y, s, c);
      worst = std::max(worst, std::fabs(std::atan2(s / 1073741824.0, c / 1073741824.0) - std::atan2(std::sin(psi), std::cos(psi))));
    }
    EXPECT_LT(worst, 5e-4);  // rad, with one code of quantisation at 1400 codes amplitude
  }
}

TEST(FrontEndFilter, FlagsALostChannelAndKeepsTheOldCorrection) {
  std::mt19937 g(6);
  FrontEndState st;
  frontend_init(st, 14);
  feed(st, Truth{10, 20, 6000, 6000, 0}, 2.5, g);
  ASSERT_TRUE(st.corr.valid);
  const auto before = st.corr;
  st.solves = 0;
  feed(st, Truth{10, 20, 6000, 0.0, 0}, 2.5, g);  // channel 2 dead (noise only)
  EXPECT_FALSE(st.loss1);
  EXPECT_TRUE(st.loss2);
  EXPECT_EQ(st.corr.off1_q8, before.off1_q8);
  EXPECT_EQ(st.corr.gain2, before.gain2);
}

#include "kernel_inputs.hpp"

// The window kernel (32-bit squares, one 32x32->64 multiply-accumulate per
// moment, two passes) against frontend_accumulate() on each point: the same
// 14 moments and point count, for windows of 1, 3, 8, 11 and 1024 points at
// strides 1 and 5, anywhere in the ring (wrapping it), on every edge input,
// including codes whose distance from the centre exceeds 2^14 (16-bit rails:
// the kernel's fallback path) and shifted 16-bit moments.
TEST(FrontEndFilter, WindowKernelEqualsTheReferenceBitForBit) {
  std::mt19937 g(21);
  std::uniform_int_distribution<std::uint64_t> start(0, 3 * kRingSamples);
  std::uint64_t windows = 0, fallback_points = 0;
  for (const auto& input : rlg::test::edge_inputs(kRingSamples)) {
    std::vector<RingEntry> ring(kRingSamples);
    for (std::uint32_t k = 0; k < kRingSamples; ++k) ring[k] = RingEntry{input.codes[2 * k], input.codes[2 * k + 1], 0};
    for (const std::uint32_t points : rlg::test::fixed_block_lengths()) {
      for (const std::uint64_t step : {1ULL, 5ULL}) {
        for (int trial = 0; trial < 20; ++trial) {
          SCOPED_TRACE(input.name + ", " + std::to_string(points) + " points, stride " + std::to_string(step));
          FrontEndState fast, ref;
          frontend_init(fast, input.bits);
          frontend_init(ref, input.bits);
          // A centre the moments are taken about, as after a solve.
          fast.cx = ref.cx = trial % 3 == 0 ? 0 : (trial % 3 == 1 ? 107 : -32000);
          fast.cy = ref.cy = trial % 2 == 0 ? 0 : -55;
          const std::uint64_t first = start(g);
          const std::uint64_t last = first + (points - 1) * step;
          frontend_accumulate_window(fast, ring.data(), first, last, step);
          frontend_accumulate_window_ref(ref, ring.data(), first, last, step);
          ASSERT_EQ(fast.n_sub, ref.n_sub);
          ASSERT_EQ(ref.n_sub, points);
          for (int k = 0; k < FrontEndState::kMoments; ++k) ASSERT_EQ(fast.m[k], ref.m[k]) << "moment " << k;
          for (std::uint64_t j = first; j <= last; j += step) {
            const RingEntry& e = ring[j & kRingMask];
            const std::int32_t X = (e.ch1 - fast.cx) >> fast.shift, Y = (e.ch2 - fast.cy) >> fast.shift;
            fallback_points += (X > 16384 || X < -16384 || Y > 16384 || Y < -16384) ? 1 : 0;
          }
          ++windows;
        }
      }
    }
  }
  EXPECT_GT(windows, 1000u);
  EXPECT_GT(fallback_points, 100u);  // the fallback path was exercised
}

namespace {

/// Feed the front end from a generator until its next solve; returns whether one was made.
template <typename Gen>
bool feed_points(FrontEndState& st, Gen&& gen) {
  const std::uint32_t before = st.attempts;
  for (int i = 0; i < 40000 && st.attempts == before; ++i) {
    std::int16_t x = 0, y = 0;
    gen(x, y);
    frontend_accumulate(st, x, y);
    frontend_step(st);
  }
  return st.attempts != before;
}

}  // namespace

// The ellipse verdict: a beat's points lie on their ellipse to the noise
// (rms(rho^2 - 1) ~1e-3), noise's do not (0.5 to 0.7) -- however small the
// noise -- and two channels carrying one signal are no ellipse at all. A
// failed verdict withdraws the correction (no crossing analysed on it) and
// keeps its values; the next good fit restores it.
TEST(FrontEndFilter, JudgesWhetherItsPointsLieOnAnEllipse) {
  std::mt19937 g(8);
  FrontEndState st;
  frontend_init(st, 14);
  feed(st, Truth{98.3, -65.5, 6553.6, 6389.8, 0.5 * M_PI / 180}, 2.5, g);
  ASSERT_TRUE(st.corr.valid);
  EXPECT_FALSE(st.not_ellipse);
  EXPECT_EQ(frontend_status_bits(st), 0u);
  EXPECT_GT(st.fit_residual, 0.0);
  EXPECT_LT(st.fit_residual, 2e-3);
  const FrontEndCorrection good = st.corr;
  struct Noise {
    const char* name;
    double sigma;  // 0: uniform over the 14-bit range
    bool small;    // below the loss threshold: loss bits too
  };
  for (const Noise n : {Noise{"uniform", 0, false}, Noise{"gauss 30 %", 2458, false}, Noise{"gauss 1 %", 82, true}}) {
    SCOPED_TRACE(n.name);
    std::uniform_int_distribution<int> u(-8192, 8191);
    std::normal_distribution<double> gn(0, n.sigma > 0 ? n.sigma : 1);
    ASSERT_TRUE(feed_points(st, [&](std::int16_t& x, std::int16_t& y) {
      x = static_cast<std::int16_t>(n.sigma > 0 ? std::clamp(std::lround(gn(g)), -8192L, 8191L) : u(g));
      y = static_cast<std::int16_t>(n.sigma > 0 ? std::clamp(std::lround(gn(g)), -8192L, 8191L) : u(g));
    }));
    EXPECT_TRUE(st.not_ellipse);
    // Far above the threshold, or no ellipse at all (-1: the small blob off the moments' centre).
    EXPECT_TRUE(st.fit_residual < 0 || st.fit_residual > 1.8 * FrontEndState::kMaxFitResidual) << st.fit_residual;
    EXPECT_FALSE(st.corr.valid);
    EXPECT_EQ(st.corr.gain1, good.gain1);  // withdrawn, not changed
    EXPECT_EQ(frontend_status_bits(st) & rlg::fw::status_bits::kNoValidSignal, rlg::fw::status_bits::kNoValidSignal);
    EXPECT_EQ((frontend_status_bits(st) & rlg::fw::status_bits::kSignalLossCh1) != 0, n.small);
  }
  // One photodiode on both inputs: a line, no ellipse.
  {
    double psi = 0;
    std::normal_distribution<double> gn(0, 2.5);
    ASSERT_TRUE(feed_points(st, [&](std::int16_t& x, std::int16_t& y) {
      psi += 0.37;
      x = static_cast<std::int16_t>(std::lround(6000 * std::sin(psi) + gn(g)));
      y = static_cast<std::int16_t>(std::lround(5900 * std::sin(psi) + gn(g)));
    }));
    EXPECT_TRUE(st.not_ellipse);
    EXPECT_FALSE(st.corr.valid);
  }
  // The beat again: valid, and the verdict cleared.
  st.solves = 0;
  feed(st, Truth{98.3, -65.5, 6553.6, 6389.8, 0.5 * M_PI / 180}, 2.5, g);
  EXPECT_TRUE(st.corr.valid);
  EXPECT_FALSE(st.not_ellipse);
  EXPECT_EQ(frontend_status_bits(st), 0u);
}
