#include <gtest/gtest.h>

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
