// Calibration health on the simulator: with a calibration in force that does
// not fit the gyro (scaled by 0.5 or 2, turned by 30 deg) the records carry
// calibration_mismatch within 60 s and G is visibly wrong; with the right
// one never (the hour-long runs of the paper, paper-noisy and 12-bit gyros
// are in test_integrity_hour, label slow).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "disturbed_capture.hpp"
#include "fw_sim_harness.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg;
namespace sb = rlg::fw::status_bits;

namespace {

constexpr double kCounts = 16777216.0;

fw::CompensationConfig scaled(const fw::CompensationConfig& c, double f, double turn_deg) {
  const double t = turn_deg * 3.14159265358979323846 / 180;
  const double a = static_cast<double>(c.a_q40), b = static_cast<double>(c.b_q40);
  fw::CompensationConfig out = c;
  out.a_q40 = std::llround(f * (a * std::cos(t) + b * std::sin(t)));
  out.b_q40 = std::llround(f * (-a * std::sin(t) + b * std::cos(t)));
  return out;
}

}  // namespace

TEST(CalibrationHealth, AWrongCalibrationIsFlaggedWithinAMinuteAndTheRightOneNot) {
  for (const char* gyro : {"paper", "paper-noisy"}) {
    for (const double rate : {1.0, 100.0}) {
      sim::Scenario s = sim::load_scenario(gyro);
      s.duration_s = 90;
      const fw::CompensationConfig right = test::truth_calibration(s);
      const std::vector<std::int16_t> codes = test::simulate(s);
      const test::DisturbedCapture c = test::disturb(s, codes, {});
      struct Case {
        const char* name;
        fw::CompensationConfig cal;
        bool wrong;
      };
      double right_scatter = 0;
      for (const Case& k : {Case{"right", right, false}, Case{"scaled by 0.5", scaled(right, 0.5, 0), true},
                            Case{"scaled by 2", scaled(right, 2, 0), true}, Case{"turned 30 deg", scaled(right, 1, 30), true}}) {
        SCOPED_TRACE(std::string(gyro) + ", " + std::to_string(rate) + " records/s, " + k.name);
        fw::PipelineConfig cfg = test::config_for(s, rate);
        cfg.compensation = k.cal;
        const test::FirmwareRun run = test::run_capture(c, cfg);
        double first = -1;
        std::size_t after = 0, flagged_after = 0;
        double s2 = 0, m = 0;
        int n = 0;
        for (const auto& r : run.records) {
          const double t = static_cast<double>(r.end_sample) / s.sample_rate_hz;
          const bool mis = (r.status & sb::kCalibrationMismatch) != 0;
          if (mis && first < 0) first = t;
          if (first >= 0) {
            ++after;
            flagged_after += mis;
          }
          if (t > 2 && (r.status & ~sb::kCalibrationMismatch) == 0) {
            const double g = r.g_q24 / kCounts;
            m += g;
            s2 += g * g;
            ++n;
          }
        }
        const double scatter = std::sqrt(s2 / n - (m / n) * (m / n));  // G about its mean (the input)
        if (!k.wrong) right_scatter = scatter;
        std::printf("  %-11s %3.0f records/s, calibration %-13s calibration_mismatch from %s; G scatter %.4f count "
                    "(right calibration %.4f)\n",
                    gyro, rate, k.name, first < 0 ? "never" : (std::to_string(first).substr(0, 5) + " s").c_str(),
                    scatter, right_scatter);
        if (k.wrong) {
          EXPECT_GE(first, 0.0);
          EXPECT_LE(first, 60.0);
          EXPECT_GE(flagged_after, after * 9 / 10);  // it stays
          EXPECT_GT(scatter, 2 * right_scatter);     // and G is visibly wrong
        } else {
          EXPECT_LT(first, 0.0);
        }
      }
    }
  }
}
