// Records independent of the block size: the same samples give the same
// records, every field and the status word included, whatever blocks the
// ADC delivers them in, on captures that hold every condition the firmware
// flags (a clip, a dead channel, a burst of noise, counter skips, sample
// gaps, the dither stopping and starting again) and at the block sizes of
// the boards (1, 7, 64, 512 for the STM32H7, 1000, 1024 for the host) and in
// random partitions.
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "disturbed_capture.hpp"
#include "fw_sim_harness.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg;
namespace sb = rlg::fw::status_bits;
using test::Fault;

namespace {

/// 6 s of the paper's gyro with one of each fault, the dither stopping for
/// 0.3 s at 4.2 s (ringing down and up with 20 ms).
test::DisturbedCapture every_condition() {
  sim::Scenario s = sim::load_scenario("paper");
  s.duration_s = 6.0;
  s.dither_outages = {sim::DitherOutage{4.2, 0.3, 0.02}};
  return test::disturb(s, test::simulate(s),
                       {Fault{Fault::Kind::Rail, 1, 1.5, 0.010},
                        Fault{Fault::Kind::Dead, 2, 2.2, 0.050},
                        Fault{Fault::Kind::Noise, 0, 2.9, 0.002},
                        Fault{Fault::Kind::Skip, 0, 3.1, 0}, Fault{Fault::Kind::Skip, 0, 3.1005, 0},
                        Fault{Fault::Kind::Skip, 0, 3.31, 0},
                        Fault{Fault::Kind::Gap, 0, 3.5, 0.020},
                        Fault{Fault::Kind::Gap, 0, 3.8, 3.5e-6},
                        Fault{Fault::Kind::Gap, 0, 5.5, 1.0}});
}

std::uint32_t all_bits(const std::vector<fw::OutputRecord>& r) {
  std::uint32_t b = 0;
  for (const auto& x : r) b |= x.status;
  return b;
}

}  // namespace

TEST(BlockInvariance, EveryConditionGivesTheSameRecordsInEveryBlockPartition) {
  const test::DisturbedCapture c = every_condition();
  for (const double rate : {100.0, 1000.0}) {
    SCOPED_TRACE(rate);
    fw::PipelineConfig cfg = test::config_for(sim::load_scenario("paper"), rate);
    const test::FirmwareRun ref = test::run_capture(c, cfg, test::Partition{1024});
    ASSERT_GT(ref.records.size(), static_cast<std::size_t>(4.9 * rate));
    // The capture holds what it should: each condition is flagged somewhere.
    const std::uint32_t bits = all_bits(ref.records);
    for (const auto& [bit, name] : {std::pair{sb::kAdcClip, "adc_clip"}, std::pair{sb::kSignalLossCh2, "signal_loss_ch2"},
                                    std::pair{sb::kDitherStopped, "dither_stopped"}, std::pair{sb::kSampleGap, "sample_gap"},
                                    std::pair{sb::kCounterSkip, "counter_skip"},
                                    std::pair{sb::kCrossingRejected, "crossing_rejected"},
                                    std::pair{sb::kNoTurnaroundSync, "no_turnaround_sync"},
                                    std::pair{sb::kFrontEndNotReady, "front_end_not_ready"},
                                    std::pair{sb::kSettling, "settling"}}) {
      EXPECT_NE(bits & bit, 0u) << name << " never raised: the capture does not test it";
    }
    for (const test::Partition p : {test::Partition{1}, test::Partition{7}, test::Partition{64}, test::Partition{512},
                                    test::Partition{1000}, test::Partition{0, 1}, test::Partition{0, 2}}) {
      SCOPED_TRACE(p.name());
      const test::FirmwareRun run = test::run_capture(c, cfg, p);
      ASSERT_EQ(run.records.size(), ref.records.size());
      std::size_t differ = 0;
      for (std::size_t i = 0; i < run.records.size(); ++i) {
        if (run.records[i] == ref.records[i]) continue;
        if (++differ <= 5) {
          const auto& a = run.records[i];
          const auto& b = ref.records[i];
          ADD_FAILURE() << "record " << a.sequence << " (end " << a.end_sample << "): status 0x" << std::hex << a.status
                        << " vs 0x" << b.status << std::dec << ", X " << a.x_q24 << " vs " << b.x_q24 << ", crossings "
                        << a.crossings << " vs " << b.crossings;
        }
      }
      EXPECT_EQ(differ, 0u);
      std::printf("  %6.0f records/s, %-26s %zu records, %llu blocks: identical to 1024-pair blocks\n", rate,
                  p.name().c_str(), run.records.size(), static_cast<unsigned long long>(run.blocks));
    }
  }
}

// A condition is charged to the period that holds its samples, not to the
// period of the block's first sample: a clip of 20 samples at the end of a
// 1024-pair block flags the record whose period holds them.
TEST(BlockInvariance, AClipIsChargedToThePeriodOfItsSamples) {
  sim::Scenario s = sim::load_scenario("paper");
  s.duration_s = 2.0;
  // 1000 records/s: 2000 samples a period. The clip lies in samples
  // [1,200,500, 1,200,520): the period ending at 1,202,000, in the second
  // half of the 1024-pair block that starts at 1,199,104.
  const test::DisturbedCapture c = test::disturb(s, test::simulate(s), {Fault{Fault::Kind::Rail, 1, 0.60025, 1e-5}});
  const fw::PipelineConfig cfg = test::config_for(s, 1000.0);
  const test::FirmwareRun run = test::run_capture(c, cfg, test::Partition{1024});
  std::size_t clipped = 0;
  for (const auto& r : run.records) {
    const bool holds = r.end_sample == 1'202'000;
    EXPECT_EQ((r.status & sb::kAdcClip) != 0, holds) << "record ending at " << r.end_sample;
    clipped += (r.status & sb::kAdcClip) != 0;
  }
  EXPECT_EQ(clipped, 1u);
}
