// rlg-canlog: the host end of the gyro's CAN bus (firmware/can-protocol.md).
// Reads a SocketCAN interface or a candump -L log, reassembles the output
// records and writes the same records CSV as rlg-run (so rlg-calib and
// rlg-allan read either), reports sequence gaps, CRC errors, incomplete
// records and what the node status says, keeps a candump -L log of the
// traffic, and sends the configuration commands, each acknowledged.
//
// Exit codes: 0 done; 1 the interface or a file could not be used; 2 bad
// input (options, a calibration file, records of a protocol version this
// rlg-canlog does not read: refused, counted, the rest written); 3 a command was refused or not
// acknowledged in time; 130 stopped by SIGINT / SIGTERM (the records up to
// then, the candump copy and the summary are written whole). Malformed log
// lines are counted, listed with their line numbers and skipped.
#include <cstdio>
#include <ctime>
#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "calibration.hpp"
#include "bus.hpp"
#include "candump.hpp"
#include "command_line.hpp"
#include "commands.hpp"
#include "decoder.hpp"
#include "fw_record.hpp"
#include "interrupt.hpp"
#include "output_file.hpp"
#include "records.hpp"
#include "run_files.hpp"
#include "standard_streams.hpp"

using rlg::host::message;

namespace {

namespace can = rlg::fw::can;
using rlg::canlog::Received;

std::uint64_t realtime_us() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000U + static_cast<std::uint64_t>(ts.tv_nsec / 1000);
}

/// The records CSV and the candump copy, each written whole (a temporary
/// file renamed into place at the end, also after Ctrl-C).
struct Outputs {
  std::unique_ptr<rlg::host::RecordsWriter> csv;
  std::unique_ptr<rlg::host::OutputFile> candump;
  double fs = 2e6;
  void frame(const can::Frame& f, std::uint64_t time_us, const std::string& iface) {
    if (candump) candump->write(rlg::host::candump_line(f, time_us, iface) + "\n");
  }
  void flush() {
    if (csv) csv->flush();
    if (candump) candump->flush();
  }
  void commit() {
    if (csv) csv->commit();
    if (candump) candump->commit();
  }
};

