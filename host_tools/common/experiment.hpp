// One experiment point, in process: a scenario through the simulator and the
// firmware, the records collected next to the simulator's truth, and what
// the truth says about them (the truth floor, X error vs truth). rlg-point
// uses it; rlg-paper can use the same function.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "records.hpp"
#include "rlg/fw/pipeline_config.hpp"
#include "rlg/sim/scenario.hpp"

namespace rlg::host {

/// The firmware options a point can set (as rlg-run's options).
struct FirmwareOptions {
  double output_rate_hz = 1.0;   ///< records per second
  fw::SyncMethod sync = fw::SyncMethod::Turnaround;
  int boxcar = 1;                ///< sync low-pass length, turnarounds
  int window_half_width = 0;     ///< turnaround fit's half width, samples (0 = 340 us worth at 359 Hz)
  bool interpolation = true;     ///< sub-count phase interpolation
};

/// The pipeline configuration for a scenario's ADC and dither with these
/// options. Throws std::invalid_argument naming the option when the
/// firmware refuses it (fw::validate's reason).
fw::PipelineConfig pipeline_config(const sim::Scenario& s, const FirmwareOptions& o);

/// One truth period with what the floor needs.
struct TruthPeriod {
  std::uint64_t end_sample;      ///< the sample index at the period's end
  double dither_free_fringes;    ///< the case angle increment (simulator truth)
  double floor_fringes;          ///< sim::truth_floor_fringes() of the period
};

struct ExperimentRun {
  std::vector<Record> records;   ///< the firmware's records, in counts and sample units
  std::vector<TruthPeriod> truth;
  std::uint64_t firmware_crossings = 0;  ///< crossings the firmware analysed (sum over records)
  std::uint64_t truth_crossings = 0;
  std::uint64_t output_period_samples = 0;
  double fs = 0;
  double truth_period_s = 0;
  double arcsec_per_count = 0;   ///< a quarter fringe
  double wall_s = 0;
};

/// Progress callback: fraction done [0, 1] and the speed in simulated seconds per wall second.
using Progress = std::function<void(double fraction, double speed)>;

/// Simulate `s` (its seed and duration), run the firmware on the stream with
/// `cfg`, collect the records and the truth. No file is written.
ExperimentRun run_experiment(const sim::Scenario& s, const fw::PipelineConfig& cfg, const Progress& progress = {});

/// The truth floor's rate series over the periods of `records` (the ones a
/// reading of G uses), deg/h, one value per record (sim::truth_floor_fringes():
/// input plus intrinsic noise, summed over the truth periods in the
/// record's period): G and its floor read over the same seconds. Empty when
/// the truth periods do not tile the output period.
std::vector<double> truth_floor_rate_deg_h(const ExperimentRun& run, const std::vector<const Record*>& records);

/// X against the truth: over every span between instants that are both a
/// record end and a truth-period end (and whose records are all unflagged),
/// the firmware's X summed over the span minus 4 x the true dither-free
/// fringes; rms in counts. With 1 record/s and 1 s truth periods a span is
/// one record. (The error of a span is that of its two end instants, so it
/// does not grow with the records in it.)
struct XError {
  double rms_counts = 0;
  std::size_t spans = 0;
};
std::optional<XError> x_error_vs_truth(const ExperimentRun& run);

}  // namespace rlg::host
