// Status values of the firmware: results of start-up checks, and the status
// word carried by every output record.
#pragma once

#include <cstdint>

namespace rlg::fw {

/// Result of init, validation and processing. Every value has a fixed text
/// (status_text). [[nodiscard]]: a caller must look at every Status it gets.
enum class [[nodiscard]] Status : std::uint8_t {
  Ok = 0,
  SampleRateOutOfRange,      ///< sample_rate_hz not in [100 kHz, 20 MHz]
  DitherFrequencyOutOfRange, ///< dither_frequency_millihz not in [50, 2000] Hz
  DitherTooFastForSampleRate,///< fewer than 200 samples per dither half cycle
  OutputRateOutOfRange,      ///< output_rate_millihz not in [1, 1e6] (0.001 Hz to 1 kHz)
  OutputPeriodNotWhole,      ///< fs / output_rate is not a whole number of samples
  AdcBitsOutOfRange,         ///< adc_bits not in [8, 16]
  WindowOutOfRange,          ///< crossing window half width not in [16, 1024] samples
  HysteresisOutOfRange,      ///< turnaround hysteresis not in [4, 64] counts
  BlockTooLong,              ///< a block longer than kMaxBlockSamples was passed
  BoxcarOutOfRange,          ///< sync_boxcar not in [1, 16] or longer than an output period
  CompensationOutOfRange,    ///< |a| or |b| of eq. 6 too large for the fixed-point product
  TooManySinks,              ///< more record or crossing sinks attached than the pipeline has slots for
  NoSink,                    ///< a sink without a function
};

const char* status_text(Status s);

/// Bits of the status word of an output record. A bit is set when the
/// condition held at any time inside the record's period.
namespace status_bits {
inline constexpr std::uint32_t kAdcClip = 1U << 0;           ///< a code at an ADC rail (clipping / saturation)
inline constexpr std::uint32_t kSignalLossCh1 = 1U << 1;     ///< photodiode 1 amplitude below threshold
inline constexpr std::uint32_t kSignalLossCh2 = 1U << 2;     ///< photodiode 2 amplitude below threshold
inline constexpr std::uint32_t kDitherStopped = 1U << 3;     ///< no turnaround for 4 expected half periods
inline constexpr std::uint32_t kAboveDitherBias = 1U << 4;   ///< counter runs one way without turnarounds: input above the dither bias
inline constexpr std::uint32_t kSampleGap = 1U << 5;         ///< samples missing, repeated or out of order at a block boundary
inline constexpr std::uint32_t kCounterSkip = 1U << 6;       ///< a two-quadrant jump between samples (noise or aliasing)
inline constexpr std::uint32_t kFrontEndNotReady = 1U << 7;  ///< offsets/gains not yet estimated (start-up)
inline constexpr std::uint32_t kCrossingRejected = 1U << 8;  ///< a crossing analysis failed its checks
inline constexpr std::uint32_t kNoTurnaroundSync = 1U << 9;  ///< record made from the raw counter (no turnarounds bracket it)
inline constexpr std::uint32_t kEstimating = 1U << 10;       ///< on-device estimation of a, b still filling its first window (G = X or the configured a, b)
inline constexpr std::uint32_t kNoValidSignal = 1U << 11;    ///< the photodiodes do not carry a quadrature pair (noise, one channel dead or at a rail): no crossings claimed
inline constexpr std::uint32_t kOrientationReversed = 1U << 12;  ///< the lock-in signature mirrors the calibration in force: a swapped or inverted channel
inline constexpr std::uint32_t kDitherFrequencyOff = 1U << 13;   ///< the measured dither frequency is more than 5 % from the nominal one
inline constexpr std::uint32_t kDynamicLockin = 1U << 14;        ///< the beat phase locked to the dither: output frozen
// bit 15 is the CAN layer's kStatusCanSaturated (rlg/fw/can_protocol.hpp): a field saturated on the bus
inline constexpr std::uint32_t kCalibrationMismatch = 1U << 16;  ///< the calibration in force does not fit the gyro
inline constexpr std::uint32_t kSettling = 1U << 17;             ///< an estimate is still converging after start-up or a disturbance
inline constexpr std::uint32_t kCanRecordsDropped = 1U << 18;    ///< the node's queue dropped records before this one; set by the CAN node on the next record it sends
}  // namespace status_bits

}  // namespace rlg::fw
