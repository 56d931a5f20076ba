#include <gtest/gtest.h>

#include <cmath>

#include <set>
#include <string>

#include "rlg/fw/pipeline_config.hpp"

using namespace rlg::fw;

TEST(Config, DefaultsAreValidAndDerive) {
  PipelineConfig c;
  DerivedConfig d{};
  ASSERT_EQ(validate(c, d), Status::Ok);
  EXPECT_EQ(d.output_period_samples, 2'000'000u);
  // The turnaround fit: the +-45 deg of dither phase (2786 / 4 = 696 samples) less 8 us, every 4th sample.
  EXPECT_EQ(d.window_half_width, 680u);
  EXPECT_EQ(d.window_stride, 4u);
  EXPECT_EQ(d.window_margin, 16u);
  EXPECT_EQ(d.window_reach, 696u);
  EXPECT_EQ(d.frontend_half_width, 320u);  // the front end's moments: 160 us as before
  EXPECT_EQ(d.half_period_samples_nominal, 2786u);  // 2 MHz / 718 Hz
  EXPECT_EQ(d.code_max, 8191);
  EXPECT_EQ(d.code_min, -8192);
  c.output_rate_millihz = 100'000;  // 100 Hz
  ASSERT_EQ(validate(c, d), Status::Ok);
  EXPECT_EQ(d.output_period_samples, 20'000u);
  c.output_rate_millihz = 1'000'000;  // 1 kHz
  ASSERT_EQ(validate(c, d), Status::Ok);
  EXPECT_EQ(d.output_period_samples, 2'000u);
}

TEST(Config, EachInvalidFieldIsRefusedWithItsReason) {
  DerivedConfig d{};
  auto with = [](auto f) {
    PipelineConfig c;
    f(c);
    return c;
  };
  EXPECT_EQ(validate(with([](auto& c) { c.sample_rate_hz = 50'000; }), d), Status::SampleRateOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.dither_frequency_millihz = 10'000; }), d), Status::DitherFrequencyOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.sample_rate_hz = 200'000; c.dither_frequency_millihz = 1'000'000; }), d),
            Status::DitherTooFastForSampleRate);
  EXPECT_EQ(validate(with([](auto& c) { c.output_rate_millihz = 0; }), d), Status::OutputRateOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.output_rate_millihz = 3'000'000; }), d), Status::OutputRateOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.output_rate_millihz = 7; }), d), Status::OutputPeriodNotWhole);
  EXPECT_EQ(validate(with([](auto& c) { c.adc_bits = 18; }), d), Status::AdcBitsOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.window_half_width = 8; }), d), Status::WindowOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.window_half_width = 1000; }), d), Status::WindowOutOfRange);  // > quarter half cycle
  EXPECT_EQ(validate(with([](auto& c) { c.hysteresis_counts = 2; }), d), Status::HysteresisOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.sync_boxcar = 0; }), d), Status::BoxcarOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.compensation.a_q40 = 3'000'000'000LL; }), d), Status::CompensationOutOfRange);
  EXPECT_EQ(validate(with([](auto& c) { c.sync_boxcar = 2; c.output_rate_millihz = 1'000'000; }), d), Status::BoxcarOutOfRange);
  std::set<std::string> texts;
  for (int s = 0; s <= static_cast<int>(Status::NoSink); ++s) texts.insert(status_text(static_cast<Status>(s)));
  EXPECT_EQ(texts.size(), static_cast<std::size_t>(Status::NoSink) + 1);  // every reason has its own text
  EXPECT_EQ(texts.count("unknown status"), 0u);
}

TEST(Config, MilliHzFromHzRoundsAndRefusesWhatDoesNotFit) {
  std::uint32_t v = 7;
  EXPECT_TRUE(millihz_from_hz(359.0, v));
  EXPECT_EQ(v, 359'000u);
  EXPECT_TRUE(millihz_from_hz(359.0005, v));
  EXPECT_EQ(v, 359'001u);
  EXPECT_TRUE(millihz_from_hz(0.0004, v));
  EXPECT_EQ(v, 0u);
  EXPECT_TRUE(millihz_from_hz(4294967.295, v));
  EXPECT_EQ(v, 4'294'967'295u);
  v = 7;
  EXPECT_FALSE(millihz_from_hz(4294968.296, v));  // would wrap in 32 bits
  EXPECT_FALSE(millihz_from_hz(-1.0, v));
  EXPECT_FALSE(millihz_from_hz(std::nan(""), v));
  EXPECT_FALSE(millihz_from_hz(1e300, v));
  EXPECT_EQ(v, 7u);  // refusals leave it alone
}
