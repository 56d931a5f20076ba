// rlg-run: run the firmware pipeline on a capture (replay) or on a live
// simulation (host-in-the-loop), and write its output records as CSV.
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "calibration.hpp"
#include "command_line.hpp"
#include "fw_record.hpp"
#include "interrupt.hpp"
#include "output_file.hpp"
#include "pipeline_setup.hpp"
#include "progress.hpp"
#include "records.hpp"
#include "run_files.hpp"
#include "standard_streams.hpp"
#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/hal/replay/adc_source.hpp"
#include "rlg/hal/replay/capture_format.hpp"
#include "rlg/hal/replay/stream_adc_source.hpp"
#include "rlg/hal/run_loop.hpp"
#include "rlg/hal/sim/adc_source.hpp"
#include "rlg/sim/scenario.hpp"

using rlg::host::message;

namespace {

/// Where the records and crossings go (the pipeline's sinks). The sinks are
/// called from inside the firmware, which is built without exceptions: a
/// failed write is kept in `error` and stops the run between blocks.
struct Outputs {
  std::unique_ptr<rlg::host::RecordsWriter> records;
  std::unique_ptr<rlg::host::OutputFile> crossings;
  std::unique_ptr<rlg::host::OutputFile> candump;  ///< the frames the gyro would send, candump -L format
  rlg::fw::can::FrameFormat can_format = rlg::fw::can::FrameFormat::Classic;
  std::string can_iface = "can0";
  double fs = 0;
  std::uint64_t last_end_sample = 0;  ///< the last record's (a stream's end report)
  std::uint32_t status_seen = 0;
  std::string error;  ///< the first failed write
};

void write_record_or_throw(Outputs* o, const rlg::fw::OutputRecord& r) {
  o->records->add(rlg::host::from_firmware(r, o->fs));
  o->status_seen |= r.status;
  o->last_end_sample = r.end_sample;
  if (o->candump) {
    rlg::fw::can::Frame frames[rlg::fw::can::kMaxFramesPerRecord];
    const std::uint32_t n = rlg::fw::can::pack_record(r, o->can_format, frames);
    // Stamped with the record's end instant in stream time.
    const auto t_us = static_cast<std::uint64_t>(std::llround(static_cast<double>(r.end_sample) / o->fs * 1e6));
    char line[256];
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::size_t len = rlg::fw::can::format_candump_line(frames[i], t_us, o->can_iface.c_str(), line, sizeof line - 1);
      if (len > 0) {
        line[len] = '\n';
        o->candump->write(std::string_view(line, len + 1));
      }
    }
  }
}

void write_record(void* ctx, const rlg::fw::OutputRecord& r) {
  auto* o = static_cast<Outputs*>(ctx);
  if (!o->error.empty()) return;
  try {
    write_record_or_throw(o, r);
  } catch (const std::exception& e) {
    o->error = e.what();
  }
}

void write_crossing(void* ctx, const rlg::fw::CrossingResult& c) {
  auto* o = static_cast<Outputs*>(ctx);
  if (!o->error.empty()) return;
  try {
    o->crossings->write(fmt::format("{:.9f},{},{:.9f},{:.6f},{:.9f},{:.9f},{:.6f},{:.6f}\n",
                                  static_cast<double>(c.t0_q16) / 65536.0 / o->fs, c.direction,
                                  static_cast<double>(c.phase_q32) / 4294967296.0, static_cast<double>(c.s_q16) / 65536.0,
                                  c.sin_h1_q30 / 1073741824.0, c.sin_h2_q30 / 1073741824.0,
                                  static_cast<double>(c.p1_q16) / 65536.0, static_cast<double>(c.p2_q16) / 65536.0));
  } catch (const std::exception& e) {
    o->error = e.what();
  }
}

