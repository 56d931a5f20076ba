// An in-process front end of hal/adc-wire-protocol.md at the real pace, for
// the full-rate load test (rlg-gyrod-load): the device model of the VM test
// (tests/vm/adc_emulator, rlg::vm::AdcDevice) in clocked mode with a finite
// FIFO, closed block by block from CLOCK_MONOTONIC by a ticker thread at
// watermark / fs (256 us at 2 MSPS, 512 pairs), behind the two seams the
// daemon reads a board through:
//   - SpiBus (EmulatedFrontEnd itself): register transactions and the
//     two-transfer block read, as spidev carries them;
//   - GpioEdgeBackend (EmulatedDrdy): DRDY's rising edges through an
//     eventfd the daemon's wait polls, as the libgpiod backends poll the
//     line request's file descriptor; level() is the FIFO's DRDY level.
// A block that closes into a full FIFO is lost whole, the frame counter and
// the sample index go on and the next delivered block carries OVERRUN: the
// overruns are the host's real lateness, not injected.
//
// What it measures, per block, at the moment the READ_BLOCK opcode arrives:
//   - the block's age: now - its nominal close time (t_run + (k + 1) period,
//     the instant a real front end would have closed block k);
//   - for the blocks that raised DRDY (the FIFO was empty), the wake-up
//     latency: the instant DRDY rose (the eventfd written) to the start of
//     the block read.
// And per tick the ticker's own lateness (its wake-up after the nominal
// instant) and the FIFO's fill. Samples come from a loop buffer indexed by
// the stream's sample index, so a reference run can replay exactly the
// samples the daemon got.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "adc_device.hpp"
#include "rlg/hal/linux/data_ready.hpp"
#include "rlg/hal/linux/spi_bus.hpp"

namespace rlg::loadtest {

/// Counts in 1-us bins up to 2 s (the rest in one overflow bin), and the max.
class LatencyHistogram {
 public:
  static constexpr std::size_t kBins = 2'000'000;
  LatencyHistogram() : bins_(kBins + 1, 0) {}
  void add(std::int64_t ns);
  std::uint64_t count() const { return count_; }
  std::int64_t max_ns() const { return max_ns_; }
  /// The smallest bin edge (us) at or below which a fraction q of the counts lie.
  double percentile_us(double q) const;
  /// Non-empty bins as (us, count) pairs.
  std::vector<std::pair<std::uint32_t, std::uint64_t>> nonzero() const;

 private:
  std::vector<std::uint32_t> bins_;
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

struct EmulatorConfig {
  std::uint32_t sample_rate_hz = 2'000'000;
  std::uint32_t fifo_blocks = 8;   ///< FIFO depth in blocks of the WATERMARK the host writes
  std::uint64_t max_blocks = 0;    ///< blocks to close in all (then the stream ends)
  int ticker_priority = 90;        ///< SCHED_FIFO priority of the ticker (a hardware clock); 0: as started
};

/// Per frame counter, after the run.
enum class BlockFate : std::uint8_t { NotClosed = 0, Lost = 1, Delivered = 2 };

class EmulatedFrontEnd final : public hal::lnx::SpiBus {
 public:
  /// `loop`: interleaved pairs; stream sample i is loop pair i mod (loop.size() / 2).
  EmulatedFrontEnd(EmulatorConfig cfg, std::span<const std::int16_t> loop);
  ~EmulatedFrontEnd() override;

  /// Start the ticker thread (it waits for RUN, then closes blocks on time).
  /// Returns "" or why the ticker could not get its priority (it then runs as started).
  std::string start();
  /// Stop and join the ticker (idempotent).
  void stop();

  // ---- SpiBus ----
  int transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) override;
  int command_then_read(std::span<const std::uint8_t> command, std::span<std::uint8_t> rx) override;
  std::size_t max_message_bytes() const override { return 4096; }

  // ---- after the run (or from the daemon's thread) ----
  vm::AdcDeviceStats device_stats() const { return device_.stats(); }
  const LatencyHistogram& age() const { return age_; }         ///< every delivered block
  const LatencyHistogram& wakeup() const { return wakeup_; }   ///< blocks that raised DRDY
  const LatencyHistogram& ticker_lateness() const { return tick_late_; }
  std::uint64_t fifo_high_water() const { return high_water_.load(); }
  std::uint64_t eventfd_write_failures() const { return efd_failures_.load(); }
  /// Fate of every frame counter the ticker got to (index = frame counter).
  std::vector<BlockFate> fates() const;
  bool finished() const { return device_.stats().finished; }
  bool ticker_realtime() const { return ticker_rt_.load(); }
  std::uint32_t watermark() const { return device_.read_register(0x02); }
  int drdy_fd() const { return efd_; }
  bool drdy_level() const { return device_.drdy(); }

 private:
  void run_ticker();
  void on_drdy(bool level);

  EmulatorConfig cfg_;
  std::span<const std::int16_t> loop_;
  std::uint64_t loop_pairs_;
  std::uint64_t source_pos_ = 0;  ///< the device's source: next stream pair (ticker thread, under the device lock)
  vm::AdcDevice device_;
  int efd_ = -1;
  std::thread ticker_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> ticker_rt_{false};
  std::atomic<std::int64_t> t_run_ns_{0};  ///< CLOCK_MONOTONIC at RUN: block k closes at t_run + (k + 1) period
  std::int64_t period_ns_ = 0;
  std::uint64_t closing_fc_ = 0;           ///< the frame the ticker is closing (read by on_drdy, same thread)
  std::vector<std::atomic<std::int64_t>> riser_;  ///< frame counter mod size: when that block raised DRDY (0: it did not)
  std::vector<std::atomic<std::uint8_t>> fate_;   ///< per frame counter: BlockFate
  std::atomic<std::uint64_t> ticks_{0};
  std::atomic<std::uint64_t> high_water_{0};
  std::atomic<std::uint64_t> efd_failures_{0};
  LatencyHistogram age_, wakeup_, tick_late_;
  std::vector<std::uint8_t> mosi_;  ///< the daemon thread's block-read buffer
};

/// DRDY of an EmulatedFrontEnd as the libgpiod backends present a line:
/// wait() polls a file descriptor, read() takes the queued rising edges
/// (with line sequence numbers), level() reads the line.
class EmulatedDrdy final : public hal::lnx::GpioEdgeBackend {
 public:
  explicit EmulatedDrdy(EmulatedFrontEnd& fe) : fe_(fe) {}
  int open(const std::string& chip, unsigned line, const std::string& consumer, std::string& error) override;
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  int wait(std::chrono::nanoseconds timeout) override;
  int read(std::span<hal::lnx::EdgeEvent> out) override;
  int level() override { return fe_.drdy_level() ? 1 : 0; }
  std::string api() const override { return "in-process front-end emulator (eventfd edges)"; }

 private:
  EmulatedFrontEnd& fe_;
  bool open_ = false;
  std::uint64_t pending_ = 0, seqno_ = 0;
};

std::int64_t monotonic_ns();

}  // namespace rlg::loadtest
