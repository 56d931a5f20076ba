#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rlg/sim/fastmath.hpp"
#include "rlg/sim/rng.hpp"

using namespace rlg::sim;

TEST(FastMath, SinCosMatchesLibmToARoundingOverTheRangeUsed) {
  // Beat phases up to ~1e6 rad (the simulator keeps them reduced below that).
  double worst = 0;
  Xoshiro256pp g(7, 0);
  for (int i = 0; i < 200000; ++i) {
    const double x = (g.uniform() * 2 - 1) * std::pow(10.0, 6.0 * g.uniform());
    const auto sc = fastmath::sincos(x);
    worst = std::max({worst, std::fabs(sc.sin - std::sin(x)), std::fabs(sc.cos - std::cos(x))});
  }
  EXPECT_LT(worst, 4e-15);  // a few ulp of 1, whatever |x| up to 1e6
}

TEST(FastMath, HalfRangeAndSmallAtan) {
  double worst = 0;
  for (int i = -1000; i <= 1000; ++i) {
    const double x = 1.5707963267948966 * i / 1000.0;
    const auto sc = fastmath::sincos_half_range(x);
    worst = std::max({worst, std::fabs(sc.sin - std::sin(x)), std::fabs(sc.cos - std::cos(x))});
  }
  EXPECT_LT(worst, 1e-15);
  for (double x = -0.05; x <= 0.05; x += 0.001) EXPECT_NEAR(fastmath::atan_small(x), std::atan(x), 1e-17);
}

TEST(Rng, StreamsAreReproducibleAndIndependent) {
  Xoshiro256pp a(42, 1), b(42, 1), c(42, 2);
  int same = 0;
  for (int i = 0; i < 1000; ++i) {
    const auto x = a();
    EXPECT_EQ(x, b());
    same += x == c() ? 1 : 0;
  }
  EXPECT_EQ(same, 0);
}

TEST(Rng, ZigguratIsStandardNormal) {
  Xoshiro256pp g(123, 0);
  NormalZiggurat n;
  constexpr int kN = 4000000;
  double s1 = 0, s2 = 0, s4 = 0;
  int beyond3 = 0, beyond4 = 0;
  for (int i = 0; i < kN; ++i) {
    const double x = n(g);
    s1 += x;
    s2 += x * x;
    s4 += x * x * x * x;
    beyond3 += std::fabs(x) > 3.0;
    beyond4 += std::fabs(x) > 4.0;
  }
  const double mean = s1 / kN;
  const double var = s2 / kN - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5 * std::sqrt(1.0 / kN));
  EXPECT_NEAR(var, 1.0, 5 * std::sqrt(2.0 / kN));
  EXPECT_NEAR(s4 / kN, 3.0, 5 * std::sqrt(96.0 / kN));
  // P(|x| > 3) = 2.6998e-3, P(|x| > 4) = 6.334e-5 (the tail path is exercised).
  EXPECT_NEAR(beyond3 / double(kN), 2.6998e-3, 5 * std::sqrt(2.6998e-3 / kN));
  EXPECT_NEAR(beyond4 / double(kN), 6.334e-5, 5 * std::sqrt(6.334e-5 / kN));
}
