#include "daemon_config.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <fmt/format.h>

#include "rlg/hal/linux/adc_source.hpp"
#include "calibration.hpp"
#include "pipeline_setup.hpp"
#include "rlg/sim/json_fields.hpp"

namespace rlg::gyrod {

namespace {

using nlohmann::json;

/// Errors name the field and, when the value came from the command line, the option.
struct ConfigFail {
  const Origins* origins;
  [[noreturn]] void operator()(const std::string& where, const std::string& what) const {
    const auto o = origins->find(where);
    throw ConfigError(o == origins->end() ? fmt::format("{}: {}", where, what)
                                          : fmt::format("{} (from {}): {}", where, o->second, what));
  }
};

/// One configuration object read field by field (json_fields.hpp).
class Reader : public json_fields::FieldReader<ConfigFail> {
 public:
  Reader(const json& obj, std::string path, const Origins& origins) : FieldReader(obj, std::move(path), ConfigFail{&origins}) {}

  /// The daemon's messages put the unit with the value ("5000 records/s is out of range [0.001, 1000]").
  void number(std::string_view key, double& out, double lo, double hi, std::string_view unit) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_number()) fail(field(key), fmt::format("expected a number in [{}, {}] {}, got {}", lo, hi, unit, json_fields::type_name(*v)));
    const double d = v->get<double>();
    if (!(d >= lo && d <= hi)) fail(field(key), fmt::format("{} {} is out of range [{}, {}]", d, unit, lo, hi));
    out = d;
  }
};

std::string resolve(const std::string& p, const std::string& base_dir) {
  if (p.empty() || base_dir.empty() || std::filesystem::path(p).is_absolute()) return p;
  return (std::filesystem::path(base_dir) / p).lexically_normal().string();
}

}  // namespace

