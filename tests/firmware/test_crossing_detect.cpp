#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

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
