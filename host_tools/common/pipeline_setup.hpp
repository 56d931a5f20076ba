// The firmware's configuration from physical units: the one place where a
// program's settings (sample rate in Hz, dither frequency in Hz, records per
// second, ...) become the integer fields of fw::PipelineConfig. Every value
// is range-checked before it is narrowed, and a refusal names the setting,
// its value and the allowed range, or the rule a combination breaks.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

#include "calibration.hpp"
#include "rlg/fw/pipeline_config.hpp"

namespace rlg::host {

/// A refused setting: `field()` is the FirmwareSettings field it concerns
/// ("output_rate_hz", "dither_frequency_hz", ..., or "" for a rule of the
/// whole configuration), so a program can name it in its own terms (an
/// option, a JSON path); what() says the value, the range or the rule.
class SettingsError : public std::runtime_error {
 public:
  SettingsError(std::string field, const std::string& what) : std::runtime_error(what), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

struct FirmwareSettings {
  double sample_rate_hz = 2e6;        ///< whole Hz, [1e5, 2e7]
  int adc_bits = 14;                  ///< [8, 16]
  double dither_frequency_hz = 359;   ///< nominal, [50, 2000] Hz
  double output_rate_hz = 1;          ///< records per second, [0.001, 1000]; fs / rate whole samples
  fw::SyncMethod sync = fw::SyncMethod::Turnaround;
  int boxcar = 1;                     ///< turnarounds, [1, 16]
  int window_half_width = 0;          ///< turnaround fit's half width, samples; 0 = +-45 deg of dither phase less 8 us (340 us at 359 Hz), else [16, 1528]
  int hysteresis_counts = 8;          ///< [4, 64]
  bool interpolation = true;
  std::optional<CalibrationFileValues> compensation;  ///< a, b of eq. 6 (rlg-calib's file)
  std::uint32_t estimate_records = 0; ///< on-device estimation window, records; 0 off
  std::uint32_t estimate_slices = 8;  ///< [1, 16], at least 2 records a slice
};

/// The firmware's configuration, checked by fw::validate() too. Throws
/// SettingsError.
fw::PipelineConfig pipeline_config(const FirmwareSettings& s);

/// The settings a sidecar or scenario implies: its sample rate, bits and
/// dither frequency, the rest at their defaults.
FirmwareSettings settings_for(double sample_rate_hz, int adc_bits, double dither_frequency_hz);

}  // namespace rlg::host
