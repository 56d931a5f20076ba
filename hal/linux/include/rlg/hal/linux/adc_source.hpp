// The Linux board's ADC source: the front end of hal/adc-wire-protocol.md
// over SPI (spidev, or a fake in the tests) with its data-ready line.
//
// read() waits for DRDY, reads one block frame with a two-transfer message,
// checks it (magic, version, CRC, codes within BITS), follows the frame
// counter and the sample index, and hands the pairs on with their true
// first-sample index, so a lost block reaches the firmware as a jump it
// flags (kSampleGap) and is never skipped silently. Blocks longer than
// fw::kMaxBlockSamples, or than the caller's buffer, come out in pieces.
#pragma once

#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "rlg/hal/linux/data_ready.hpp"
#include "rlg/hal/adc_source.hpp"
#include "rlg/hal/adc_wire.hpp"
#include "rlg/hal/block_tracker.hpp"
#include "rlg/hal/linux/spi_bus.hpp"

namespace rlg::hal::lnx {

struct AdcConfig {
  std::uint32_t sample_rate_hz = 2'000'000;  ///< must equal RATE_KHZ x 1000
  int bits = 14;                             ///< must equal BITS
  std::uint32_t watermark = 512;             ///< pairs per block, written to WATERMARK
  /// Largest SPI message (opcode + frame) the bus takes: spidev's bufsiz
  /// (4096 unless the module parameter says otherwise).
  std::size_t max_message_bytes = 4096;
  /// Longest wait for DRDY in one read(); 0 = 10 block periods.
  std::chrono::nanoseconds wait_timeout{0};
};

/// Largest watermark whose frame and opcode fit `max_message_bytes`.
std::uint32_t max_watermark(std::size_t max_message_bytes);

/// The time the front end's FIFO must bridge for each scheduling of the
/// sample thread: the worst block age at its read (its close to the start
/// of its read) that rlg-gyrod-load measured under stress-ng in 10-minute
/// runs, times the margin of 2 hal/adc-wire-protocol.md states ("FIFO
/// depth"), rounded up: 966 ms -> 2 s with default scheduling, 107 ms ->
/// 250 ms with SCHED_FIFO + mlockall (on the shared 2-vCPU development
/// machine, where the hypervisor's steal time sets the real-time figure).
inline constexpr std::chrono::microseconds kFifoBridgeOther{2'000'000};  ///< SCHED_OTHER
inline constexpr std::chrono::microseconds kFifoBridgeFifo{250'000};     ///< SCHED_FIFO + mlockall

/// The smallest FIFO, in blocks of `watermark` pairs at `sample_rate_hz`,
/// that bridges `bridge` (wire::min_fifo_blocks, shared with the STM32H7 port).
std::uint32_t min_fifo_blocks(std::chrono::microseconds bridge, std::uint32_t sample_rate_hz, std::uint32_t watermark);

/// The block bookkeeping (wire::BlockCounts, shared with the STM32H7 port:
/// blocks, lost_blocks, crc_errors, range_errors, spurious_reads,
/// not_running, overrun_flags, clip_flags, sample_gaps, index_mismatches)
/// and what only this binding sees.
struct AdcCounters : wire::BlockCounts {
  std::uint64_t pairs = 0;             ///< sample pairs handed on
  std::uint64_t pieces = 0;            ///< read() results with pairs (a block split in k pieces counts k)
  std::uint64_t spi_errors = 0;        ///< failed SPI messages
  std::uint64_t drdy_timeouts = 0;     ///< waits of wait_timeout without a block
};

/// What the last read() did (for the daemon's logs and its end-of-data rule).
enum class AdcEvent : std::uint8_t {
  Data,          ///< pairs handed on
  Timeout,       ///< no DRDY within the wait timeout
  Interrupted,   ///< a signal ended the wait
  LineLost,      ///< DRDY line lost; being re-opened
  SpiError,      ///< the block read failed
  BadFrame,      ///< a frame was discarded (counted)
  Empty,         ///< an N = 0 frame (spurious read, or NOT_RUNNING)
};

class SpidevAdcSource {
 public:
  SpidevAdcSource(SpiBus& bus, DataReady& drdy, AdcConfig cfg);

  /// The start-up sequence: read ID, BITS, RATE_KHZ and refuse a mismatch;
  /// write WATERMARK (and read it back), read FIFO_DEPTH (fifo_depth()),
  /// CTRL = FIFO_RESET, CTRL = RUN.
  /// Return: true, or false with the reason in `error`.
  bool start(std::string& error);
  /// CTRL = 0 (sampling off). Return: 0 or the SPI errno.
  int stop();

  /// The AdcSource concept. Returns 0 pairs (end false) when nothing came
  /// within the wait timeout or a frame was discarded: call again.
  AdcRead read(std::span<std::int16_t> interleaved);
  double sample_rate_hz() const { return cfg_.sample_rate_hz; }
  int bits() const { return cfg_.bits; }
  std::int64_t total_pairs() const { return -1; }

  AdcCounters counters() const {
    AdcCounters c = counters_;
    static_cast<wire::BlockCounts&>(c) = tracker_.counts;
    return c;
  }
  AdcEvent last_event() const { return last_event_; }
  /// The last discarded frame's or SPI failure's reason.
  const std::string& last_error() const { return last_error_; }
  /// Read a register. Return: 0 or the SPI errno.
  int read_register(std::uint8_t addr, std::uint16_t& value);
  int write_register(std::uint8_t addr, std::uint16_t value);
  std::chrono::nanoseconds wait_timeout() const { return timeout_; }
  /// The FIFO_DEPTH register as start() read it: blocks the front end's
  /// FIFO holds at the configured watermark; 0 when it does not say.
  std::uint16_t fifo_depth() const { return fifo_depth_; }

 private:
  /// Read and check one frame; on success the block is in block_.
  void fetch();
  AdcRead next_piece(std::span<std::int16_t> interleaved);

  SpiBus& bus_;
  DataReady& drdy_;
  AdcConfig cfg_;
  std::chrono::nanoseconds timeout_;
  std::vector<std::uint8_t> rx_;
  std::vector<std::int16_t> block_;  ///< the current block's pairs
  std::uint32_t block_pairs_ = 0;
  std::uint32_t block_done_ = 0;     ///< pairs of block_ already handed on
  std::uint64_t block_first_ = 0;    ///< its first sample index (unwrapped)
  wire::BlockTracker tracker_;       ///< lost blocks, the 64-bit index, the frame counts
  AdcCounters counters_;             ///< this binding's own counts (the tracker's are merged in counters())
  AdcEvent last_event_ = AdcEvent::Timeout;
  std::string last_error_;
  std::uint16_t fifo_depth_ = 0;
};
static_assert(AdcSource<SpidevAdcSource>);

}  // namespace rlg::hal::lnx