/// "R,W" or "" (the device's defaults).
bool parse_window(const std::string& s, std::uint16_t& records, std::uint8_t& windows, std::string& why) {
  records = 0;
  windows = 0;
  if (s.empty()) return true;
  const auto comma = s.find(',');
  char* end = nullptr;
  const unsigned long r = std::strtoul(s.c_str(), &end, 10);
  if (end == s.c_str() || (comma == std::string::npos ? *end != '\0' : end != s.c_str() + comma) || r > 65535 ||
      r == 1) {
    why = fmt::format("records per sub-window \"{}\" must be 2..65535 (or 0 for the device's 75)", s.substr(0, comma));
    return false;
  }
  records = static_cast<std::uint16_t>(r);
  if (comma != std::string::npos) {
    const std::string w = s.substr(comma + 1);
    const unsigned long v = std::strtoul(w.c_str(), &end, 10);
    if (w.empty() || *end != '\0' || v > 16) {
      why = fmt::format("sub-windows \"{}\" must be 1..16 (or 0 for the device's 8)", w);
      return false;
    }
    windows = static_cast<std::uint8_t>(v);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const rlg::host::StandardStreams streams = rlg::host::guard_standard_streams();
  CLI::App app{
      "Log the gyro's CAN bus: read a SocketCAN interface or a candump -L log, reassemble the output records and "
      "write them as the same CSV as rlg-run; report sequence gaps, CRC errors and the node status; send the "
      "configuration commands (each waits for its ACK). Commands run in this order: --reset, --stop-calibration, "
      "--set-calibration or --compensation off, --start-calibration, --query-status."};
  std::string iface, log_file, out = "records.csv", candump_out, summary_out, set_cal, compensation, start_cal;
  double fs = 2e6, duration = 0, ack_timeout = 1.0;
  std::uint64_t count = 0;
  bool reset = false, stop_cal = false, query = false, quiet = false;
  auto* src = app.add_option_group("source", "where the frames come from (exactly one)");
  src->add_option("-i,--interface", iface, "SocketCAN interface (can0, vcan0): raw socket, CAN FD frames enabled");
  src->add_option("--log", log_file, "a candump -L log file (candump -L, rlg-run --candump, --candump-out)");
  src->require_option(1);
  auto* o_out = app.add_option("-o,--out", out, "records CSV (the columns of rlg-run)")->capture_default_str();
  auto* o_dump = app.add_option("--candump-out", candump_out,
                                "also write every frame received (and the commands sent) as a candump -L log");
  auto* o_sum = app.add_option("--summary", summary_out, "also write the summary (gaps, CRC errors, node status, ACKs) as JSON");
  auto* o_fs = app.add_option("--sample-rate", fs, "the gyro's ADC sample rate, Hz: t_end_s = end sample / this")
                   ->capture_default_str();
  auto* o_dur = app.add_option("-d,--duration", duration, "interface: stop logging after this many seconds (default: "
                                                          "until SIGINT / SIGTERM)")
                   ->check(rlg::host::within(0, 1e9));
  auto* o_count = app.add_option("-n,--count", count, "stop after this many records");
  app.add_option("--ack-timeout", ack_timeout, "seconds to wait for each command's ACK")->capture_default_str();
  app.add_flag("--reset", reset, "RESET: restart the gyro's pipeline from its boot configuration");
  app.add_flag("--stop-calibration", stop_cal, "STOP_CALIBRATION: stop on-device estimation (its last a, b stay)");
  auto* o_set = app.add_option("--set-calibration", set_cal,
                               "SET_A, SET_B, APPLY_AB 1 with a_q40, b_q40 of this calibration file (rlg-calib)");
  auto* o_comp = app.add_option("--compensation", compensation, "off: APPLY_AB 0, the records then carry G = X")
                     ->check(CLI::IsMember({"off"}));
  o_set->excludes(o_comp);
  auto* o_start = app.add_option("--start-calibration", start_cal,
                                 "START_CALIBRATION [records per sub-window,sub-windows] (default: the device's 75,8)")
                      ->expected(0, 1);
  app.add_flag("--query-status", query, "QUERY_STATUS: print a, b in force and the node flags");
  app.add_flag("-q,--quiet", quiet, "no progress line");
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;

  const bool any_command = reset || stop_cal || o_set->count() > 0 || o_comp->count() > 0 || o_start->count() > 0 || query;
  const bool live = !iface.empty();
  if (!(fs > 0) || fs > 1e10) {
    message(stderr, "rlg-canlog: --sample-rate must be a positive number of Hz (got {})\n", fs);
    return 2;
  }
  if (!(ack_timeout > 0) || ack_timeout > 600) {
    message(stderr, "rlg-canlog: --ack-timeout must be in (0, 600] s\n");
    return 2;
  }
  if (!live && any_command) {
    message(stderr, "rlg-canlog: commands need a live interface (-i): a log file cannot answer them\n");
    return 2;
  }
  std::uint16_t sub_records = 0;
  std::uint8_t sub_windows = 0;
  if (o_start->count() > 0) {
    std::string why;
    if (!parse_window(start_cal, sub_records, sub_windows, why)) {
      message(stderr, "rlg-canlog: --start-calibration: {}\n", why);
      return 2;
    }
  }
  std::optional<rlg::host::CalibrationFileValues> cal;
  if (o_set->count() > 0) {
    try {
      // The gyro's sample rate is known here only when --sample-rate was given.
      const std::optional<double> gyro_fs = o_fs->count() > 0 ? std::optional<double>(fs) : std::nullopt;
      cal = rlg::host::read_calibration_file(set_cal, gyro_fs);
      if (!cal->warning.empty()) message(stderr, "rlg-canlog: warning: {}\n", cal->warning);
      if (!gyro_fs && cal->sample_rate_hz) {
        message(stderr, "rlg-canlog: {} was made at {} Hz: make sure the gyro samples at that rate (give "
                   "--sample-rate to have it checked)\n", set_cal, *cal->sample_rate_hz);
      }
    } catch (const rlg::host::CalibrationError& e) {
      message(stderr, "rlg-canlog: bad calibration: {}\n", e.what());
      return 2;
    }
  }
  // Log unless only commands were asked for.
  const bool logging = !live || !any_command || o_out->count() > 0 || o_dump->count() > 0 || o_sum->count() > 0 ||
                       o_dur->count() > 0 || o_count->count() > 0;
  try {
    if (!live && log_file == "/dev/stdin" && streams.stdin_closed) {
      throw rlg::host::UsageError("--log /dev/stdin: stdin is closed (started with <&-): there is no log to read");
    }
    std::vector<rlg::host::RunFile> inputs, outputs;
    if (!live) inputs.push_back({"--log", log_file});
    if (o_set->count() > 0) inputs.push_back({"--set-calibration", set_cal});
    if (logging) outputs.push_back({"--out", out});
    if (!candump_out.empty()) outputs.push_back({"--candump-out", candump_out});
    if (!summary_out.empty()) outputs.push_back({"--summary", summary_out});
    rlg::host::check_run_files(inputs, outputs);
  } catch (const rlg::host::UsageError& e) {
    message(stderr, "rlg-canlog: {}\n", e.what());
    return rlg::host::kUsageExit;
  }

  Outputs outs;
  outs.fs = fs;
  std::unique_ptr<rlg::canlog::Bus> port;
  try {
    if (live) {
      port = rlg::canlog::open_live_bus(iface);
    } else {
      port = std::make_unique<rlg::canlog::LogBus>(log_file);
    }
  } catch (const rlg::canlog::PortError& e) {
    message(stderr, "rlg-canlog: {}\n", e.what());
    return 1;
  } catch (const rlg::host::CandumpError& e) {
    message(stderr, "rlg-canlog: {}\n", e.what());
    return 1;
  }
  const std::string source = live ? fmt::format("interface {}", iface) : fmt::format("candump log {}", log_file);
  try {
    if (logging) {
      rlg::host::RecordsMeta meta;
      meta.source = "rlg-canlog";
      meta.input = source;
      meta.sample_rate_hz = fs;  // --sample-rate: t_end_s = end sample / sample rate
      meta.calibration = "as the gyro compensated (G = X without one)";
      meta.extra.emplace_back("status_note", "0x8000: a field saturated on the bus; 0x40000: the gyro's queue dropped "
                                             "records before this one");
      outs.csv = std::make_unique<rlg::host::RecordsWriter>(out, meta);
    }
    if (!candump_out.empty()) outs.candump = std::make_unique<rlg::host::OutputFile>(candump_out);
  } catch (const rlg::host::OutputError& e) {
    message(stderr, "rlg-canlog: {}\n", e.what());
    return 1;
  }
  rlg::canlog::Decoder decoder(
      [&](const rlg::fw::OutputRecord& r) {
        if (outs.csv) outs.csv->add(rlg::host::from_firmware(r, fs));
      },
      !live);
  bool version_warned = false;
  auto handle = [&](const Received& rx) {
    outs.frame(rx.frame, rx.time_us, rx.iface);
    decoder.on_frame(rx.frame, rx.time_us, rx.error_frame, rx.line);
    if (live && !version_warned && !rlg::canlog::version_refusal_text(decoder.summary()).empty()) {
      message(stderr, "rlg-canlog: warning: {}\n", rlg::canlog::version_refusal_text(decoder.summary()));
      version_warned = true;
    }
  };

  // No SA_RESTART: poll() on the socket and read() on a log that is a FIFO
  // return EINTR, and the loop sees the flag.
  rlg::host::install_interrupt_handlers(rlg::host::SyscallsAfterSignal::Interrupt);

  nlohmann::json commands_json = nlohmann::json::array();
  std::optional<rlg::canlog::QueryResult> query_result;
  int rc = 0;
  try {
    if (any_command) {
      rlg::canlog::CommandClient client(
          *port, std::chrono::milliseconds(static_cast<long>(ack_timeout * 1000.0 + 0.5)),
          static_cast<std::uint8_t>(realtime_us() / 1000U), handle,
          [&](const can::Frame& f) { outs.frame(f, realtime_us(), iface); });
      auto run = [&](const char* name, auto&& fn) {
        fn();
        commands_json.push_back({{"command", name}, {"result", "accepted"}});
        if (!quiet) message(stdout, "rlg-canlog: {} accepted\n", name);
      };
      try {
        if (reset) run("reset", [&] { client.reset(); });
        if (stop_cal) run("stop-calibration", [&] { client.stop_calibration(); });
        if (cal) {
          run("set-calibration", [&] { client.set_calibration(cal->a_q40, cal->b_q40); });
        }
        if (o_comp->count() > 0) run("compensation-off", [&] { client.compensation_off(); });
        if (o_start->count() > 0) run("start-calibration", [&] { client.start_calibration(sub_records, sub_windows); });
        if (query) {
          query_result = client.query_status();
          const auto& q = *query_result;
          commands_json.push_back({{"command", "query-status"}, {"result", "accepted"}});
          message(stdout, "rlg-canlog: a = {:.9e}, b = {:.9e} counts per sample unit in force (a_q40 = {}, b_q40 = {})\n",
                     static_cast<double>(q.a_q40) / 1099511627776.0, static_cast<double>(q.b_q40) / 1099511627776.0,
                     q.a_q40, q.b_q40);
          message(stdout, "rlg-canlog: node flags: {}; records dropped by the transmit queue {}, lost ADC blocks {}; "
                  "last refusal: {}\n",
                  rlg::canlog::node_flag_names(q.status.flags), q.status.records_dropped, q.status.adc_lost_blocks,
                     q.status.last_refusal == 0 ? std::string("none")
                                                : can::refusal_text(static_cast<can::Refusal>(q.status.last_refusal)));
        }
      } catch (const rlg::canlog::CommandError& e) {
        message(stderr, "rlg-canlog: {}\n", e.what());
        commands_json.push_back({{"command", "failed"}, {"result", e.what()}});
        rc = 3;
      }
    }
    if (logging && rc == 0) {
      using clock = std::chrono::steady_clock;
      const auto t0 = clock::now();
      auto last_progress = t0, last_flush = t0;
      Received rx;
      while (!rlg::host::interrupted()) {
        const auto now = clock::now();
        if (duration > 0 && now - t0 >= std::chrono::duration<double>(duration)) break;
        if (count > 0 && decoder.summary().records >= count) break;
        rlg::canlog::RxStatus st = rlg::canlog::RxStatus::Timeout;
        try {
          st = port->receive(rx, std::chrono::milliseconds(200));
        } catch (const rlg::host::CandumpError& e) {
          if (e.line() == 0) throw;  // not a line's fault: the log cannot be read
          // A malformed line: counted, listed, skipped; the log goes on.
          decoder.on_malformed_line(e.line(), e.reason());
          continue;
        }
        if (st == rlg::canlog::RxStatus::End) break;
        if (st == rlg::canlog::RxStatus::Frame) handle(rx);
        if (live && now - last_flush > std::chrono::milliseconds(500)) {
          outs.flush();
          last_flush = now;
        }
        if (live && !quiet && now - last_progress > std::chrono::seconds(1)) {
          last_progress = now;
          const auto& s = decoder.summary();
          message(stderr, "\rrlg-canlog: {} {:.0f} s: {} records, {} gaps, {} CRC errors, {} incomplete ", iface,
                     std::chrono::duration<double>(now - t0).count(), s.records, s.gaps,
                     s.crc_errors_records + s.crc_errors_other, s.incomplete);
        }
      }
      if (live && !quiet) message(stderr, "\n");
    }
  } catch (const rlg::host::CandumpError& e) {
    message(stderr, "rlg-canlog: cannot read the candump log: {}\n", e.what());
    return 1;
  } catch (const rlg::canlog::PortError& e) {
    // The interface failed under us: say so, and still report what came.
    message(stderr, "rlg-canlog: {}\n", e.what());
    rc = 1;
  } catch (const rlg::host::OutputError& e) {
    message(stderr, "rlg-canlog: {}\n", e.what());
    return 1;
  }
  decoder.finish();
  try {
    outs.commit();
  } catch (const rlg::host::OutputError& e) {
    message(stderr, "rlg-canlog: {}\n", e.what());
    return 1;
  }
  const auto& s = decoder.summary();
  const bool stopped = rlg::host::interrupted();
  if (stopped && rc == 0) rc = rlg::host::kInterruptedExit;
  if (const std::string v = rlg::canlog::version_refusal_text(s); !v.empty()) {
    message(stderr, "rlg-canlog: {}\n", v);
    if (rc == 0) rc = 2;
  }
  if (logging) {
    message(stdout, "rlg-canlog: {}: {} records{}{}\n", source, s.records,
                       outs.csv ? fmt::format(" written to {}", out) : std::string(),
                       stopped ? fmt::format(" (stopped by {}: every record complete by then)",
                                             rlg::host::interrupt_text())
                               : std::string());
    rlg::host::write_message(stdout, rlg::canlog::summary_text(s));
    if (live) {
      message(stdout, "  socket: {} frames dropped by the kernel (reader too slow), interface down {} times\n",
                 port->receive_drops(), port->down_events());
    }
  }
  if (!summary_out.empty()) {
    nlohmann::json j = rlg::canlog::summary_json(s, fs);
    j["source"] = source;
    j["records_file"] = logging ? nlohmann::json(out) : nlohmann::json(nullptr);
    j["candump_file"] = candump_out.empty() ? nlohmann::json(nullptr) : nlohmann::json(candump_out);
    j["socket_receive_drops"] = port->receive_drops();
    j["interface_down_events"] = port->down_events();
    j["commands"] = commands_json;
    j["interrupted"] = stopped ? nlohmann::json(rlg::host::interrupt_name()) : nlohmann::json(nullptr);
    if (query_result) {
      j["query"] = {{"a_q40", query_result->a_q40},
                    {"b_q40", query_result->b_q40},
                    {"flags", query_result->status.flags},
                    {"flags_text", rlg::canlog::node_flag_names(query_result->status.flags)},
                    {"records_dropped", query_result->status.records_dropped},
                    {"adc_lost_blocks", query_result->status.adc_lost_blocks},
                    {"last_refusal", query_result->status.last_refusal}};
    }
    try {
      rlg::host::OutputFile js(summary_out);
      js.write(j.dump(2) + "\n");
      js.commit();
    } catch (const rlg::host::OutputError& e) {
      message(stderr, "rlg-canlog: {}\n", e.what());
      return 1;
    }
  }
  return rc;
}
