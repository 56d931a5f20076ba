// Long runs (labelled "slow": part of the release test run, skipped by the
// sanitizer preset).
#include <gtest/gtest.h>

#include <vector>

#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"
#include "rlg/sim/validation.hpp"
#include "sim_test_util.hpp"

using namespace rlg::sim;

TEST(LongRuns, TenMinuteDefaultRunHasTheTheoreticalLockInArw) {
  // Theory: lock-in rate times sqrt(2 pi / |psi''|) per crossing, random phase,
  // 2 f_d crossings per second: 1.87e-3 deg/sqrt(h) for the paper gyro.
  Scenario s = load_scenario("paper");
  s.duration_s = 600;
  const ValidationReport r = test_util::run_and_validate(s);
  RecordProperty("arw_deg_rt_h", std::to_string(r.arw_deg_rt_h));
  EXPECT_NEAR(r.arw_theory_deg_rt_h, 1.87e-3, 0.01e-3);
  EXPECT_NEAR(r.arw_deg_rt_h / 1.87e-3, 1.0, 0.30) << r.arw_deg_rt_h;
  EXPECT_EQ(r.crossings, 2 * 359 * 600);
}
