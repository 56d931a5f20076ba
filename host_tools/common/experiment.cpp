#include "experiment.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>

#include "fw_record.hpp"
#include "pipeline_setup.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/hal/run_loop.hpp"
#include "rlg/sim/simulator.hpp"
#include "rlg/sim/units.hpp"
#include "rlg/sim/validation.hpp"
#include "rlg/hal/sim/adc_source.hpp"

namespace rlg::host {

namespace {

/// Keeps the truth periods with their floor, and counts the crossings.
class FloorSink final : public sim::TruthSink {
 public:
  explicit FloorSink(double fs) : fs_(fs) {}
  void on_crossing(const sim::CrossingTruth&) override { ++crossings; }
  void on_period(const sim::PeriodTruth& p) override {
    periods.push_back({static_cast<std::uint64_t>(std::llround(p.t_end_s * fs_)), p.dither_free_fringes,
                       sim::truth_floor_fringes(p)});
  }
  std::vector<TruthPeriod> periods;
  std::uint64_t crossings = 0;

 private:
  double fs_;
};

/// The firmware on the simulator's stream through the shared run loop, the
/// records collected.
void run_pipeline(hal::SimAdcSource& src, const fw::PipelineConfig& cfg, std::vector<Record>& records,
                  const Progress& progress) {
  struct Sink {
    std::vector<Record>* out;
    double fs;
  } sink{&records, src.sample_rate_hz()};
  auto st = std::make_unique<fw::PipelineState>();
  const auto status = fw::pipeline_init(*st, cfg, fw::RecordSink{[](void* ctx, const fw::OutputRecord& r) {
    auto* k = static_cast<Sink*>(ctx);
    k->out->push_back(from_firmware(r, k->fs));
  }, &sink});
  if (status != fw::Status::Ok) throw std::invalid_argument(fmt::format("firmware configuration: {}", fw::status_text(status)));
  std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
  const auto t0 = std::chrono::steady_clock::now();
  auto last = t0;
  const hal::RunEnd e = hal::run_blocks(src, *st, buf, [&](const hal::AdcRead& r) {
    if (progress) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last > std::chrono::milliseconds(500) || r.end) {
        last = now;
        const double done = static_cast<double>(r.first_sample + r.pairs);
        const double wall = std::chrono::duration<double>(now - t0).count();
        progress(done / static_cast<double>(src.total_pairs()), wall > 0 ? done / sink.fs / wall : 0.0);
      }
    }
    return true;
  });
  if (e.status != fw::Status::Ok) throw std::runtime_error(fmt::format("the firmware refused a block: {}", fw::status_text(e.status)));
}

}  // namespace

fw::PipelineConfig pipeline_config(const sim::Scenario& s, const FirmwareOptions& o) {
  FirmwareSettings f = settings_for(s.sample_rate_hz, s.adc_bits, s.dither_frequency_hz);
  f.output_rate_hz = o.output_rate_hz;
  f.sync = o.sync;
  f.boxcar = o.boxcar;
  f.window_half_width = o.window_half_width;
  f.interpolation = o.interpolation;
  try {
    return host::pipeline_config(f);
  } catch (const SettingsError& e) {
    // The point file's names: firmware.<field> (rlg-point prefixes "firmware."), the scenario's for its own.
    const std::string& field = e.field();
    const std::string where = field == "sample_rate_hz"        ? "(scenario adc.sample_rate_hz) "
                              : field == "adc_bits"            ? "(scenario adc.bits) "
                              : field == "dither_frequency_hz" ? "(scenario dither.frequency_hz) "
                                                               : "";
    throw std::invalid_argument(fmt::format("{}: {}{}", field.empty() ? "configuration" : field, where, e.what()));
  }
}

ExperimentRun run_experiment(const sim::Scenario& s, const fw::PipelineConfig& cfg, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  ExperimentRun run;
  hal::SimAdcSource src(s);
  FloorSink truth(s.sample_rate_hz);
  src.simulator().set_truth_sink(&truth);
  run_pipeline(src, cfg, run.records, progress);
  src.simulator().set_truth_sink(nullptr);
  run.truth = std::move(truth.periods);
  run.truth_crossings = truth.crossings;
  for (const auto& r : run.records) run.firmware_crossings += r.crossings;
  run.fs = s.sample_rate_hz;
  run.output_period_samples = static_cast<std::uint64_t>(std::llround(s.sample_rate_hz * 1000.0 / cfg.output_rate_millihz));
  run.truth_period_s = s.truth_period_s;
  run.arcsec_per_count = sim::derive(s).fringe_arcsec / 4.0;
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

std::vector<double> truth_floor_rate_deg_h(const ExperimentRun& run, const std::vector<const Record*>& records) {
  std::vector<double> out;
  out.reserve(records.size());
  const double period_s = static_cast<double>(run.output_period_samples) / run.fs;
  // fringes -> arcsec (4 counts per fringe), per record -> per s: arcsec/s = deg/h.
  const double k = 4.0 * run.arcsec_per_count / period_s;
  std::size_t ti = 0;
  for (const Record* r : records) {
    const auto end = static_cast<std::uint64_t>(std::llround(r->t_end_s * run.fs));
    const std::uint64_t start = end - run.output_period_samples;
    while (ti < run.truth.size() && run.truth[ti].end_sample <= start) ++ti;
    double sum = 0;
    std::size_t tj = ti;
    for (; tj < run.truth.size() && run.truth[tj].end_sample <= end; ++tj) sum += run.truth[tj].floor_fringes;
    // The truth periods must tile the record's period: one ending at its end.
    if (tj == ti || run.truth[tj - 1].end_sample != end) return {};
    out.push_back(sum * k);
  }
  return out;
}

std::optional<XError> x_error_vs_truth(const ExperimentRun& run) {
  if (run.records.empty() || run.truth.empty()) return std::nullopt;
  // Cumulative X from the base instant (one output period before record 0's end).
  const auto end_of = [&](const Record& r) { return static_cast<std::uint64_t>(std::llround(r.t_end_s * run.fs)); };
  const std::uint64_t base = end_of(run.records.front()) - run.output_period_samples;
  // Cumulative truth (counts) at each truth-period end, from sample 0.
  std::size_t ti = 0;
  double truth_cum = 0;
  // Advance the truth to `sample`; true when a truth period ends exactly there.
  auto truth_to = [&](std::uint64_t sample) {
    while (ti < run.truth.size() && run.truth[ti].end_sample < sample) truth_cum += 4.0 * run.truth[ti++].dither_free_fringes;
    if (ti < run.truth.size() && run.truth[ti].end_sample == sample) {
      truth_cum += 4.0 * run.truth[ti++].dither_free_fringes;
      return true;
    }
    return false;
  };
  const bool base_common = base == 0 || truth_to(base);
  if (base == 0) truth_to(0);
  std::optional<double> span_truth0, span_x0;
  double x_cum = 0;
  bool clean = true;
  if (base_common) {
    span_truth0 = truth_cum;
    span_x0 = 0.0;
  }
  double se = 0;
  std::size_t n = 0;
  for (const auto& r : run.records) {
    x_cum += r.x_counts;
    clean = clean && r.status == 0;
    if (!truth_to(end_of(r))) continue;
    if (span_x0 && clean) {
      const double e = (x_cum - *span_x0) - (truth_cum - *span_truth0);
      se += e * e;
      ++n;
    }
    span_x0 = x_cum;
    span_truth0 = truth_cum;
    clean = true;
  }
  if (n == 0) return std::nullopt;
  return XError{std::sqrt(se / static_cast<double>(n)), n};
}

}  // namespace rlg::host
