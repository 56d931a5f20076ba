#include "pipeline_setup.hpp"

#include <cmath>

#include "rlg/fw/sample_ring.hpp"
#include "rlg/fw/sync_lowpass.hpp"

#include <fmt/format.h>

namespace rlg::host {

namespace {

void check_range(const char* field, const char* what, double v, double lo, double hi, const char* unit) {
  if (!(v >= lo && v <= hi)) {  // NaN fails too
    throw SettingsError(field, fmt::format("{}: {} {} is outside [{}, {}] {}", what, v, unit, lo, hi, unit));
  }
}

void check_whole(const char* field, const char* what, double v, double lo, double hi, const char* unit) {
  check_range(field, what, v, lo, hi, unit);
  if (v != std::floor(v)) throw SettingsError(field, fmt::format("{}: {} {} is not a whole number", what, v, unit));
}

std::uint32_t millihz(const char* field, const char* what, double hz) {
  std::uint32_t out = 0;
  if (!fw::millihz_from_hz(hz, out)) {
    throw SettingsError(field, fmt::format("{}: {} Hz cannot be represented in milli-Hz", what, hz));
  }
  return out;
}

}  // namespace

FirmwareSettings settings_for(double sample_rate_hz, int adc_bits, double dither_frequency_hz) {
  FirmwareSettings s;
  s.sample_rate_hz = sample_rate_hz;
  s.adc_bits = adc_bits;
  s.dither_frequency_hz = dither_frequency_hz;
  return s;
}

fw::PipelineConfig pipeline_config(const FirmwareSettings& s) {
  check_whole("sample_rate_hz", "sample rate", s.sample_rate_hz, 1e5, 2e7, "Hz");
  check_whole("adc_bits", "ADC bits", s.adc_bits, 8, 16, "bits");
  check_range("dither_frequency_hz", "dither frequency", s.dither_frequency_hz, 50, 2000, "Hz");
  check_range("output_rate_hz", "output rate", s.output_rate_hz, 0.001, 1000, "records/s");
  check_whole("boxcar", "boxcar", s.boxcar, 1, 16, "turnarounds");
  if (s.window_half_width != 0) {
    check_whole("window_half_width", "window half width", s.window_half_width, 16, 1528, "samples");
  }
  check_whole("hysteresis_counts", "hysteresis", s.hysteresis_counts, 4, 64, "counts");
  fw::PipelineConfig c;
  c.sample_rate_hz = static_cast<std::uint32_t>(s.sample_rate_hz);
  c.adc_bits = static_cast<std::uint8_t>(s.adc_bits);
  c.dither_frequency_millihz = millihz("dither_frequency_hz", "dither frequency", s.dither_frequency_hz);
  c.output_rate_millihz = millihz("output_rate_hz", "output rate", s.output_rate_hz);
  c.sync = s.sync;
  c.sync_boxcar = static_cast<std::uint8_t>(s.boxcar);
  c.window_half_width = static_cast<std::uint16_t>(s.window_half_width);
  c.hysteresis_counts = static_cast<std::uint16_t>(s.hysteresis_counts);
  c.interpolation = s.interpolation;
  if (s.estimate_records > 0) {
    if (s.estimate_slices < 1 || s.estimate_slices > 16 || s.estimate_records / s.estimate_slices < 2) {
      throw SettingsError("estimate_records", fmt::format("on-device estimation: {} records in {} slices (slices must be in [1, 16] and leave "
                                      "at least 2 records each)", s.estimate_records, s.estimate_slices));
    }
    c.estimator.enabled = true;
    c.estimator.sub_windows = s.estimate_slices;
    c.estimator.sub_records = s.estimate_records / s.estimate_slices;
  }
  if (s.compensation) {
    c.compensation.a_q40 = s.compensation->a_q40;
    c.compensation.b_q40 = s.compensation->b_q40;
    c.compensation.enabled = true;
  }
  fw::DerivedConfig d{};
  const fw::Status st = fw::validate(c, d);
  switch (st) {
    case fw::Status::Ok:
      return c;
    case fw::Status::OutputRateTooFastForDither: {
      // The raw-counter fallback (start-up, a stopped dither, above the bias)
      // keeps a counter snapshot for each output instant until it expires,
      // fallback_lag_samples later (a block more at most); the firmware keeps
      // 16 and refuses a rate that needs more.
      const std::uint64_t wait = d.fallback_lag_samples + fw::kMaxBlockSamples;
      const std::uint64_t pending = wait / d.output_period_samples + 2;
      throw SettingsError("output_rate_hz", fmt::format("output rate: {} records/s is too fast for {} Hz: an output instant waits {} samples "
                                      "({:.1f} output periods) for its turnarounds, so {} raw-counter snapshots would be "
                                      "needed and the firmware keeps {}; at most {:.6g} records/s at this sample rate "
                                      "and dither frequency", s.output_rate_hz, s.sample_rate_hz, wait,
                                      static_cast<double>(wait) / d.output_period_samples, pending,
                                      fw::SyncLowpassState::kSnapshots,
                                      s.sample_rate_hz * (fw::SyncLowpassState::kSnapshots - 2) / static_cast<double>(wait)));
    }
    case fw::Status::OutputPeriodNotWhole:
      throw SettingsError("output_rate_hz", fmt::format("output rate: {} records/s gives an output period of {:.6g} samples at {} Hz; it must "
                                      "be a whole number of samples", s.output_rate_hz,
                                      s.sample_rate_hz * 1000.0 / c.output_rate_millihz, s.sample_rate_hz));
    case fw::Status::DitherTooFastForSampleRate:
      throw SettingsError("dither_frequency_hz", fmt::format("dither frequency: {} Hz leaves fewer than 200 samples per dither half cycle at {} Hz",
                                      s.dither_frequency_hz, s.sample_rate_hz));
    case fw::Status::WindowOutOfRange: {
      const double w = s.window_half_width != 0 ? s.window_half_width
                                                : std::floor(s.sample_rate_hz / (8 * s.dither_frequency_hz) - 8e-6 * s.sample_rate_hz);
      // The widths this sample rate and dither frequency take, as the firmware decides.
      int lo = 0, hi = 0;
      for (int width = 16; width <= 1528; ++width) {
        fw::PipelineConfig probe = c;
        probe.window_half_width = static_cast<std::uint16_t>(width);
        fw::DerivedConfig pd{};
        if (fw::validate(probe, pd) == fw::Status::WindowOutOfRange) continue;
        if (lo == 0) lo = width;
        hi = width;
      }
      const char* which = s.window_half_width != 0 ? "" : " (+-45 deg of dither phase less 8 us at this sample rate)";
      const std::string fits = lo == 0 ? std::string("no width fits at this sample rate and dither frequency")
                                       : fmt::format("{} to {} samples at {} Hz and {} Hz", lo, hi, s.sample_rate_hz,
                                                     s.dither_frequency_hz);
      throw SettingsError("window_half_width",
                          fmt::format("window half width: {} samples{} does not fit: it needs 16 fit points a side and "
                                      "at most a quarter of the dither half cycle ({:.0f} samples); {}", w, which,
                                      s.sample_rate_hz / (2 * s.dither_frequency_hz), fits));
    }
    case fw::Status::BoxcarOutOfRange:
      throw SettingsError("boxcar", fmt::format("boxcar: {} turnarounds are longer than an output period", s.boxcar));
    default:
      throw SettingsError("", fmt::format("the firmware refuses this configuration: {}", fw::status_text(st)));
  }
}

}  // namespace rlg::host