/// A raw capture whose dither measures more than 5 % from the nominal
/// frequency (status_bits::kDitherFrequencyOff) was given a wrong --fs or
/// --dither-frequency: everything the firmware makes of it is wrong, so it
/// is refused (exit 2) before any output is written.
int refuse_dither_frequency(const rlg::fw::PipelineState& st, double fs, double dither_hz) {
  const double measured_hz =
      static_cast<double>(rlg::fw::dither_measured_millihz(st.detect, st.cfg.sample_rate_hz)) / 1000.0;
  // The sample rate the nominal dither implies, to 4 significant digits (the
  // measurement is good to ~1e-4).
  const double implied_fs = std::stod(fmt::format("{:.4g}", fs * dither_hz / measured_hz));
  message(stderr,
             "rlg-run: the dither measures {:.2f} Hz in this capture, more than 5 % from the nominal {:.2f} Hz: "
             "--fs or --dither-frequency is wrong. If the dither is {:.2f} Hz the capture was sampled at about "
             "{:.0f} Hz (--fs {:.0f}); if it was sampled at {:.0f} Hz the dither is about {:.2f} Hz "
             "(--dither-frequency {:.2f}). Nothing written.\n",
             measured_hz, dither_hz, dither_hz, implied_fs, implied_fs, fs, measured_hz, measured_hz);
  return 2;
}

