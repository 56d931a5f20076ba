// rlg-gyrod's configuration: a JSON file (host_tools/rlg-gyrod/packaging/rlg-gyrod.json is the
// default one), command-line options over it, checked field by field with
// errors that name the field (and the option it came from), then turned
// into the firmware's PipelineConfig and the binding's settings.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/pipeline_config.hpp"
#include "rlg/hal/linux/realtime.hpp"

namespace rlg::gyrod {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct GyrodConfig {
  // adc: the front end on spidev
  std::string spi_device = "/dev/spidev0.0";
  std::uint32_t spi_speed_hz = 80'000'000;
  std::uint32_t spi_mode = 0;
  std::uint32_t sample_rate_hz = 2'000'000;
  int bits = 14;
  std::uint32_t watermark = 512;
  std::uint32_t max_message_bytes = 4096;  ///< spidev.bufsiz
  // data_ready: the DRDY line
  std::string gpio_chip = "gpiochip0";
  std::uint32_t gpio_line = 0;
  // can
  std::string can_interface = "can0";
  bool can_fd = false;
  std::uint32_t can_bitrate = 1'000'000;     ///< assumed nominal bitrate, for the bus-load check
  std::uint32_t can_data_bitrate = 2'000'000;///< assumed CAN FD data bitrate (frames with BRS)
  // pipeline
  double dither_frequency_hz = 359.0;
  double output_rate_hz = 100.0;
  fw::SyncMethod sync = fw::SyncMethod::Turnaround;
  std::uint32_t boxcar = 1;
  std::uint32_t window = 0;
  std::uint32_t hysteresis_counts = 8;
  bool interpolation = true;
  std::string calibration;                   ///< rlg-calib's file, resolved against the config file's folder
  std::uint32_t estimate_records = 0;        ///< on-device estimation window (records), 0 off
  std::uint32_t estimate_slices = 8;
  // outputs and run control
  std::string records;                       ///< records CSV (as rlg-run writes), empty: none
  double stats_interval_s = 60;
  double flush_timeout_s = 0.5;
  double exit_after_s = 0;                   ///< stop after this long (0: run until SIGTERM)
  bool exit_at_end = false;                  ///< stop at the end of the data
  double end_idle_s = 1.0;                   ///< "end of data": no block for this long after data flowed, or NOT_RUNNING
  // realtime: the sample thread (hal/linux/realtime.hpp), applied before sampling starts
  hal::lnx::SchedPolicy sched_policy = hal::lnx::SchedPolicy::Other;  ///< "other": the scheduling it was started with
  std::uint32_t sched_priority = 0;          ///< SCHED_FIFO priority 1..99 (0 with "other")
  bool lock_memory = false;                  ///< prefault, then mlockall(MCL_CURRENT | MCL_FUTURE)
  int cpu = -1;                              ///< pin the sample thread to this CPU; -1: not pinned
};

/// The real-time request of a configuration.
hal::lnx::RealtimeConfig realtime_config(const GyrodConfig& c);

/// Where values came from, for error messages: JSON path -> option name.
using Origins = std::map<std::string, std::string>;

/// Parse a configuration document (unknown fields refused). Relative paths
/// are resolved against `base_dir`. Throws ConfigError "field: reason".
GyrodConfig parse_config(const nlohmann::json& doc, const std::string& base_dir = {}, const Origins& origins = {});

/// Read and parse a configuration file; errors start with the file name.
nlohmann::json read_config_file(const std::string& path);

/// Set `path` ("can.interface") in `doc` to `value`, creating objects.
void set_path(nlohmann::json& doc, const std::string& path, nlohmann::json value);

/// The configuration as a document parse_config() reads back.
nlohmann::json to_json(const GyrodConfig& c);

/// The firmware configuration (with the calibration file's a and b when
/// one is given), checked by fw::validate(). Throws ConfigError.
fw::PipelineConfig pipeline_config(const GyrodConfig& c);

/// Bus load of the record traffic: every record's frames and its
/// NODE_STATUS frame at the output rate, worst-case bit stuffing, at the
/// assumed bitrates. A fraction (0.5 = 50 %).
double can_bus_load(const GyrodConfig& c);
/// Bits on the wire of one frame, worst-case stuffing: {nominal-rate bits,
/// data-rate bits} (the second is 0 for classic frames and FD without BRS).
struct FrameBits {
  std::uint32_t nominal = 0, data = 0;
};
FrameBits frame_bits(const fw::can::Frame& f);

}  // namespace rlg::gyrod
