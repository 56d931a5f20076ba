// Runs the firmware pipeline on the simulator's stream, collecting the
// firmware's crossings and records next to the simulator's truth.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include "rlg/fw/pipeline.hpp"
#include "rlg/hal/run_loop.hpp"
#include "rlg/sim/simulator.hpp"
#include "rlg/hal/sim/adc_source.hpp"
#include "rlg/sim/units.hpp"
#include "rlg/sim/validation.hpp"

namespace rlg::test {

struct HarnessResult {
  std::vector<sim::CrossingTruth> truth_crossings;
  std::vector<sim::PeriodTruth> truth_periods;
  std::vector<fw::CrossingResult> crossings;
  std::vector<fw::OutputRecord> records;
  fw::Status init_status = fw::Status::Ok;
  sim::Derived derived{};
  double fs = 0;
};

/// The firmware configuration a scenario implies (its rates and bits).
inline fw::PipelineConfig config_for(const sim::Scenario& s, double output_rate_hz = 1.0) {
  fw::PipelineConfig c;
  c.sample_rate_hz = static_cast<std::uint32_t>(s.sample_rate_hz);
  if (!fw::millihz_from_hz(s.dither_frequency_hz, c.dither_frequency_millihz) ||
      !fw::millihz_from_hz(output_rate_hz, c.output_rate_millihz)) {
    c.output_rate_millihz = 0;  // refused by pipeline_init
  }
  c.adc_bits = static_cast<std::uint8_t>(s.adc_bits);
  return c;
}

/// The calibration the simulator's truth implies: the per-cycle error in rad
/// is (a Y + b Z) / fs with a = W_L sin(beta + pi/4), b = W_L cos(beta +
/// pi/4) (README, rlg-run); in counts (2/pi counts per rad) per sample unit.
inline fw::CompensationConfig truth_calibration(const sim::Scenario& s) {
  constexpr double kPi = 3.14159265358979323846;
  const double wl = sim::derive(s).lockin_beat_rad_per_s;
  const double beta = s.offset_angle_deg * kPi / 180.0;
  const double k = 2.0 / kPi * wl / s.sample_rate_hz;
  fw::CompensationConfig c;
  c.a_q40 = std::llround(k * std::sin(beta + kPi / 4) * 1099511627776.0);
  c.b_q40 = std::llround(k * std::cos(beta + kPi / 4) * 1099511627776.0);
  c.enabled = true;
  return c;
}

inline HarnessResult run_firmware(const sim::Scenario& s, const fw::PipelineConfig& cfg) {
  HarnessResult h;
  hal::SimAdcSource src(s);
  sim::TruthCollector truth;
  src.simulator().set_truth_sink(&truth);
  auto st = std::make_unique<fw::PipelineState>();
  h.init_status = fw::pipeline_init(*st, cfg, fw::RecordSink{[](void* ctx, const fw::OutputRecord& r) {
    static_cast<HarnessResult*>(ctx)->records.push_back(r);
  }, &h});
  if (h.init_status != fw::Status::Ok) return h;
  h.init_status = fw::pipeline_attach_crossing_sink(*st, fw::CrossingSink{[](void* ctx, const fw::CrossingResult& c) {
    static_cast<HarnessResult*>(ctx)->crossings.push_back(c);
  }, &h});
  if (h.init_status != fw::Status::Ok) return h;
  std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
  h.init_status = hal::run_blocks(src, *st, buf).status;
  h.truth_crossings = truth.crossings;
  h.truth_periods = truth.periods;
  h.derived = src.simulator().derived();
  h.fs = s.sample_rate_hz;
  return h;
}

/// Pair firmware crossings with truth ones by time (nearest within 20 samples).
struct Matched {
  const sim::CrossingTruth* truth;
  const fw::CrossingResult* fw;
};
inline std::vector<Matched> match(const HarnessResult& h, std::size_t* unmatched_fw, std::size_t* unmatched_truth) {
  std::vector<Matched> out;
  std::size_t j = 0, ufw = 0;
  std::vector<bool> used(h.truth_crossings.size(), false);
  for (const auto& c : h.crossings) {
    const double t = static_cast<double>(c.t0_q16) / 65536.0 / h.fs;
    while (j + 1 < h.truth_crossings.size() && h.truth_crossings[j + 1].time_s < t) ++j;
    const sim::CrossingTruth* best = nullptr;
    double best_dt = 20.0 / h.fs;
    for (std::size_t k = j; k < std::min(j + 2, h.truth_crossings.size()); ++k) {
      const double dt = std::fabs(h.truth_crossings[k].time_s - t);
      if (dt < best_dt) {
        best_dt = dt;
        best = &h.truth_crossings[k];
      }
    }
    if (best) {
      used[static_cast<std::size_t>(best - h.truth_crossings.data())] = true;
      out.push_back({best, &c});
    } else {
      ++ufw;
    }
  }
  std::size_t ut = 0;
  for (bool u : used) ut += u ? 0 : 1;
  if (unmatched_fw) *unmatched_fw = ufw;
  if (unmatched_truth) *unmatched_truth = ut;
  return out;
}

}  // namespace rlg::test