template <typename Source>
int run(Source& src, const rlg::fw::PipelineConfig& cfg, Outputs& out, bool quiet, const std::string& what,
        std::uint32_t block_pairs, bool refuse_wrong_dither = false, double dither_hz = 0) {
  auto st = std::make_unique<rlg::fw::PipelineState>();  // once, at start-up
  const rlg::fw::Status status = rlg::fw::pipeline_init(*st, cfg, rlg::fw::RecordSink{write_record, &out});
  if (status != rlg::fw::Status::Ok) {
    message(stderr, "rlg-run: invalid firmware configuration: {}\n", rlg::fw::status_text(status));
    return 2;
  }
  if (out.crossings && rlg::fw::pipeline_attach_crossing_sink(*st, rlg::fw::CrossingSink{write_crossing, &out}) !=
                           rlg::fw::Status::Ok) {
    message(stderr, "rlg-run: cannot attach the crossings output\n");
    return 1;
  }
  std::vector<std::int16_t> buf(2 * std::size_t{block_pairs});  // each read delivers at most this many pairs
  const auto t0 = std::chrono::steady_clock::now();
  rlg::host::Progress progress("rlg-run", !quiet);
  const std::int64_t total = src.total_pairs();
  std::uint64_t done = 0;
  bool dither_off = false;
  const rlg::hal::RunEnd end = rlg::hal::run_blocks(src, *st, buf, [&](const rlg::hal::AdcRead& r) {
    done += r.pairs;
    if (refuse_wrong_dither && st->detect.frequency_off && st->fe.corr.valid) {
      dither_off = true;
      return false;
    }
    if (progress.due(r.end)) {
      const double wall = progress.elapsed_s();
      const double secs = static_cast<double>(done) / out.fs;
      progress.print(fmt::format("{} {}  {:.1f} s of samples, {:.1f}x real time, {} records", what,
                                 total > 0 ? fmt::format("{:5.1f} %", 100.0 * static_cast<double>(done) /
                                                                          static_cast<double>(total))
                                           : std::string("stream"),
                                 secs, wall > 0 ? secs / wall : 0.0, out.records->count()));
    }
    // A failed write, or SIGINT / SIGTERM: stop at this block boundary (the
    // records made so far are whole, each candump line too).
    return out.error.empty() && !rlg::host::interrupted();
  });
  progress.finish();
  if (dither_off) return refuse_dither_frequency(*st, out.fs, dither_hz);
  if (!out.error.empty()) {
    message(stderr, "rlg-run: {}\n", out.error);
    return 1;
  }
  if (end.status != rlg::fw::Status::Ok) {
    message(stderr, "rlg-run: the firmware refused a block: {}\n", rlg::fw::status_text(end.status));
    return 1;
  }
  if (end.stopped && rlg::host::interrupted()) {
    message(stderr, "rlg-run: interrupted by {} after {} sample pairs ({:.3f} s of samples{}): keeping the {} records "
               "made\n", rlg::host::interrupt_text(), done, static_cast<double>(done) / out.fs,
               total > 0 ? fmt::format(", {:.1f} % of the input", 100.0 * static_cast<double>(done) / static_cast<double>(total))
                         : std::string(),
               out.records->count());
    return rlg::host::kInterruptedExit;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  message(stdout, "rlg-run: {} sample pairs in {:.2f} s ({:.1f}x real time); {} crossings, {} records; flags seen: {}\n", done,
             wall, static_cast<double>(done) / out.fs / wall, st->acc.crossings, out.records->count(),
             rlg::host::status_names(out.status_seen));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const rlg::host::StandardStreams streams = rlg::host::guard_standard_streams();
  CLI::App app{"Run the lock-in compensation firmware on a capture or a live simulation and write its output records "
               "(X, Y, Z per output period) as CSV."};
  std::string capture, raw, simulate;
  std::vector<std::string> overrides;
  double fs = 0, full_scale = 1.0, duration = 0, dither_hz = 0, output_rate = 1.0;
  std::uint32_t block_pairs = rlg::fw::kMaxBlockSamples;
  int bits = 0, boxcar = 1, window = 0;
  std::string out = "records.csv", crossings_out, sync = "turnaround", calibration;
  bool no_interp = false, quiet = false;
  auto* src_group = app.add_option_group("source", "where the samples come from (exactly one)");
  src_group->add_option("--capture", capture, "capture sidecar (capture.json, as rlg-sim writes), or a 2-channel 16-bit PCM "
                        "WAV (needs --bits) or an int16 (N, 2) .npy (needs --fs, --bits), or a sidecar FILE.json beside");
  src_group->add_option("--raw", raw, "raw little-endian interleaved int16 capture, - for stdin, or a FIFO or character "
                        "device read to its end (needs --fs, --bits, --dither-frequency)");
  src_group->add_option("--simulate", simulate, "host-in-the-loop: a scenario name (paper, paper-noisy) or JSON file");
  src_group->require_option(1);
  // Ranges are checked here or, for what becomes a firmware setting, by
  // pipeline_config() before anything is narrowed (--output-rate 4294968.296
  // is refused, not wrapped to 1 record/s).
  app.add_option("--fs", fs, "raw capture, .npy: sample rate, Hz")->check(rlg::host::above(0));
  app.add_option("--bits", bits, "raw capture, WAV, .npy: ADC bits (codes right-justified)")->check(rlg::host::within(2, 16));
  auto* full_scale_opt = app.add_option("--full-scale", full_scale, "raw capture: ADC full scale, V (informational)")
                             ->check(rlg::host::within(1e-6, 1e4));
  app.add_option("--set", overrides, "simulation: override a scenario field, e.g. --set adc.bits=12");
  app.add_option("-d,--duration", duration, "simulation: seconds to simulate")->check(rlg::host::above(0));
  app.add_option("--dither-frequency", dither_hz, "nominal dither frequency, Hz (default: from the sidecar or scenario)")
      ->check(rlg::host::above(0));
  app.add_option("-r,--output-rate", output_rate, "output records per second (1 for calibration; 100, 1000 for navigation)")
      ->capture_default_str();
  app.add_option("--sync", sync, "dither removal: turnaround (default, exact for any noise injection) or midway")
      ->check(CLI::IsMember({"turnaround", "midway"}));
  app.add_option("--boxcar", boxcar, "sync low-pass: boxcar over this many turnarounds [1, 16]")->capture_default_str();
  app.add_option("--window", window, "turnaround fit's half width, samples: at least 16 fit points a side and at most a "
                 "quarter of the dither half cycle, 64 to 699 at 2 MHz and 359 Hz (default: +-45 deg of dither phase "
                 "less 8 us, 340 us at 359 Hz)");
  app.add_option("--calibration", calibration, "calibration file from rlg-calib: the records then carry G = X - a Y - b Z");
  std::uint32_t estimate_window = 0, estimate_slices = 8;
  app.add_option("--estimate", estimate_window,
                 "on-device estimation of a and b over a sliding window of this many records (e.g. 600 at 1 Hz)");
  app.add_option("--estimate-slices", estimate_slices, "the window slides in this many steps [1, 16]")->capture_default_str();
  app.add_flag("--no-interpolation", no_interp, "counter only (quarter-fringe counts), no sub-count interpolation");
  app.add_option("--block-pairs", block_pairs,
                 "sample pairs per ADC block handed to the firmware, as a board reads them (512 on the STM32H7, "
                 "1024 on the Linux board); the records are the same for any block size")
      ->check(rlg::host::within(1, rlg::fw::kMaxBlockSamples))
      ->capture_default_str();
  app.add_option("-o,--out", out, "records CSV")->capture_default_str();
  app.add_option("--crossings", crossings_out, "also write every analysed crossing to this CSV");
  std::string candump_out;
  bool can_fd = false;
  app.add_option("--candump", candump_out,
                 "also write the record frames the gyro sends on CAN (firmware/can-protocol.md) as a candump -L log");
  app.add_flag("--can-fd", can_fd, "--candump: one 64-byte CAN FD frame per record instead of seven classic frames");
  app.add_flag("-q,--quiet", quiet, "no progress line");
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;
  rlg::host::install_interrupt_handlers();  // Ctrl-C stops at a block boundary, outputs kept whole

  try {
    std::optional<rlg::hal::ReplayAdcSource> replay;
    std::optional<rlg::hal::StreamAdcSource> stream;
    std::optional<rlg::hal::SimAdcSource> simulation;
    std::vector<rlg::host::RunFile> inputs;
    std::string what;
    if (!simulate.empty()) {
      std::filesystem::path base;
      nlohmann::json doc = rlg::sim::scenario_document(simulate, &base);
      rlg::sim::apply_overrides(doc, overrides);
      if (duration > 0) doc["duration_s"] = duration;
      const rlg::sim::Scenario sc = rlg::sim::parse_scenario(doc, base);
      for (const auto& f : rlg::sim::scenario_files(simulate, sc, base)) inputs.push_back({"the scenario", f});
      simulation.emplace(sc);
      fs = sc.sample_rate_hz;
      bits = sc.adc_bits;
      if (dither_hz <= 0) dither_hz = sc.dither_frequency_hz;
      what = fmt::format("simulating \"{}\"", sc.name);
    } else {
      if (raw == "-" && streams.stdin_closed) {
        throw rlg::host::UsageError("--raw -: stdin is closed (started with <&-): there are no samples to read");
      }
      const rlg::hal::CaptureHints hints{bits, fs, full_scale_opt->count() ? full_scale : 0.0};
      const rlg::hal::CaptureInfo info = !capture.empty() ? rlg::hal::open_capture(capture, hints)
                                                          : rlg::hal::describe_raw_capture(raw, fs, bits, full_scale);
      if (!capture.empty()) {
        inputs.push_back({"--capture", capture});
        for (const auto& f : rlg::hal::capture_files(info)) {
          inputs.push_back({fmt::format("the data of --capture {}", capture), f});
        }
      } else {
        inputs.push_back({"--raw", raw == "-" ? std::filesystem::path("/dev/stdin") : std::filesystem::path(raw)});
      }
      if (dither_hz <= 0) dither_hz = info.dither_frequency_hz.value_or(0.0);
      if (dither_hz <= 0) throw rlg::host::UsageError("give --dither-frequency (the capture does not say)");
      fs = info.sample_rate_hz;
      bits = info.bits;
      if (info.is_stream()) {
        stream.emplace(info);
        what = fmt::format("reading {}", raw == "-" ? std::string("stdin") : raw);
      } else {
        replay.emplace(info);
        what = fmt::format("replaying {}", info.data_file.filename().string());
      }
    }
    if (!calibration.empty()) inputs.push_back({"--calibration", calibration});
    std::vector<rlg::host::RunFile> outputs = {{"--out", out}};
    if (!crossings_out.empty()) outputs.push_back({"--crossings", crossings_out});
    if (!candump_out.empty()) outputs.push_back({"--candump", candump_out});
    rlg::host::check_run_files(inputs, outputs);

    rlg::host::FirmwareSettings settings = rlg::host::settings_for(fs, bits, dither_hz);
    settings.output_rate_hz = output_rate;
    settings.sync = sync == "midway" ? rlg::fw::SyncMethod::MidwayPhase : rlg::fw::SyncMethod::Turnaround;
    settings.boxcar = boxcar;
    settings.window_half_width = window;
    settings.interpolation = !no_interp;
    settings.estimate_records = estimate_window;
    settings.estimate_slices = estimate_slices;
    if (!calibration.empty()) {
      settings.compensation = rlg::host::read_calibration_file(calibration, fs);  // its sample rate must be this run's
      if (!settings.compensation->warning.empty()) {
        message(stderr, "rlg-run: warning: {}\n", settings.compensation->warning);
      }
    }
    const rlg::fw::PipelineConfig cfg = rlg::host::pipeline_config(settings);

    rlg::host::RecordsMeta meta;
    meta.source = "rlg-run";
    meta.input = what;
    meta.sample_rate_hz = fs;
    meta.adc_bits = bits;
    meta.dither_frequency_hz = dither_hz;
    meta.output_rate_hz = output_rate;
    meta.sync = sync;
    meta.interpolation = !no_interp;
    meta.calibration = calibration.empty() ? "none" : calibration;
    Outputs outs;
    outs.fs = fs;
    outs.records = std::make_unique<rlg::host::RecordsWriter>(out, meta);
    if (can_fd) outs.can_format = rlg::fw::can::FrameFormat::Fd;
    if (!candump_out.empty()) outs.candump = std::make_unique<rlg::host::OutputFile>(candump_out);
    if (!crossings_out.empty()) {
      outs.crossings = std::make_unique<rlg::host::OutputFile>(crossings_out);
      outs.crossings->write("t0_s,direction,phase_fringes,s_samples,sin_h1,sin_h2,p1_samples,p2_samples\n");
    }
    // A raw capture's --fs and --dither-frequency are the user's word: a
    // dither that measures more than 5 % off refuses the run. (A sidecar's
    // and a scenario's come with the samples; their records are flagged.)
    const bool user_rates = !raw.empty();
    const int rc = simulation ? run(*simulation, cfg, outs, quiet, what, block_pairs)
                   : stream   ? run(*stream, cfg, outs, quiet, what, block_pairs, user_rates, dither_hz)
                              : run(*replay, cfg, outs, quiet, what, block_pairs, user_rates, dither_hz);
    if (rc != 0 && rc != rlg::host::kInterruptedExit) return rc;
    if (stream && rc == 0) {
      message(stderr, "rlg-run: {}\n", stream->end_report(outs.last_end_sample, outs.records->count()));
    }
    outs.records->commit();
    if (outs.crossings) outs.crossings->commit();
    if (outs.candump) outs.candump->commit();
    message(stdout, "rlg-run: wrote {}{}{}{}\n", out, crossings_out.empty() ? "" : " and " + crossings_out,
                       candump_out.empty() ? "" : " and " + candump_out,
                       rc == 0 ? "" : fmt::format(" ({} records, up to the {})", outs.records->count(),
                                                  rlg::host::interrupt_name()));
    return rc;
  } catch (const rlg::host::UsageError& e) {
    message(stderr, "rlg-run: {}\n", e.what());
    return rlg::host::kUsageExit;
  } catch (const rlg::hal::CaptureError& e) {
    message(stderr, "rlg-run: bad capture: {}\n", e.what());
    return 2;
  } catch (const rlg::host::CalibrationError& e) {
    message(stderr, "rlg-run: bad calibration: {}\n", e.what());
    return 2;
  } catch (const rlg::host::SettingsError& e) {
    // The setting as the user gave it: an option, or the capture's or scenario's value.
    const std::string& f = e.field();
    const char* from = f == "output_rate_hz"        ? " (--output-rate)"
                       : f == "dither_frequency_hz" ? " (--dither-frequency, or the capture's or scenario's)"
                       : f == "sample_rate_hz"      ? " (--fs, or the capture's or scenario's)"
                       : f == "adc_bits"            ? " (--bits, or the capture's or scenario's)"
                       : f == "boxcar"              ? " (--boxcar)"
                       : f == "window_half_width"   ? " (--window)"
                       : f == "estimate_records"    ? " (--estimate, --estimate-slices)"
                                                    : "";
    message(stderr, "rlg-run: invalid firmware configuration{}: {}\n", from, e.what());
    return 2;
  } catch (const rlg::sim::ScenarioError& e) {
    message(stderr, "rlg-run: invalid scenario: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    message(stderr, "rlg-run: {}\n", e.what());
    return 1;
  }
}
