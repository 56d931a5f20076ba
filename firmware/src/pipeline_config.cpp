#include "rlg/fw/pipeline_config.hpp"

#include "rlg/fw/output_record.hpp"
#include "rlg/fw/sync_lowpass.hpp"

namespace rlg::fw {

const char* status_text(Status s) {
  switch (s) {
    case Status::Ok: return "ok";
    case Status::SampleRateOutOfRange: return "sample_rate_hz out of range [100000, 20000000]";
    case Status::DitherFrequencyOutOfRange: return "dither_frequency_millihz out of range [50000, 2000000] (50 to 2000 Hz)";
    case Status::DitherTooFastForSampleRate: return "fewer than 200 samples per dither half cycle: raise sample_rate_hz";
    case Status::OutputRateOutOfRange: return "output_rate_millihz out of range [1, 1000000] (0.001 Hz to 1 kHz)";
    case Status::OutputPeriodNotWhole: return "sample_rate_hz * 1000 / output_rate_millihz is not a whole number of samples";
    case Status::AdcBitsOutOfRange: return "adc_bits out of range [8, 16]";
    case Status::WindowOutOfRange: return "window_half_width out of range [16, 1528] samples, or the window does not fit a quarter of the dither half cycle or the ring";
    case Status::HysteresisOutOfRange: return "hysteresis_counts out of range [4, 64]";
    case Status::BlockTooLong: return "block longer than kMaxBlockSamples";
    case Status::BoxcarOutOfRange: return "sync_boxcar out of range [1, 16], or longer than an output period";
    case Status::CompensationOutOfRange: return "compensation a or b beyond +-2e-3 counts per sample unit (a_q40, b_q40 beyond +-2199023255)";
    case Status::TooManySinks: return "no free sink slot: the pipeline feeds at most kMaxRecordSinks record and kMaxCrossingSinks crossing sinks";
    case Status::NoSink: return "a sink without a function";
    case Status::OutputRateTooFastForDither: return "output rate too fast for the dither: an output instant waits for its turnarounds longer than the firmware keeps output periods (16 raw-counter snapshots); lower output_rate_millihz";
  }
  return "unknown status";
}

Status validate(const PipelineConfig& cfg, DerivedConfig& out) {
  if (cfg.sample_rate_hz < 100'000 || cfg.sample_rate_hz > 20'000'000) return Status::SampleRateOutOfRange;
  if (cfg.dither_frequency_millihz < 50'000 || cfg.dither_frequency_millihz > 2'000'000) return Status::DitherFrequencyOutOfRange;
  // Half period in samples: fs * 1000 / (2 f_mHz).
  const std::uint64_t half = (std::uint64_t{cfg.sample_rate_hz} * 1000U + cfg.dither_frequency_millihz) /
                             (2U * std::uint64_t{cfg.dither_frequency_millihz});
  if (half < 200) return Status::DitherTooFastForSampleRate;
  if (cfg.output_rate_millihz < 1 || cfg.output_rate_millihz > 1'000'000) return Status::OutputRateOutOfRange;
  const std::uint64_t num = std::uint64_t{cfg.sample_rate_hz} * 1000U;
  if (num % cfg.output_rate_millihz != 0) return Status::OutputPeriodNotWhole;
  const std::uint64_t period = num / cfg.output_rate_millihz;
  if (period > 0xFFFFFFFFULL) return Status::OutputRateOutOfRange;
  if (cfg.adc_bits < 8 || cfg.adc_bits > 16) return Status::AdcBitsOutOfRange;
  // The turnaround fit's window: the +-45 deg of dither phase (a quarter of
  // the half period) less 8 us, every 4th sample from 1 MHz up.
  const std::uint32_t margin = static_cast<std::uint32_t>((std::uint64_t{cfg.sample_rate_hz} * 8U + 999'999U) / 1'000'000U);
  std::uint32_t w = cfg.window_half_width;
  if (w == 0) w = half / 4 > margin ? static_cast<std::uint32_t>(half / 4) - margin : 0;
  std::uint32_t stride = cfg.sample_rate_hz >= 1'000'000 ? 4 : (cfg.sample_rate_hz >= 500'000 ? 2 : 1);
  while (w / stride > 256) ++stride;
  w -= w % stride;
  // The ring must still hold a window's first sample a block after its last
  // one arrived: 2 (T + 16) + one block <= 4096 samples.
  if (w < 16 || w > 1528 || w / stride < 16 || 4 * std::uint64_t{w} > half) return Status::WindowOutOfRange;
  const std::uint32_t fe_w = static_cast<std::uint32_t>((std::uint64_t{cfg.sample_rate_hz} * 160U + 500'000U) / 1'000'000U);
  const std::uint32_t reach = w + 16 > fe_w / 2 + 1 ? w + 16 : fe_w / 2 + 1;
  if (2 * std::uint64_t{reach} + kMaxBlockSamples > kRingSamples) return Status::WindowOutOfRange;
  if (cfg.hysteresis_counts < 4 || cfg.hysteresis_counts > 64) return Status::HysteresisOutOfRange;
  out.output_period_samples = static_cast<std::uint32_t>(period);
  out.window_half_width = w;
  out.window_stride = stride;
  out.window_margin = margin;
  out.window_reach = reach;
  out.frontend_half_width = fe_w;
  out.half_period_samples_nominal = static_cast<std::uint32_t>(half);
  if (cfg.sync_boxcar < 1 || cfg.sync_boxcar > 16 || (cfg.sync_boxcar > 1 && cfg.sync_boxcar * half > period)) {
    return Status::BoxcarOutOfRange;
  }
  out.boxcar = cfg.sync_boxcar;
  // |a|, |b| < 2e-3 counts per sample unit keeps eq. 6 inside int64 (compensation.hpp).
  constexpr std::int64_t kMaxCoef = 2'199'023'255LL;  // 2e-3 * 2^40
  if (cfg.compensation.a_q40 > kMaxCoef || cfg.compensation.a_q40 < -kMaxCoef || cfg.compensation.b_q40 > kMaxCoef ||
      cfg.compensation.b_q40 < -kMaxCoef) {
    return Status::CompensationOutOfRange;
  }
  out.code_max = (1 << (cfg.adc_bits - 1)) - 1;
  out.code_min = -(1 << (cfg.adc_bits - 1));
  out.fallback_lag_samples = 4ULL * half + (std::uint64_t{out.boxcar} + 1) * half + 2ULL * reach + kMaxBlockSamples;
  // A record leaves once the signal monitor's span verdicts on its period
  // are in: they reach two spans back (signal_monitor_frame()).
  const std::uint64_t span = (half + kFrameSamples - 1) / kFrameSamples * kFrameSamples;
  out.verdict_lag_samples = 2 * span;
  // Output periods in flight: the raw-counter snapshots of the instants
  // still waiting for turnarounds (one a period, a block more at most), the
  // status slots of the periods not yet recorded (the wait and the hold),
  // the instants held for their verdicts. Each within what the state keeps.
  const std::uint64_t wait = out.fallback_lag_samples + kMaxBlockSamples;
  if (wait / period + 2 > SyncLowpassState::kSnapshots ||
      (wait + out.verdict_lag_samples) / period + 2 > RecordStatusState::kSlots ||
      out.verdict_lag_samples / period + 2 > RecordStatusState::kHeld) {
    return Status::OutputRateTooFastForDither;
  }
  return Status::Ok;
}

}  // namespace rlg::fw

namespace rlg::fw {

bool millihz_from_hz(double hz, std::uint32_t& out) {
  const double v = hz * 1000.0;
  // NaN fails both comparisons; the bounds keep the cast defined.
  if (!(v >= -0.5 && v < 4294967295.5)) return false;
  out = static_cast<std::uint32_t>(v + 0.5);
  return true;
}

}  // namespace rlg::fw
