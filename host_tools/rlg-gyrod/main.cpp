// rlg-gyrod: the gyro on a Linux board. The ADC front end on spidev with
// its data-ready line on a GPIO (libgpiod), the firmware pipeline, and the
// CAN node on SocketCAN. Configured by a JSON file with command-line options
// over it; logs to stderr with sd-daemon priority prefixes; stops cleanly
// on SIGTERM / SIGINT. host_tools/rlg-gyrod/packaging/README.md describes the options, the
// configuration fields and the exit codes.
#include <unistd.h>

#include <filesystem>

#include <CLI/CLI.hpp>

#include "command_line.hpp"
#include "daemon_config.hpp"
#include "daemon.hpp"
#include "interrupt.hpp"
#include "log.hpp"
#include "run_files.hpp"
#include "standard_streams.hpp"

int main(int argc, char** argv) {
  using namespace rlg::gyrod;
  rlg::host::guard_standard_streams();
  CLI::App app{"rlg-gyrod: ring laser gyro lock-in compensation on a Linux board. Reads the ADC front end "
               "(hal/adc-wire-protocol.md) over spidev on its data-ready GPIO edge, runs the firmware pipeline and "
               "sends the records on SocketCAN (firmware/can-protocol.md); takes configuration commands from the bus."};
  app.set_version_flag("--version", "rlg-gyrod 0.1.0 (libgpiod " RLG_GPIOD_VERSION ", v" + std::to_string(RLG_GPIOD_API) + " API)");
  std::string config_file;
  app.add_option("-c,--config", config_file, "JSON configuration file (host_tools/rlg-gyrod/packaging/rlg-gyrod.json shows every field); options below override it");

  // Every override: the option, the JSON path it sets, and its value.
  Origins origins;
  std::vector<std::function<void(nlohmann::json&)>> apply;
  auto over = [&](const std::string& name, const std::string& path, auto& var, const std::string& help) {
    CLI::Option* o = app.add_option(name, var, help + " (" + path + ")");
    apply.push_back([&origins, &var, o, path](nlohmann::json& doc) {
      if (o->count() == 0) return;
      set_path(doc, path, var);
      origins[path] = o->get_name();  // the long name, "--spi-device"
    });
    return o;
  };
  std::string spi_device, gpio_chip, can_if, calibration, records, sync, log_prefix = "auto";
  std::int64_t spi_speed = 0, watermark = 0, sample_rate = 0, bits = 0, gpio_line = 0, bitrate = 0, data_bitrate = 0, boxcar = 0;
  std::int64_t estimate = 0, estimate_slices = 0, max_message = 0, priority = 0, cpu = 0;
  std::string sched;
  double dither = 0, output_rate = 0, exit_after = 0, end_idle = 0, stats = 0, flush = 0;
  bool can_fd = false, can_classic = false, exit_at_end = false, check_config = false, debug = false;
  over("--spi-device", "adc.spi_device", spi_device, "spidev node of the ADC front end, e.g. /dev/spidev0.0");
  over("--spi-speed", "adc.spi_speed_hz", spi_speed, "SPI clock, Hz");
  over("--sample-rate", "adc.sample_rate_hz", sample_rate, "ADC sample rate the front end must report, Hz");
  over("--bits", "adc.bits", bits, "ADC bits the front end must report");
  over("--watermark", "adc.watermark", watermark, "sample pairs per block (FIFO watermark)");
  over("--max-message", "adc.max_message_bytes", max_message, "largest SPI message the driver takes (spidev.bufsiz)");
  over("--gpio-chip", "data_ready.chip", gpio_chip, "GPIO chip of the data-ready line: name, path, number or label");
  over("--gpio-line", "data_ready.line", gpio_line, "line offset of the data-ready signal on that chip");
  over("-i,--can-interface", "can.interface", can_if, "SocketCAN interface, e.g. can0 or vcan0");
  auto* fd_flag = app.add_flag("--can-fd", can_fd, "send each record as one 64-byte CAN FD frame (can.frames = \"fd\")");
  auto* classic_flag = app.add_flag("--can-classic", can_classic, "send each record as six classic frames (can.frames = \"classic\")");
  fd_flag->excludes(classic_flag);
  over("--bitrate", "can.bitrate", bitrate, "assumed nominal CAN bitrate, bit/s (for the bus-load check)");
  over("--data-bitrate", "can.data_bitrate", data_bitrate, "assumed CAN FD data bitrate, bit/s (for the bus-load check)");
  over("--dither-frequency", "pipeline.dither_frequency_hz", dither, "nominal dither frequency, Hz");
  over("-r,--output-rate", "pipeline.output_rate_hz", output_rate, "records per second (1 for calibration; 100, 1000 for navigation)");
  over("--sync", "pipeline.sync", sync, "dither removal: turnaround or midway")->check(CLI::IsMember({"turnaround", "midway"}));
  over("--boxcar", "pipeline.boxcar", boxcar, "sync low-pass: turnarounds averaged [1, 16]");
  over("--calibration", "pipeline.calibration", calibration, "calibration file from rlg-calib: G = X - a Y - b Z in the records");
  over("--estimate", "pipeline.estimate.records", estimate, "on-device estimation of a and b over this many records (0 off)");
  over("--estimate-slices", "pipeline.estimate.slices", estimate_slices, "the estimation window slides in this many steps");
  over("--records", "output.records", records, "also write the records as CSV (the format rlg-run writes)");
  over("--stats-interval", "output.stats_interval_s", stats, "log the counters every this many seconds (0 never)");
  over("--exit-after", "run.exit_after_s", exit_after, "stop after this many seconds (tests)");
  auto* end_flag = app.add_flag("--exit-at-end", exit_at_end, "stop at the end of the data: NOT_RUNNING, or no block for run.end_idle_s (tests)");
  over("--end-idle", "run.end_idle_s", end_idle, "--exit-at-end: seconds without a block that mean the end");
  over("--flush-timeout", "run.flush_timeout_s", flush, "at stop, seconds to go on sending queued frames");
  over("--sched", "realtime.policy", sched, "sample thread's scheduling: fifo (SCHED_FIFO at --priority) or other (as started)")
      ->check(CLI::IsMember({"fifo", "other"}));
  over("--priority", "realtime.priority", priority, "SCHED_FIFO priority of the sample thread [1, 99]");
  bool mlock_on = false, mlock_off = false;
  auto* mlock_flag = app.add_flag("--mlockall", mlock_on, "prefault and lock all memory, current and future (realtime.lock_memory = true)");
  auto* no_mlock_flag = app.add_flag("--no-mlockall", mlock_off, "do not lock memory (realtime.lock_memory = false)");
  mlock_flag->excludes(no_mlock_flag);
  over("--cpu", "realtime.cpu", cpu, "pin the sample thread to this CPU (-1: not pinned)");
  app.add_flag("--check-config", check_config, "print the resolved configuration and the CAN bus load, then exit (0 valid, 2 invalid)");
  app.add_option("--log-prefix", log_prefix, "sd-daemon priority prefixes on log lines: auto (when stderr is not a terminal), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}))
      ->capture_default_str();
  app.add_flag("--debug", debug, "also log debug lines");
  static_assert(kExitConfig == rlg::host::kUsageExit);
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;
  const bool prefixes = log_prefix == "always" || (log_prefix == "auto" && want_prefixes(STDERR_FILENO));
  Logger log(stderr, prefixes, debug);

  GyrodConfig cfg;
  rlg::fw::PipelineConfig pcfg;
  try {
    nlohmann::json doc = config_file.empty() ? nlohmann::json::object() : read_config_file(config_file);
    const std::string base = config_file.empty() ? std::string() : std::filesystem::absolute(config_file).parent_path().string();
    // Paths given on the command line are relative to the working folder.
    for (std::string* p : {&calibration, &records}) {
      if (!p->empty()) *p = std::filesystem::absolute(*p).lexically_normal().string();
    }
    for (const auto& f : apply) f(doc);
    if (can_fd || can_classic) {
      set_path(doc, "can.frames", can_fd ? "fd" : "classic");
      origins["can.frames"] = can_fd ? "--can-fd" : "--can-classic";
    }
    if (mlock_on || mlock_off) {
      set_path(doc, "realtime.lock_memory", mlock_on);
      origins["realtime.lock_memory"] = mlock_on ? "--mlockall" : "--no-mlockall";
    }
    if (end_flag->count() > 0) {
      set_path(doc, "run.exit_at_end", true);
      origins["run.exit_at_end"] = "--exit-at-end";
    }
    cfg = parse_config(doc, base, origins);
    pcfg = pipeline_config(cfg);
    std::vector<rlg::host::RunFile> inputs;
    if (!config_file.empty()) inputs.push_back({"--config", config_file});
    if (!cfg.calibration.empty()) inputs.push_back({"pipeline.calibration", cfg.calibration});
    if (!cfg.records.empty()) rlg::host::check_run_files(inputs, {{"output.records", cfg.records}});
  } catch (const rlg::host::UsageError& e) {
    log.error("invalid configuration: {}", e.what());
    return kExitConfig;
  } catch (const ConfigError& e) {
    log.error("invalid configuration: {}", e.what());
    return kExitConfig;
  } catch (const std::exception& e) {
    log.error("invalid configuration: {}", e.what());
    return kExitConfig;
  }

  const double load = can_bus_load(cfg);
  const std::string load_text = fmt::format("{:.1f} % of the CAN bus at {} bit/s{} ({} records/s, worst-case bit stuffing)", 100.0 * load,
                                            cfg.can_bitrate, cfg.can_fd ? fmt::format(", data {} bit/s", cfg.can_data_bitrate) : "",
                                            cfg.output_rate_hz);
  if (check_config) {
    const std::string text = fmt::format("{}\nbus load: {}\nlibgpiod: {} (v{} API)\n", to_json(cfg).dump(2), load_text,
                                         RLG_GPIOD_VERSION, RLG_GPIOD_API);
    return rlg::host::write_data(text, "rlg-gyrod", "the configuration") ? kExitOk : kExitFailure;
  }
  if (load > 0.5) {
    log.warning("records take {}: above 50 %, frames will queue behind other traffic and whole records be dropped; lower "
                "the output rate or use CAN FD", load_text);
  } else {
    log.info("records take {}", load_text);
  }

  // SIGTERM / SIGINT: stop cleanly (no SA_RESTART: a blocking wait returns EINTR and the loop sees the flag).
  rlg::host::install_interrupt_handlers(rlg::host::SyscallsAfterSignal::Interrupt);
  try {
    std::string error;
    rlg::hal::lnx::SpidevConfig sc;
    sc.device = cfg.spi_device;
    sc.speed_hz = cfg.spi_speed_hz;
    sc.mode = static_cast<std::uint8_t>(cfg.spi_mode);
    const auto spi = rlg::hal::lnx::open_spidev(sc, error);
    if (!spi) {
      log.error("ADC: {}", error);
      return kExitDevice;
    }
    rlg::hal::lnx::DataReadyConfig dc;
    dc.chip = cfg.gpio_chip;
    dc.line = cfg.gpio_line;
    rlg::hal::lnx::DataReady drdy(rlg::hal::lnx::make_gpiod_backend(), dc);
    const auto port = rlg::hal::lnx::make_socketcan_port();
    Devices dev{*spi, drdy, *port, rlg::hal::lnx::steady_clock(), nullptr, {}};
    return run_daemon(cfg, pcfg, dev, log, rlg::host::stop_requested());
  } catch (const std::exception& e) {
    log.error("{}", e.what());
    return kExitFailure;
  }
}
