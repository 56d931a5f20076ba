// rlg-sim: simulate a dithered ring laser gyro, write its ADC capture and
// truth files, and print a validation report of the physics.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "command_line.hpp"
#include "interrupt.hpp"
#include "output_file.hpp"
#include "progress.hpp"
#include "run_files.hpp"
#include "standard_streams.hpp"
#include "rlg/sim/capture.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"
#include "rlg/sim/units.hpp"
#include "rlg/sim/validation.hpp"

using rlg::host::message;

namespace {

using namespace rlg::sim;

/// Fans truth out to the capture writer and the validator.
class Tee final : public TruthSink {
 public:
  Tee(TruthSink* a, TruthSink* b) : a_(a), b_(b) {}
  void on_crossing(const CrossingTruth& c) override {
    if (a_) a_->on_crossing(c);
    if (b_) b_->on_crossing(c);
  }
  void on_period(const PeriodTruth& p) override {
    if (a_) a_->on_period(p);
    if (b_) b_->on_period(p);
  }

 private:
  TruthSink* a_;
  TruthSink* b_;
};

std::string report_text(const Simulator& sim, const ValidationReport& r) {
  std::string t;
  const auto& d = sim.derived();
  const auto& sc = sim.scenario();
  t += fmt::format("\nrlg-sim validation report: scenario \"{}\", {:.1f} s simulated\n", sc.name, r.duration_s);
  t += fmt::format("  gyro: K = {:.1f} fringes/rad ({:.4f} arcsec/fringe), lock-in {:.1f} deg/h = {:.2f} rad/s of beat\n",
             d.scale_factor_fringes_per_rad, d.fringe_arcsec, sc.lockin_deg_per_h, d.lockin_beat_rad_per_s);
  t += fmt::format("  dither: {:.1f} Hz, {:.2f} arcsec amplitude, {:.1f} kHz peak beat; beat bound {:.1f} kHz vs Nyquist {:.1f} kHz\n",
             sc.dither_frequency_hz, d.dither_amplitude_rad / kRadPerArcsec, d.dither_peak_beat_hz / 1e3,
             r.max_beat_hz / 1e3, r.nyquist_hz / 1e3);
  t += fmt::format("  crossings: {} found, {:.0f} expected (2 f_d T)\n", r.crossings, r.crossings_expected);
  t += fmt::format("  stationary phase (eq. 3) vs integration, {} crossings: correlation {:.6f}, slope {:.5f}, "
             "residual {:.3e} rad rms (errors {:.3e} rad rms)\n",
             r.crossings_compared, r.sp_correlation, r.sp_slope, r.sp_residual_rms_rad, r.crossing_error_rms_rad);
  t += fmt::format("  ARW of the dither-free counts: {:.3e} deg/sqrt(h) (+-{:.0f} %), theory {:.3e} deg/sqrt(h)\n",
             r.arw_deg_rt_h, 100.0 * r.arw_ci_fraction, r.arw_theory_deg_rt_h);
  t += fmt::format("  counts identity (dither-free = input + sum of crossing errors): max residual {:.2e} fringe over {} periods\n",
             r.identity_max_residual_fringes, r.identity_periods);
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  const rlg::host::StandardStreams streams = rlg::host::guard_standard_streams();
  CLI::App app{"Simulate a mechanically dithered ring laser gyro: beat equation with dither, lock-in and noise; "
               "writes the two photodiode ADC channels as a capture with truth files and prints a validation report."};
  std::string scenario_name = "paper";
  std::vector<std::string> overrides;
  double duration_s = 0;
  std::uint64_t seed = 0;
  bool seed_given = false;
  std::string out_dir = "out/sim";
  bool no_capture = false;
  bool quiet = false;
  bool list = false;
  std::string show;
  app.add_option("-s,--scenario", scenario_name, "built-in scenario name (paper, paper-noisy) or a JSON file")
      ->capture_default_str();
  app.add_option("--set", overrides, "override a scenario field, e.g. --set adc.bits=12 (repeatable)");
  app.add_option("-d,--duration", duration_s, "simulated duration in s (default: the scenario's duration_s)")
      ->check(rlg::host::above(0));
  app.add_option("--seed", seed, "random seed (default: the scenario's)")
      ->check(rlg::host::at_least(0))  // "-1" would wrap to 2^64 - 1
      ->each([&](const std::string&) { seed_given = true; });
  app.add_option("-o,--out", out_dir, "output folder for capture.bin, capture.json, truth_*.csv, report.json; - for the "
                 "samples to stdout (then --meta)")
      ->capture_default_str();
  std::string meta_dir;
  app.add_option("--meta", meta_dir, "with --out -: folder for capture.json (data_stream stdout), truth_*.csv, report.json");
  app.add_flag("--no-capture", no_capture, "do not write the capture and truth files (report only)");
  int threads = 2;
  app.add_option("--threads", threads, "1: one thread; 2: the integration and the readout in two (the same bytes)")
      ->check(rlg::host::within(1, 2))->capture_default_str();
  app.add_flag("-q,--quiet", quiet, "no progress line");
  app.add_flag("--list-scenarios", list, "list the built-in scenarios and exit");
  app.add_option("--show-scenario", show, "print a built-in scenario's JSON (to copy and edit) and exit");
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;

  if (list) {
    for (const auto& n : builtin_scenario_names()) {
      const Scenario s = load_scenario(n);
      message(stdout, "{:12s} {}\n", n, s.description);
    }
    return 0;
  }
  if (!show.empty()) {
    const auto text = builtin_scenario_text(show);
    if (text.empty()) {
      message(stderr, "rlg-sim: no built-in scenario \"{}\"\n", show);
      return 2;
    }
    return rlg::host::write_data(text, "rlg-sim", "the scenario") ? 0 : 1;
  }

  const bool to_stdout = out_dir == "-";
  if (to_stdout != !meta_dir.empty()) {
    message(stderr, "rlg-sim: {}\n", to_stdout ? "--out - needs --meta DIR for the sidecar and the truth files"
                                                          : "--meta is for --out - (the samples to stdout)");
    return 2;
  }
  if (to_stdout && streams.stdout_closed) {
    message(stderr, "rlg-sim: --out -: stdout is closed (started with >&-): nowhere to write the samples; "
                       "nothing written\n");
    return 2;
  }
  if (to_stdout && ::isatty(STDOUT_FILENO)) {
    message(stderr, "rlg-sim: --out -: stdout is a terminal; pipe the samples on (rlg-sim ... --out - --meta "
                       "DIR | rlg-run --raw - ...)\n");
    return 2;
  }
  std::FILE* text = to_stdout ? stderr : stdout;  // stdout carries the samples
  const std::string files_dir = to_stdout ? meta_dir : out_dir;

  Scenario sc;
  try {
    std::filesystem::path base;
    nlohmann::json doc = scenario_document(scenario_name, &base);
    apply_overrides(doc, overrides);
    if (duration_s > 0) doc["duration_s"] = duration_s;
    if (seed_given) doc["seed"] = seed;
    try {
      sc = parse_scenario(doc, base);
    } catch (const ScenarioError& e) {
      throw ScenarioError(fmt::format("{}: {}", scenario_name, e.what()));
    }
    if (!no_capture) {
      std::vector<rlg::host::RunFile> inputs, outputs;
      for (const auto& f : scenario_files(scenario_name, sc, base)) inputs.push_back({"--scenario", f});
      const std::filesystem::path dir(files_dir);
      const std::string where = to_stdout ? "--meta" : "--out";
      if (to_stdout) {
        outputs.push_back({"--out - (stdout)", "/dev/stdout"});
      } else {
        outputs.push_back({where, dir / "capture.bin"});
      }
      for (const char* f : {"capture.json", "truth_crossings.csv", "truth_periods.csv", "report.json"}) {
        outputs.push_back({where, dir / f});
      }
      rlg::host::check_run_files(inputs, outputs);
    }
  } catch (const ScenarioError& e) {
    message(stderr, "rlg-sim: invalid scenario: {}\n", e.what());
    return 2;
  } catch (const rlg::host::UsageError& e) {
    message(stderr, "rlg-sim: {}\n", e.what());
    return rlg::host::kUsageExit;
  }

  try {
    Simulator sim(sc, rlg::sim::SimulatorOptions{.pipelined = threads >= 2});
    Validator validator(sim);  // streams: memory per period, not per crossing
    std::unique_ptr<CaptureWriter> writer;
    if (!no_capture) {
      writer = to_stdout ? std::make_unique<CaptureWriter>(meta_dir, sim, SampleStream{STDOUT_FILENO, "stdout"})
                         : std::make_unique<CaptureWriter>(out_dir, sim);
    }
    Tee tee(writer.get(), &validator);
    sim.set_truth_sink(&tee);

    const std::int64_t total = sim.total_samples();
    constexpr std::int64_t kBlock = 1 << 16;
    std::vector<std::int16_t> buf(2 * kBlock);
    const auto t0 = std::chrono::steady_clock::now();
    rlg::host::Progress progress("rlg-sim", !quiet && sc.duration_s > 2.0);
    // SIGINT / SIGTERM: stop at a block boundary; the capture then holds the
    // pairs written, its sidecar says so, the truth files run up to there. A
    // stream whose reader went away (interrupted with it, in a pipeline) ends
    // the capture the same way, at the pairs the stream took.
    rlg::host::install_interrupt_handlers();
    std::int64_t done = 0;
    std::string stream_closed;
    for (; done < total && !rlg::host::interrupted();) {
      const std::int64_t n = std::min(kBlock, total - done);
      std::span<std::int16_t> block(buf.data(), static_cast<std::size_t>(2 * n));
      sim.generate(block);
      if (writer) {
        try {
          writer->write_samples(block);
        } catch (const StreamClosedError& e) {
          stream_closed = e.what();
          done = writer->pairs_written();
          break;
        }
      }
      done += n;
      if (progress.due(done == total)) {
        const double wall = progress.elapsed_s();
        const double simulated = static_cast<double>(done) / sc.sample_rate_hz;
        const double eta = wall > 0 ? (sc.duration_s - simulated) / (simulated / wall) : 0.0;
        progress.print(fmt::format("{:5.1f} %  {:8.1f} / {:.1f} s simulated, {:5.1f}x real time, {:4.0f} s left",
                                   100.0 * static_cast<double>(done) / static_cast<double>(total), simulated,
                                   sc.duration_s, wall > 0 ? simulated / wall : 0.0, eta));
      }
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    progress.finish();

    const ValidationReport report = validator.report();
    const bool stopped = done < total;
    const double simulated_s = static_cast<double>(done) / sc.sample_rate_hz;
    nlohmann::json run = {{"wall_s", wall},
                          {"real_time_factor", wall > 0 ? simulated_s / wall : 0.0},
                          {"clipped_codes", sim.stats().clipped_samples}};
    if (stopped) {
      const nlohmann::json signal = rlg::host::interrupted() ? nlohmann::json(rlg::host::interrupt_name()) : nullptr;
      run["interrupted"] = {{"signal", signal}, {"signals_received", rlg::host::interrupt_count()},
                            {"sample_pairs_written", done}, {"sample_pairs_planned", total},
                            {"simulated_s", simulated_s}};
      if (!stream_closed.empty()) run["interrupted"]["stream_closed"] = stream_closed;
    }
    if (writer) {
      writer->finish(run);
      nlohmann::json rep = report.to_json();
      rep["run"] = run;
      rlg::host::OutputFile rf(std::filesystem::path(files_dir) / "report.json");
      rf.write(rep.dump(2) + "\n");
      rf.commit();
    }
    rlg::host::write_message(text, report_text(sim, report));
    message(text, "  speed: {:.1f} s simulated in {:.1f} s wall ({:.1f}x real time); {} clipped ADC codes\n",
                       simulated_s, wall, simulated_s / wall, sim.stats().clipped_samples);
    if (writer && to_stdout) {
      message(text, "  wrote {} sample pairs to stdout; {}/capture.json, truth_crossings.csv, "
                         "truth_periods.csv, report.json\n", done, meta_dir);
    } else if (writer) {
      message(stdout, "  wrote {}/capture.bin, capture.json, truth_crossings.csv, truth_periods.csv, "
                         "report.json\n", out_dir);
    }
    if (!stream_closed.empty()) {
      message(stderr, "rlg-sim: {}{}; kept {}/capture.json (its sample_pairs: the {} pairs written, "
                         "run.interrupted), the truth files up to there and report.json\n", stream_closed,
                         rlg::host::interrupted() ? fmt::format(", after {}", rlg::host::interrupt_text()) : "",
                         meta_dir, done);
      return rlg::host::interrupted() ? rlg::host::kInterruptedExit : 1;
    }
    if (stopped) {
      message(stderr, "rlg-sim: interrupted by {} after {} of {} sample pairs ({:.3f} of {:.1f} s){}\n",
                         rlg::host::interrupt_text(), done, total, simulated_s, sc.duration_s,
                         writer ? ": the capture and its sidecar hold the pairs written, the truth files run up to there"
                                : "");
      return rlg::host::kInterruptedExit;
    }
  } catch (const std::exception& e) {
    message(stderr, "rlg-sim: {}\n", e.what());
    return 1;
  }
  return 0;
}
