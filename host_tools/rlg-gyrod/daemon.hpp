// rlg-gyrod's main loop, on the binding's seams so that the tests run it
// on fakes: ADC blocks -> firmware pipeline -> CAN node -> CAN link, with
// commands from the bus handled between blocks.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>

#include "rlg/hal/linux/adc_source.hpp"
#include "rlg/hal/linux/can_link.hpp"
#include "daemon_config.hpp"
#include "rlg/hal/linux/data_ready.hpp"
#include "log.hpp"
#include "rlg/hal/linux/realtime.hpp"
#include "rlg/hal/linux/spi_bus.hpp"

namespace rlg::gyrod {

/// Exit codes of rlg-gyrod (README, host_tools/rlg-gyrod/packaging/rlg-gyrod.service).
enum ExitCode : int {
  kExitOk = 0,          ///< stopped by SIGTERM/SIGINT, --exit-after, or at the end of the data (--exit-at-end)
  kExitFailure = 1,     ///< an unexpected error (a file that cannot be written, ...)
  kExitConfig = 2,      ///< invalid configuration or command line (restarting will not help)
  kExitDevice = 3,      ///< a device could not be opened, or the front end does not match the configuration
  kExitDeviceLost = 4,  ///< the ADC failed while running (SPI messages failing for 2 s)
  kExitRealtime = 5,    ///< a real-time setting was refused (a missing capability or limit); nothing of it applied
};

struct Devices {
  hal::lnx::SpiBus& spi;
  hal::lnx::DataReady& drdy;  ///< not yet opened
  hal::lnx::CanPort& can;     ///< not yet opened
  hal::lnx::Clock& clock;
  /// The real-time settings' system calls (tests script refusals).
  hal::lnx::RealtimeOs* realtime_os = nullptr;  ///< null: linux_realtime_os()
  /// Called between blocks with every read that had pairs (tests: the
  /// blocks as the firmware got them). Runs on the sample thread.
  std::function<void(const hal::AdcRead&)> on_block;
};

struct RunSummary {
  hal::lnx::AdcCounters adc{};
  hal::lnx::DataReadyCounters drdy{};
  hal::lnx::CanLinkCounters can{};
  std::uint64_t records = 0;
  std::uint64_t can_dropped_records = 0;  ///< whole records the node's queue had no room for
  std::uint64_t can_dropped_frames = 0;   ///< other frames: answers without room, frames the kernel refused for good
  std::uint64_t can_queued_at_exit = 0;   ///< frames
  std::uint64_t commands_accepted = 0, commands_refused = 0;
  bool flushed = true;
};

/// Run until `stop` is set, --exit-after passes, or (exit_at_end) the data
/// ends. `pipeline` is pipeline_config(cfg). Returns an ExitCode.
int run_daemon(const GyrodConfig& cfg, const fw::PipelineConfig& pipeline, Devices& dev, Logger& log,
               const std::atomic<bool>& stop, RunSummary* summary = nullptr);

}  // namespace rlg::gyrod
