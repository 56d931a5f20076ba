// An hour of each gyro with the right calibration in force: not one record
// flagged dynamic_lockin or calibration_mismatch (the false-alarm bounds of
// issue 21: paper-noisy for the lock-in detector, paper, paper-noisy and
// 12 bit for the calibration check). Label slow: about 3 min each.
#include <gtest/gtest.h>

#include <cstdio>

#include "fw_sim_harness.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg;
namespace sb = rlg::fw::status_bits;

class IntegrityHour : public ::testing::TestWithParam<int> {};

TEST_P(IntegrityHour, NoFalseLockOrMismatchWithTheRightCalibration) {
  sim::Scenario s = sim::load_scenario(GetParam() == 1 ? "paper-noisy" : "paper");
  if (GetParam() == 2) s.adc_bits = 12;
  s.duration_s = 3600;
  fw::PipelineConfig cfg = test::config_for(s, 1.0);
  cfg.compensation = test::truth_calibration(s);
  const test::HarnessResult h = test::run_firmware(s, cfg);
  ASSERT_EQ(h.init_status, fw::Status::Ok);
  std::size_t lock = 0, mismatch = 0, unflagged = 0;
  for (const auto& r : h.records) {
    lock += (r.status & sb::kDynamicLockin) != 0;
    mismatch += (r.status & sb::kCalibrationMismatch) != 0;
    unflagged += r.status == 0;
  }
  std::printf("  %s%s, 1 h at 1 record/s: %zu records, %zu unflagged, %zu dynamic_lockin, %zu calibration_mismatch\n",
              s.name.c_str(), GetParam() == 2 ? " (12 bit)" : "", h.records.size(), unflagged, lock, mismatch);
  EXPECT_GE(h.records.size(), 3590u);
  EXPECT_GE(unflagged, 3590u);
  EXPECT_EQ(lock, 0u);
  EXPECT_EQ(mismatch, 0u);
}

INSTANTIATE_TEST_SUITE_P(Gyros, IntegrityHour, ::testing::Values(0, 1, 2), [](const ::testing::TestParamInfo<int>& p) {
  return p.param == 0 ? std::string("paper") : p.param == 1 ? std::string("paper_noisy") : std::string("adc12");
});
