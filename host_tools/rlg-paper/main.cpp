// rlg-paper: the paper's experiment end to end. Simulate the gyro (or replay
// a capture) -> firmware, host-in-the-loop -> records -> calibration (eqs.
// 7-8) -> compensation (eq. 6) -> Allan analysis, and the table the paper
// reports, with its values beside ours; report.json next to the records.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cmath>
#include <cstring>
#include <thread>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "allan.hpp"
#include "allan_report.hpp"
#include "calibration.hpp"
#include "command_line.hpp"
#include "rlg/hal/replay/capture_format.hpp"
#include "fw_record.hpp"
#include "interrupt.hpp"
#include "output_file.hpp"
#include "pipeline_setup.hpp"
#include "progress.hpp"
#include "records.hpp"
#include "run_files.hpp"
#include "standard_streams.hpp"
#include "rlg/hal/replay/adc_source.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/hal/run_loop.hpp"
#include "rlg/hal/threaded_adc_source.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/units.hpp"
#include "rlg/hal/sim/adc_source.hpp"

using rlg::host::message;

namespace {

struct Collected {
  std::vector<rlg::host::Record> records;
  double fs = 0;
};

void on_record(void* ctx, const rlg::fw::OutputRecord& r) {
  auto* c = static_cast<Collected*>(ctx);
  c->records.push_back(rlg::host::from_firmware(r, c->fs));
}

template <typename Source>
void run_firmware_on(Source& src, const rlg::fw::PipelineConfig& cfg, Collected& out, const std::string& what) {
  auto st = std::make_unique<rlg::fw::PipelineState>();
  const auto status = rlg::fw::pipeline_init(*st, cfg, rlg::fw::RecordSink{on_record, &out});
  if (status != rlg::fw::Status::Ok) throw std::runtime_error(fmt::format("firmware configuration: {}", rlg::fw::status_text(status)));
  std::vector<std::int16_t> buf(2 * rlg::fw::kMaxBlockSamples);
  rlg::host::Progress progress("rlg-paper");
  std::uint64_t done = 0;
  const rlg::hal::RunEnd end = rlg::hal::run_blocks(src, *st, buf, [&](const rlg::hal::AdcRead& r) {
    done += r.pairs;
    if (progress.due(r.end)) {
      const double secs = static_cast<double>(done) / out.fs;
      const double wall = progress.elapsed_s();
      progress.print(fmt::format("{} {:5.1f} %, {:.0f} s of gyro time, {:.1f}x real time", what,
                                 100.0 * static_cast<double>(done) / static_cast<double>(src.total_pairs()), secs,
                                 wall > 0 ? secs / wall : 0.0));
    }
    return !rlg::host::interrupted();  // SIGINT / SIGTERM: stop at this block boundary
  });
  progress.finish();
  if (end.status != rlg::fw::Status::Ok) {
    throw std::runtime_error(fmt::format("the firmware refused a block: {}", rlg::fw::status_text(end.status)));
  }
}

/// One thread, or two: the source (a capture being read) in a producer
/// thread through a bounded block queue, the firmware in this one. (The
/// simulator is made two-threaded by its own pipelining instead: its readout
/// then runs here with the firmware, which is the split with the least data
/// between the cores.)
template <typename Source>
void run_firmware(Source& src, const rlg::fw::PipelineConfig& cfg, Collected& out, const std::string& what,
                  bool reader_thread) {
  if (!reader_thread) return run_firmware_on(src, cfg, out, what);
  rlg::hal::ThreadedAdcSource<Source> two(src, {.read_pairs = rlg::fw::kMaxBlockSamples});
  run_firmware_on(two, cfg, out, what);
}

extern "C" char** environ;

/// Run the plot script (not std::system, which ignores SIGINT while it
/// waits): its exit status, or -1 when it could not be started. On SIGINT /
/// SIGTERM it is sent SIGINT (the script then removes its unfinished file)
/// and waited for; `interrupted` says so.
int run_plots(const std::string& python, const std::string& script, const std::string& dir, bool& interrupted) {
  std::vector<std::string> args = {python, script, dir};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  bool signalled = false;
  for (;;) {
    int status = 0;
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) {
      interrupted = signalled;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    }
    if (w < 0 && errno != EINTR) return -1;
    if (rlg::host::interrupted() && !signalled) {
      ::kill(pid, SIGINT);
      signalled = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

/// The truth floor: the simulator's input plus intrinsic noise (the case
/// angle less the true crossing errors), fringes per whole second of gyro
/// time (the truth periods divide 1 s).
struct FloorTruth final : rlg::sim::TruthSink {
  std::vector<double> per_s;
  double acc = 0;
  double next_end_s = 1.0;
  void on_period(const rlg::sim::PeriodTruth& p) override {
    acc += rlg::sim::truth_floor_fringes(p);
    if (p.t_end_s >= next_end_s - 1e-9) {
      per_s.push_back(acc);
      acc = 0;
      next_end_s += 1.0;
    }
  }
};

/// The files rlg-paper writes into its folder.
constexpr const char* kFigures[] = {"fig2_x_before.png", "fig3_y_z.png", "fig4_g_after.png", "fig5_allan.png"};

/// Refuse an output folder whose files are the run's inputs.
void check_files(const std::vector<rlg::host::RunFile>& inputs, const std::filesystem::path& dir) {
  std::vector<rlg::host::RunFile> outputs = {{"--out", dir / "records.csv"}, {"--out", dir / "report.json"}};
  for (const char* f : kFigures) outputs.push_back({"--out", dir / f});
  rlg::host::check_run_files(inputs, outputs);
}

}  // namespace

int main(int argc, char** argv) {
  rlg::host::guard_standard_streams();
  CLI::App app{"The paper's experiment end to end: simulate (or replay) -> firmware -> records -> calibration -> "
               "compensation -> Allan analysis, and the paper's table with our values beside it."};
  std::string scenario = "paper-noisy", capture, out_dir = "out/paper-experiment";
  std::vector<std::string> overrides;
  double duration = 600, arcsec_per_count = 0;
  app.add_option("-s,--scenario", scenario, "scenario to simulate (default paper-noisy: the paper's gyro with its "
                 "intrinsic noise)")->capture_default_str();
  app.add_option("--set", overrides, "override a scenario field");
  app.add_option("-d,--duration", duration, "simulated seconds (3600 reproduces the paper's hour)")->capture_default_str()
      ->check(rlg::host::above(0));
  app.add_option("--capture", capture, "replay this capture (sidecar) instead of simulating; true values then unknown");
  app.add_option("--arcsec-per-count", arcsec_per_count, "scale factor for a capture without one in its sidecar")
      ->check(rlg::host::within(1e-9, 1e9));
  app.add_option("-o,--out", out_dir, "output folder")->capture_default_str();
  std::string python = RLG_PYTHON;
  app.add_option("--python", python, "Python with the pinned plotting packages")->capture_default_str();
  int threads = 2;
  app.add_option("--threads", threads, "1: simulator and firmware in one thread; 2: on two cores (the simulator's "
                 "integration in one thread, its readout and the firmware in the other; a capture's reading in one, "
                 "the firmware in the other; the same records)")
      ->check(rlg::host::within(1, 2))->capture_default_str();
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;
  rlg::host::install_interrupt_handlers();
  try {
    rlg::fw::PipelineConfig cfg;
    rlg::host::RecordsMeta meta;
    meta.source = "rlg-paper";
    Collected col;
    std::optional<double> lockin_true, offset_true, intrinsic;
    FloorTruth floor_truth;
    bool have_floor = false;
    double dither_hz = 0;
    if (capture.empty()) {
      std::filesystem::path base;
      nlohmann::json doc = rlg::sim::scenario_document(scenario, &base);
      rlg::sim::apply_overrides(doc, overrides);
      doc["duration_s"] = duration;
      const rlg::sim::Scenario sc = rlg::sim::parse_scenario(doc, base);
      std::vector<rlg::host::RunFile> inputs;
      for (const auto& f : rlg::sim::scenario_files(scenario, sc, base)) inputs.push_back({"--scenario", f});
      check_files(inputs, out_dir);
      const auto d = rlg::sim::derive(sc);
      arcsec_per_count = d.fringe_arcsec / 4;
      lockin_true = sc.lockin_deg_per_h;
      offset_true = sc.offset_angle_deg;
      intrinsic = sc.intrinsic_arw_deg_per_rt_h;
      col.fs = sc.sample_rate_hz;
      dither_hz = sc.dither_frequency_hz;
      cfg = rlg::host::pipeline_config(rlg::host::settings_for(sc.sample_rate_hz, sc.adc_bits, dither_hz));
      meta.input = fmt::format("simulating \"{}\"", sc.name);
      meta.adc_bits = sc.adc_bits;
      rlg::hal::SimAdcSource src(sc, rlg::sim::SimulatorOptions{.pipelined = threads >= 2});
      // Whole truth periods in a second: the floor per record.
      const double per_s = 1.0 / sc.truth_period_s;
      have_floor = sc.truth_period_s <= 1.0 && std::fabs(per_s - std::round(per_s)) < 1e-9;
      if (have_floor) src.simulator().set_truth_sink(&floor_truth);
      run_firmware(src, cfg, col, fmt::format("simulating \"{}\" through the firmware", sc.name), false);
      src.simulator().set_truth_sink(nullptr);
    } else {
      const auto info = rlg::hal::read_capture_info(capture);
      std::vector<rlg::host::RunFile> inputs = {{"--capture", capture}};
      for (const auto& f : rlg::hal::capture_files(info)) {
        inputs.push_back({fmt::format("the data of --capture {}", capture), f});
      }
      check_files(inputs, out_dir);
      if (!(arcsec_per_count > 0)) arcsec_per_count = rlg::host::arcsec_per_count_from_capture(capture);
      col.fs = info.sample_rate_hz;
      dither_hz = info.dither_frequency_hz.value_or(0);
      if (!(dither_hz > 0)) throw std::runtime_error("the capture does not say its dither frequency");
      cfg = rlg::host::pipeline_config(rlg::host::settings_for(info.sample_rate_hz, info.bits, dither_hz));
      meta.input = fmt::format("replaying {}", info.data_file.filename().string());
      meta.adc_bits = info.bits;
      rlg::hal::ReplayAdcSource src(info);
      run_firmware(src, cfg, col, "replaying the capture through the firmware", threads >= 2);
    }
    meta.sample_rate_hz = col.fs;
    meta.dither_frequency_hz = dither_hz;
    meta.output_rate_hz = 1.0;
    meta.sync = "turnaround";
    meta.interpolation = true;
    meta.calibration = "none";
    const std::filesystem::path dir(out_dir);
    auto write_records = [&] {
      std::filesystem::create_directories(dir);
      rlg::host::RecordsWriter rec(dir / "records.csv", meta);
      for (const auto& r : col.records) rec.add(r);
      rec.commit();
    };
    if (rlg::host::interrupted()) {
      // Keep what is whole: every record made, and a report that says the
      // run was cut short (no analysis of a shortened experiment); figures
      // of an earlier run in the folder would describe other records: gone.
      write_records();
      const double secs = col.records.empty() ? 0.0 : col.records.back().t_end_s;
      const nlohmann::json rep = {{"interrupted", {{"signal", rlg::host::interrupt_name()}, {"records", col.records.size()},
                                                   {"gyro_time_s", secs}}},
                                  {"records", col.records.size()}};
      rlg::host::OutputFile report(dir / "report.json");
      report.write(rep.dump(2) + "\n");
      report.commit();
      for (const char* f : kFigures) {
        std::error_code ec;
        std::filesystem::remove(dir / f, ec);
      }
      message(stderr, "rlg-paper: interrupted by {} after {:.1f} s of gyro time: wrote {}/records.csv ({} "
                         "records) and report.json (interrupted; no analysis)\n", rlg::host::interrupt_text(), secs,
                         out_dir, col.records.size());
      return rlg::host::kInterruptedExit;
    }
    rlg::host::CalibrationOptions opt;
    opt.sample_rate_hz = col.fs;
    opt.arcsec_per_count = arcsec_per_count;
    const rlg::host::Calibration cal = rlg::host::calibrate(col.records, opt);
    std::vector<double> x, g, fl;
    for (const auto& r : col.records) {
      if (r.status != 0) continue;
      x.push_back(r.x_counts * arcsec_per_count);  // arcsec per 1 s = deg/h
      g.push_back((r.x_counts - cal.a * r.y_samples - cal.b * r.z_samples) * arcsec_per_count);
      // The same seconds of the truth floor (the record ending at k s covers second k).
      const auto k = static_cast<long long>(std::llround(r.t_end_s)) - 1;
      if (have_floor && k >= 0 && static_cast<std::size_t>(k) < floor_truth.per_s.size()) {
        fl.push_back(4.0 * floor_truth.per_s[static_cast<std::size_t>(k)] * arcsec_per_count);
      }
    }
    if (fl.size() != g.size()) fl.clear();  // a second without its truth: no floor
    std::vector<rlg::host::AdevPoint> ax, ag, af;
    const rlg::host::ArwReadings rx = rlg::host::arw_readings(x, 1.0, &ax), rg = rlg::host::arw_readings(g, 1.0, &ag);
    const rlg::host::ArwReadings rf = fl.empty() ? rlg::host::ArwReadings{} : rlg::host::arw_readings(fl, 1.0, &af);
    // The floor's slope line read over G's own tau range (the -1/2 line fixed, weighted by edf, as fit_arw
    // does): each curve's longest -1/2 run may start or end at another tau on a short run, and the ratio
    // after / floor by the slope line should compare the same taus.
    std::optional<double> floor_line_on_g;
    if (rg.line && !af.empty()) {
      double s = 0, sw = 0;
      for (const auto& p : af) {
        if (p.tau_s < rg.line->tau_min_s * (1 - 1e-9) || p.tau_s > rg.line->tau_max_s * (1 + 1e-9) || !(p.adev > 0)) continue;
        s += p.edf * std::log(p.adev * std::sqrt(p.tau_s / 3600.0));
        sw += p.edf;
      }
      if (sw > 0) floor_line_on_g = std::exp(s / sw);
    }
    const auto& arw_x = rx.arw;
    const auto& arw_g = rg.arw;
    // The table.
    message(stdout, "\nThe paper's experiment ({:.0f} s of records; Fan et al. 2023 used 1 h of a real gyro)\n", cal.span_s);
    message(stdout, "  {:<34} {:>14} {:>14}\n", "", "this run", "paper");
    auto cell = [](const std::optional<double>& v, const char* f) { return v ? fmt::format(fmt::runtime(f), *v) : std::string("-"); };
    message(stdout, "  {:<34} {:>14} {:>14}\n", "ARW before compensation, deg/rt h", cell(arw_x, "{:.3e}"), "1.53e-03");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "ARW after compensation, deg/rt h", cell(arw_g, "{:.3e}"), "3.14e-04");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "  before, -1/2 slope line", cell(rx.arw_line, "{:.3e}"), "-");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "  after, -1/2 slope line", cell(rg.arw_line, "{:.3e}"), "-");
    if (rf.arw || rf.arw_line) {
      message(stdout, "  {:<34} {:>14} {:>14}\n", "truth floor (input + intrinsic)", cell(rf.arw, "{:.3e}"), "-");
      message(stdout, "  {:<34} {:>14} {:>14}\n", "  floor, -1/2 slope line", cell(rf.arw_line, "{:.3e}"), "-");
      std::optional<double> over, over_line;
      if (rg.arw && rf.arw && *rf.arw > 0) over = *rg.arw / *rf.arw;
      if (rg.arw_line && floor_line_on_g && *floor_line_on_g > 0) over_line = *rg.arw_line / *floor_line_on_g;
      message(stdout, "  {:<34} {:>14} {:>14}\n", "  floor, slope line on G's taus", cell(floor_line_on_g, "{:.3e}"), "-");
      message(stdout, "  {:<34} {:>14} {:>14}\n", "after / floor (fit, slope line)",
                 fmt::format("{} {}", cell(over, "{:.3f}"), cell(over_line, "{:.3f}")), "-");
    }
    message(stdout, "  {:<34} {:>14} {:>14}\n", "angle noise before, arcsec", cell(rx.angle_noise_arcsec, "{:.4f}"), "-");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "angle noise after, arcsec", cell(rg.angle_noise_arcsec, "{:.4f}"), "-");
    std::optional<double> ratio;
    if (arw_x && arw_g && *arw_g > 0) ratio = *arw_x / *arw_g;
    message(stdout, "  {:<34} {:>14} {:>14}\n", "ratio", cell(ratio, "{:.2f}"), "4.87");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "lock-in estimated, deg/h", cell(cal.lockin_deg_per_h, "{:.2f}"), "109");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "lock-in true, deg/h", cell(lockin_true, "{:.2f}"), "-");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "offset angle estimated, deg", fmt::format("{:.2f}", cal.offset_angle_deg), "-");
    message(stdout, "  {:<34} {:>14} {:>14}\n", "offset angle true, deg", cell(offset_true, "{:.2f}"), "-");
    if (intrinsic && *intrinsic > 0) message(stdout, "  (intrinsic white rate noise of the simulated gyro: {:.2e} deg/rt h)\n", *intrinsic);
    if (rx.fit && rg.fit) {
      message(stdout, "  ARW from the IEEE 952 fit of the five terms over tau {:.0f} to {:.0f} s (X), {:.0f} to {:.0f} s (G)\n",
                 rx.fit->tau_min_s, rx.fit->tau_max_s, rg.fit->tau_min_s, rg.fit->tau_max_s);
    }
    if (rx.line) message(stdout, "  slope lines over tau {:.0f} to {:.0f} s (X), ", rx.line->tau_min_s, rx.line->tau_max_s);
    if (rg.line) message(stdout, "{:.0f} to {:.0f} s (G)", rg.line->tau_min_s, rg.line->tau_max_s);
    message(stdout, "\n");
    nlohmann::json rep = {{"records", col.records.size()}, {"span_s", cal.span_s}, {"arcsec_per_count", arcsec_per_count},
                          {"a", cal.a}, {"b", cal.b}, {"a_se", cal.a_se}, {"b_se", cal.b_se},
                          {"lockin_deg_h", cal.lockin_deg_per_h.value_or(0.0)}, {"offset_angle_deg", cal.offset_angle_deg},
                          {"paper", {{"arw_before_deg_rt_h", 1.53e-3}, {"arw_after_deg_rt_h", 3.14e-4}, {"lockin_deg_h", 109.0}}}};
    if (arw_x) rep["arw_before_deg_rt_h"] = *arw_x;
    if (arw_g) rep["arw_after_deg_rt_h"] = *arw_g;
    if (rx.arw_line) rep["arw_before_slope_line_deg_rt_h"] = *rx.arw_line;
    if (rg.arw_line) rep["arw_after_slope_line_deg_rt_h"] = *rg.arw_line;
    if (rf.arw) rep["arw_floor_deg_rt_h"] = *rf.arw;
    if (rf.arw_line) rep["arw_floor_slope_line_deg_rt_h"] = *rf.arw_line;
    if (floor_line_on_g) rep["arw_floor_slope_line_on_after_taus_deg_rt_h"] = *floor_line_on_g;
    if (rf.fit) rep["noise_fit_floor"] = rlg::host::noise_fit_json(*rf.fit);
    if (rx.fit) rep["angle_noise_before_arcsec"] = *rx.angle_noise_arcsec;
    if (rg.fit) rep["angle_noise_after_arcsec"] = *rg.angle_noise_arcsec;
    if (rx.fit) rep["noise_fit_before"] = rlg::host::noise_fit_json(*rx.fit);
    if (rg.fit) rep["noise_fit_after"] = rlg::host::noise_fit_json(*rg.fit);
    if (lockin_true) rep["lockin_true_deg_h"] = *lockin_true;
    if (offset_true) rep["offset_angle_true_deg"] = *offset_true;
    nlohmann::json adev = nlohmann::json::array();
    for (std::size_t i = 0; i < ax.size(); ++i) {
      adev.push_back({{"tau_s", ax[i].tau_s}, {"x", ax[i].adev}, {"x_lo", ax[i].lo}, {"x_hi", ax[i].hi},
                      {"g", i < ag.size() ? ag[i].adev : 0.0}, {"g_lo", i < ag.size() ? ag[i].lo : 0.0},
                      {"g_hi", i < ag.size() ? ag[i].hi : 0.0}});
      if (i < af.size()) adev.back()["floor"] = af[i].adev;
    }
    rep["adev_deg_h"] = adev;
    // The outputs, now that nothing can be refused any more (a refusal above
    // leaves an existing folder as it was).
    write_records();
    {
      rlg::host::OutputFile report(dir / "report.json");
      report.write(rep.dump(2) + "\n");
      report.commit();
    }
    message(stdout, "rlg-paper: wrote {}/records.csv and report.json\n", out_dir);
    // Plots (Figs. 2-5) with the project's Python environment, when it is there.
    if (!python.empty() && std::filesystem::exists(python)) {
      bool stopped = false;
      const int rc = run_plots(python, RLG_PLOTS_SCRIPT, out_dir, stopped);
      if (stopped || rlg::host::interrupted()) {
        message(stderr, "rlg-paper: interrupted by {} while plotting: records.csv and report.json are whole, "
                           "the figures finished before it are in place\n", rlg::host::interrupt_text());
        return rlg::host::kInterruptedExit;
      }
      if (rc != 0) {
        message(stderr, "rlg-paper: the plots failed ({} {} {}: {})\n", python, RLG_PLOTS_SCRIPT, out_dir,
                   rc < 0 ? "could not be started" : fmt::format("exit status {}", rc));
        return 1;
      }
    } else {
      message(stdout, "rlg-paper: no plots: {} not found (create it: /usr/bin/python3 -m venv build/venv && "
                 "build/venv/bin/pip install -r host_tools/python/requirements.txt)\n", python);
    }
  } catch (const rlg::host::UsageError& e) {
    message(stderr, "rlg-paper: {}\n", e.what());
    return rlg::host::kUsageExit;
  } catch (const rlg::sim::ScenarioError& e) {
    message(stderr, "rlg-paper: invalid scenario: {}\n", e.what());
    return 2;
  } catch (const rlg::hal::CaptureError& e) {
    message(stderr, "rlg-paper: bad capture: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    message(stderr, "rlg-paper: {}\n", e.what());
    return 1;
  }
  return 0;
}
