#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rlg/fw/updown_counter.hpp"

using namespace rlg::fw;

namespace {
constexpr double kTwoPi = 6.283185307179586;
void sample(double psi, std::int16_t& x, std::int16_t& y, double noise = 0, std::mt19937* g = nullptr) {
  std::normal_distribution<double> n(0, 1);
  x = static_cast<std::int16_t>(std::lround(6000 * std::sin(psi) + (g ? noise * n(*g) : 0)));
  y = static_cast<std::int16_t>(std::lround(6000 * std::cos(psi) + (g ? noise * n(*g) : 0)));
}
}  // namespace

TEST(UpDownCounter, CountsFourPerFringeBothWays) {
  UpDownCounterState st;
  std::int16_t x, y;
  const double psi0 = 0.3;
  sample(psi0, x, y);
  st.quadrant = counter_quadrant(x, y, 0, 0);
  st.count_x4 = st.quadrant;
  // 25.3 fringes up at 0.4 rad per sample, then 40.7 down.
  double psi = psi0;
  for (; psi < psi0 + 25.3 * kTwoPi; psi += 0.4) {
    sample(psi, x, y);
    counter_step(st, counter_quadrant(x, y, 0, 0));
  }
  const double top = psi;
  EXPECT_NEAR(static_cast<double>(st.count_x4), 4 * top / kTwoPi, 1.0);
  for (; psi > top - 40.7 * kTwoPi; psi -= 0.4) {
    sample(psi, x, y);
    counter_step(st, counter_quadrant(x, y, 0, 0));
  }
  EXPECT_NEAR(static_cast<double>(st.count_x4), 4 * psi / kTwoPi, 1.0);
  EXPECT_EQ(st.skips, 0u);
}

TEST(UpDownCounter, NoiseChatterAtAQuadrantEdgeCancels) {
  std::mt19937 g(3);
  UpDownCounterState st;
  std::int16_t x, y;
  sample(0.0, x, y, 50, &g);
  st.quadrant = counter_quadrant(x, y, 0, 0);
  st.count_x4 = 0;
  int moves = 0;
  for (int i = 0; i < 100000; ++i) {  // sitting on the ch1 zero crossing with noise
    sample(0.0, x, y, 50, &g);
    moves += counter_step(st, counter_quadrant(x, y, 0, 0)) != 0;
  }
  EXPECT_GT(moves, 1000);                  // it does chatter
  EXPECT_LE(std::llabs(st.count_x4), 1);   // but never walks away
}

TEST(UpDownCounter, TwoQuadrantJumpIsFlaggedNotCounted) {
  UpDownCounterState st;
  st.quadrant = 0;
  EXPECT_EQ(counter_step(st, 2), 0);
  EXPECT_EQ(st.skips, 1u);
  EXPECT_EQ(counter_step(st, 3), 1);
  EXPECT_EQ(counter_step(st, 2), -1);
  EXPECT_EQ(st.count_x4, 0);
}

TEST(UpDownCounter, TableFastPathEqualsTheReferenceForEveryTransition) {
  for (std::uint32_t prev = 0; prev < 4; ++prev) {
    for (std::uint32_t code = 0; code < 4; ++code) {
      UpDownCounterState fast, ref;
      fast.quadrant = prev;               // the fast path keeps codes
      ref.quadrant = code_quadrant(prev);  // the reference keeps quadrants
      counter_step_code(fast, code);
      counter_step(ref, code_quadrant(code));
      EXPECT_EQ(fast.count_x4, ref.count_x4) << prev << "->" << code;
      EXPECT_EQ(fast.skips, ref.skips) << prev << "->" << code;
    }
  }
  // And the codes follow sin/cos quadrants.
  EXPECT_EQ(counter_quadrant(100, 100, 0, 0), 0u);
  EXPECT_EQ(counter_quadrant(100, -100, 0, 0), 1u);
  EXPECT_EQ(counter_quadrant(-100, -100, 0, 0), 2u);
  EXPECT_EQ(counter_quadrant(-100, 100, 0, 0), 3u);
}