GyrodConfig parse_config(const json& doc, const std::string& base_dir, const Origins& origins) {
  GyrodConfig c;
  Reader top(doc, "", origins);
  if (const json* o = top.object("adc")) {
    Reader r(*o, "adc", origins);
    r.string("spi_device", c.spi_device, false);
    r.integer("spi_speed_hz", c.spi_speed_hz, 1'000, 200'000'000, "Hz");
    r.integer("spi_mode", c.spi_mode, 0, 3);
    r.integer("sample_rate_hz", c.sample_rate_hz, 100'000, 20'000'000, "Hz");
    r.integer("bits", c.bits, 8, 16);
    r.integer("watermark", c.watermark, 16, 65535, "pairs");
    r.integer("max_message_bytes", c.max_message_bytes, 64, 1 << 22, "bytes");
    r.finish();
  }
  if (const json* o = top.object("data_ready")) {
    Reader r(*o, "data_ready", origins);
    r.string("chip", c.gpio_chip, false);
    r.integer("line", c.gpio_line, 0, 65535);
    r.finish();
  }
  if (const json* o = top.object("can")) {
    Reader r(*o, "can", origins);
    r.string("interface", c.can_interface, false);
    bool fd = c.can_fd;
    r.choice("frames", fd, {{"classic", false}, {"fd", true}});
    c.can_fd = fd;
    r.integer("bitrate", c.can_bitrate, 10'000, 1'000'000, "bit/s");
    r.integer("data_bitrate", c.can_data_bitrate, 10'000, 16'000'000, "bit/s");
    r.finish();
  }
  if (const json* o = top.object("pipeline")) {
    Reader r(*o, "pipeline", origins);
    r.number("dither_frequency_hz", c.dither_frequency_hz, 50, 2000, "Hz");
    r.number("output_rate_hz", c.output_rate_hz, 0.001, 1000, "records/s");
    r.choice("sync", c.sync, {{"turnaround", fw::SyncMethod::Turnaround}, {"midway", fw::SyncMethod::MidwayPhase}});
    r.integer("boxcar", c.boxcar, 1, 16, "turnarounds");
    r.integer("window", c.window, 0, 1024, "samples");
    r.integer("hysteresis_counts", c.hysteresis_counts, 4, 64, "counts");
    r.boolean("interpolation", c.interpolation);
    r.string("calibration", c.calibration, true);
    if (const json* e = r.object("estimate")) {
      Reader er(*e, "pipeline.estimate", origins);
      er.integer("records", c.estimate_records, 0, 1'000'000, "records");
      er.integer("slices", c.estimate_slices, 1, 16);
      er.finish();
      if (c.estimate_records > 0 && c.estimate_records / c.estimate_slices < 2) {
        er.fail("pipeline.estimate.records", fmt::format("{} records in {} slices leaves fewer than 2 records per slice",
                                                         c.estimate_records, c.estimate_slices));
      }
    }
    r.finish();
  }
  if (const json* o = top.object("output")) {
    Reader r(*o, "output", origins);
    r.string("records", c.records, true);
    r.number("stats_interval_s", c.stats_interval_s, 0, 86400, "s");
    r.finish();
  }
  if (const json* o = top.object("run")) {
    Reader r(*o, "run", origins);
    r.number("flush_timeout_s", c.flush_timeout_s, 0, 60, "s");
    r.number("exit_after_s", c.exit_after_s, 0, 1e9, "s");
    r.boolean("exit_at_end", c.exit_at_end);
    r.number("end_idle_s", c.end_idle_s, 0.01, 3600, "s");
    r.finish();
  }
  if (const json* o = top.object("realtime")) {
    Reader r(*o, "realtime", origins);
    r.choice("policy", c.sched_policy, {{"other", hal::lnx::SchedPolicy::Other}, {"fifo", hal::lnx::SchedPolicy::Fifo}});
    r.integer("priority", c.sched_priority, 0, 99);
    r.boolean("lock_memory", c.lock_memory);
    r.integer("cpu", c.cpu, -1, 1023);
    r.finish();
    if (c.sched_policy == hal::lnx::SchedPolicy::Fifo && c.sched_priority == 0) {
      r.fail("realtime.priority", "SCHED_FIFO needs a priority in [1, 99] (realtime.policy is \"fifo\")");
    }
    if (c.sched_policy == hal::lnx::SchedPolicy::Other && c.sched_priority != 0) {
      r.fail("realtime.priority", fmt::format("{} is a SCHED_FIFO priority, but realtime.policy is \"other\" (set it to \"fifo\", or "
                                              "the priority to 0)",
                                              c.sched_priority));
    }
  }
  top.finish();
  if (c.sample_rate_hz % 1000 != 0) {
    top.fail("adc.sample_rate_hz", fmt::format("{} Hz is not a whole number of kHz (the front end's RATE_KHZ register)", c.sample_rate_hz));
  }
  if (c.watermark > hal::lnx::max_watermark(c.max_message_bytes)) {
    top.fail("adc.watermark", fmt::format("{} pairs make {}-byte SPI messages (opcode, 16-byte header, 4 bytes a pair, CRC), "
                                          "more than adc.max_message_bytes = {} (spidev's bufsiz) allows: at most {} pairs",
                                          c.watermark, 1 + hal::wire::frame_bytes(c.watermark), c.max_message_bytes,
                                          hal::lnx::max_watermark(c.max_message_bytes)));
  }
  c.calibration = resolve(c.calibration, base_dir);
  c.records = resolve(c.records, base_dir);
  return c;
}

json read_config_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(fmt::format("{}: cannot open the configuration file", path));
  try {
    return json::parse(in);
  } catch (const json::parse_error& e) {
    throw ConfigError(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
}

void set_path(json& doc, const std::string& path, json value) {
  json* at = &doc;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!at->is_object()) *at = json::object();
    if (dot == std::string::npos) {
      (*at)[key] = std::move(value);
      return;
    }
    at = &(*at)[key];
    start = dot + 1;
  }
}

json to_json(const GyrodConfig& c) {
  return {
      {"adc",
       {{"spi_device", c.spi_device},
        {"spi_speed_hz", c.spi_speed_hz},
        {"spi_mode", c.spi_mode},
        {"sample_rate_hz", c.sample_rate_hz},
        {"bits", c.bits},
        {"watermark", c.watermark},
        {"max_message_bytes", c.max_message_bytes}}},
      {"data_ready", {{"chip", c.gpio_chip}, {"line", c.gpio_line}}},
      {"can",
       {{"interface", c.can_interface},
        {"frames", c.can_fd ? "fd" : "classic"},
        {"bitrate", c.can_bitrate},
        {"data_bitrate", c.can_data_bitrate}}},
      {"pipeline",
       {{"dither_frequency_hz", c.dither_frequency_hz},
        {"output_rate_hz", c.output_rate_hz},
        {"sync", c.sync == fw::SyncMethod::Turnaround ? "turnaround" : "midway"},
        {"boxcar", c.boxcar},
        {"window", c.window},
        {"hysteresis_counts", c.hysteresis_counts},
        {"interpolation", c.interpolation},
        {"calibration", c.calibration},
        {"estimate", {{"records", c.estimate_records}, {"slices", c.estimate_slices}}}}},
      {"output", {{"records", c.records}, {"stats_interval_s", c.stats_interval_s}}},
      {"run",
       {{"flush_timeout_s", c.flush_timeout_s},
        {"exit_after_s", c.exit_after_s},
        {"exit_at_end", c.exit_at_end},
        {"end_idle_s", c.end_idle_s}}},
      {"realtime",
       {{"policy", c.sched_policy == hal::lnx::SchedPolicy::Fifo ? "fifo" : "other"},
        {"priority", c.sched_priority},
        {"lock_memory", c.lock_memory},
        {"cpu", c.cpu}}},
  };
}

hal::lnx::RealtimeConfig realtime_config(const GyrodConfig& c) {
  hal::lnx::RealtimeConfig r;
  r.policy = c.sched_policy;
  r.priority = static_cast<int>(c.sched_priority);
  r.lock_memory = c.lock_memory;
  r.cpu = c.cpu;
  return r;
}

fw::PipelineConfig pipeline_config(const GyrodConfig& c) {
  host::FirmwareSettings s = host::settings_for(c.sample_rate_hz, c.bits, c.dither_frequency_hz);
  s.output_rate_hz = c.output_rate_hz;
  s.window_half_width = static_cast<int>(c.window);
  s.hysteresis_counts = static_cast<int>(c.hysteresis_counts);
  s.interpolation = c.interpolation;
  s.boxcar = static_cast<int>(c.boxcar);
  s.sync = c.sync;
  s.estimate_records = c.estimate_records;
  s.estimate_slices = c.estimate_slices;
  if (!c.calibration.empty()) {
    try {
      // Its a_q40, b_q40 range-checked (never wrapped), and made at this sample rate.
      s.compensation = host::read_calibration_file(c.calibration, c.sample_rate_hz);
    } catch (const host::CalibrationError& e) {
      throw ConfigError(fmt::format("pipeline.calibration: {}", e.what()));
    }
  }
  try {
    return host::pipeline_config(s);
  } catch (const host::SettingsError& e) {
    throw ConfigError(fmt::format("pipeline: the firmware refuses this configuration: {}", e.what()));
  }
}

FrameBits frame_bits(const fw::can::Frame& f) {
  const bool eff = (f.flags & fw::can::kFlagEff) != 0;
  const std::uint32_t n = f.len;
  const std::uint32_t tail = 13;  // CRC delimiter, ACK slot and delimiter, EOF 7, intermission 3
  if ((f.flags & fw::can::kFlagFd) == 0) {
    // SOF, id (11 or 29 with SRR, IDE), RTR, IDE/r1, r0, DLC, data, CRC 15: stuffed.
    const std::uint32_t stuffed = (eff ? 54U : 34U) + 8U * n;
    return {stuffed + (stuffed - 1) / 4 + tail, 0};
  }
  // FD: SOF, id, RRS, IDE, FDF, res, BRS at the nominal rate; ESI, DLC,
  // data (dynamic stuffing), stuff count 4, CRC 17/21 with its fixed stuff
  // bits at the data rate when BRS is set.
  const std::uint32_t arbitration = eff ? 37U : 17U;
  const std::uint32_t nominal = arbitration + (arbitration - 1) / 4 + tail;
  const std::uint32_t dynamic = 5U + 8U * n;
  const std::uint32_t crc = n > 16 ? 21U : 17U;
  const std::uint32_t data = dynamic + dynamic / 4 + 4U + crc + (4U + crc + 3U) / 4;
  if ((f.flags & fw::can::kFlagBrs) != 0) return {nominal, data};
  return {nominal + data, 0};
}

double can_bus_load(const GyrodConfig& c) {
  fw::OutputRecord r{};
  fw::can::Frame frames[fw::can::kMaxFramesPerRecord + 1];
  std::uint32_t n = fw::can::pack_record(r, c.can_fd ? fw::can::FrameFormat::Fd : fw::can::FrameFormat::Classic, frames);
  frames[n++] = fw::can::pack_node_status(fw::can::NodeStatus{}, 0);
  double seconds = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const FrameBits b = frame_bits(frames[i]);
    seconds += static_cast<double>(b.nominal) / c.can_bitrate + static_cast<double>(b.data) / c.can_data_bitrate;
  }
  return seconds * c.output_rate_hz;
}

}  // namespace rlg::gyrod
