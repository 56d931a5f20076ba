// Start-up configuration of the pipeline. validate() refuses invalid values
// with a named reason (Status, status_text()).
#pragma once

#include <cstdint>

#include "rlg/fw/calibration_estimator.hpp"
#include "rlg/fw/compensation.hpp"
#include "rlg/fw/sample_ring.hpp"
#include "rlg/fw/status.hpp"

namespace rlg::fw {

/// How the dither is removed from the counter before the synchronized low-pass.
enum class SyncMethod : std::uint8_t {
  /// Sample the dither-free angle at every turnaround: there the dither angle
  /// is at an extreme and, for a harmonic dither, equals -psi''/w_d^2.
  /// Exact for both noise-injection models (the default).
  Turnaround,
  /// Sample the counter midway between turnarounds (the rate peaks), where a
  /// dither of constant amplitude has zero angle. Exact only when the
  /// amplitude changes in the angle envelope; kept for comparison.
  MidwayPhase,
};

struct PipelineConfig {
  std::uint32_t sample_rate_hz = 2'000'000;     ///< ADC sample rate, [100 kHz, 20 MHz]
  std::uint32_t dither_frequency_millihz = 359'000;  ///< nominal dither frequency, milli-Hz (1/1000 Hz), [50, 2000] Hz
  std::uint32_t output_rate_millihz = 1'000;         ///< output records per 1000 s (1000 = 1 Hz), [1, 1e6]
  std::uint8_t adc_bits = 14;                   ///< [8, 16]
  std::uint16_t window_half_width = 0;          ///< turnaround fit's half width T in samples, [16, 1528]; 0 = the +-45 deg of dither phase less 8 us (340 us at 359 Hz: 680 at 2 MHz)
  std::uint16_t hysteresis_counts = 8;          ///< turnaround trigger hysteresis, counts (1/4 fringe), [4, 64]
  bool interpolation = true;                    ///< sub-count phase interpolation of the counter
  std::uint8_t sync_boxcar = 1;                 ///< sync low-pass: boxcar over this many turnarounds, [1, 16]
  SyncMethod sync = SyncMethod::Turnaround;
  CompensationConfig compensation{};            ///< a and b of eq. 6 (from rlg-calib)
  EstimatorConfig estimator{};                  ///< on-device estimation of a and b (replaces `compensation` once solved)
};

/// Values derived from a valid configuration.
struct DerivedConfig {
  std::uint32_t output_period_samples;
  std::uint32_t window_half_width;     ///< T, samples (a multiple of the stride)
  std::uint32_t window_stride;         ///< the fit takes every s-th sample (4 from 1 MHz up; T / s <= 256)
  std::uint32_t window_margin;         ///< 8 us in samples: kept between the window and the noise-injection zone
  std::uint32_t window_reach;          ///< samples a window needs on either side of its trigger centre
  std::uint32_t frontend_half_width;   ///< the front end's moments over centre +- this / 2 (160 us worth)
  std::uint32_t half_period_samples_nominal;  ///< fs / (2 f_d), rounded
  std::uint32_t boxcar;                       ///< sync low-pass length in turnarounds
  std::int32_t code_min;
  std::int32_t code_max;
  /// How long an output instant waits for the turnarounds that would
  /// complete it before it is made from the raw counter: the watchdog's four
  /// half periods, the boxcar's lag of (M + 1) half periods, two window
  /// widths and a block.
  std::uint64_t fallback_lag_samples;
  /// How long a record waits past its end for the verdicts on its period:
  /// two signal-monitor spans (output_record.hpp, record_hold()).
  std::uint64_t verdict_lag_samples;
};

/// Check every field; on success fill `out` (on
/// OutputRateTooFastForDither too, so that a tool can say what rate would
/// do).
Status validate(const PipelineConfig& cfg, DerivedConfig& out);

/// Whole milli-Hz (1/1000 Hz) from Hz, rounded to nearest: the one
/// conversion for the rate fields. false (and `out` unchanged) when `hz` is
/// not finite or the result is outside [0, 2^32 - 1].
bool millihz_from_hz(double hz, std::uint32_t& out);

}  // namespace rlg::fw
