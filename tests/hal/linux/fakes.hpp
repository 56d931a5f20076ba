// Fakes for the Linux binding's seams: a clock that only moves when told
// (or slept on), the ADC front end of hal/adc-wire-protocol.md behind the
// SpiBus interface with its DRDY line, and a scriptable CAN port.
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "rlg/hal/adc_wire.hpp"
#include "rlg/hal/linux/can_link.hpp"
#include "rlg/hal/linux/clock.hpp"
#include "rlg/hal/linux/data_ready.hpp"
#include "rlg/hal/linux/realtime.hpp"
#include "rlg/hal/linux/spi_bus.hpp"

namespace rlg::test {

using namespace rlg::hal::lnx;

class FakeClock final : public Clock {
 public:
  time_point now() override { return t_; }
  void sleep_for(std::chrono::nanoseconds d) override {
    if (d > std::chrono::nanoseconds::zero()) t_ += d;
    slept_ += d;
  }
  void advance(std::chrono::nanoseconds d) { t_ += d; }
  std::chrono::nanoseconds slept() const { return slept_; }

 private:
  time_point t_{std::chrono::seconds(1000)};
  std::chrono::nanoseconds slept_{0};
};

/// The front end: registers, a FIFO of closed blocks, frame counter and
/// sample index, overruns, fault injection. Samples come from `generate`
/// (fills 2 N codes for the block starting at a sample index).
class FakeFrontEnd final : public SpiBus {
 public:
  using Generator = std::function<void(std::uint64_t first, std::span<std::int16_t> interleaved)>;
  struct Transaction {
    std::uint8_t op, addr;
    std::uint16_t value;
  };

  explicit FakeFrontEnd(Generator g) : generate_(std::move(g)) {}

  // ---- what the front end is ----
  std::uint16_t id = 0x524C, bits = 14, rate_khz = 2000;
  std::uint16_t watermark_max = 1016;   ///< larger WATERMARK writes are clamped (the register's range)
  std::size_t fifo_blocks = 4;          ///< FIFO depth in blocks: producing into a full FIFO overruns
  std::uint64_t total_pairs = ~0ULL;    ///< the stream ends after this many (then no more blocks)
  std::size_t max_message = 0;          ///< reported max_message_bytes()
  /// What FIFO_DEPTH reads (unset: fifo_blocks; 0: a front end without the register).
  std::optional<std::uint16_t> fifo_depth_register;

  // ---- fault injection (applied to the next block closed / delivered) ----
  std::uint32_t drop_next_blocks = 0;   ///< lose this many blocks as an overrun would
  bool corrupt_next = false;            ///< flip a data bit of the next delivered frame (CRC now wrong)
  bool skip_counter_next = false;       ///< next block's frame counter jumps by 2 but nothing is lost (a front-end bug)
  bool bad_index_next = false;          ///< next block's sample index is off by 1
  int fail_next_spi = 0;                ///< the next SPI message fails with this errno

  // ---- state ----
  std::uint16_t watermark = 512, ctrl = 0;
  std::uint32_t frame_counter = 0;      ///< next block's
  std::uint64_t sample_index = 0;       ///< next block's first pair
  bool overrun_pending = false;
  std::uint64_t rising_edges = 0;       ///< DRDY 0 -> 1 transitions
  std::vector<Transaction> log;         ///< register transactions, in order
  std::uint64_t block_reads = 0;

  bool running() const { return (ctrl & hal::wire::kCtrlRun) != 0; }
  bool drdy() const { return !fifo_.empty(); }
  bool exhausted() const { return sample_index >= total_pairs; }
  std::size_t queued() const { return fifo_.size(); }

  /// Close one block (the ADC sampled `watermark` more pairs). Returns false
  /// when not running or the stream has ended.
  bool produce() {
    if (!running() || exhausted()) return false;
    Block b;
    b.header.frame_counter = frame_counter;
    b.header.sample_index = static_cast<std::uint32_t>(sample_index);
    b.header.pairs = watermark;
    b.pairs.resize(2U * watermark);
    generate_(sample_index, b.pairs);
    ++frame_counter;
    sample_index += watermark;
    if (drop_next_blocks > 0 || fifo_.size() >= fifo_blocks) {
      if (drop_next_blocks > 0) --drop_next_blocks;
      overrun_pending = true;  // whole blocks are lost, the counters go on
      return true;
    }
    if (overrun_pending) b.header.flags |= hal::wire::kFlagOverrun;
    overrun_pending = false;
    if (skip_counter_next) {
      b.header.frame_counter += 2;
      frame_counter += 2;
      skip_counter_next = false;
    }
    if (bad_index_next) {
      b.header.sample_index += 1;
      bad_index_next = false;
    }
    if (fifo_.empty()) ++rising_edges;
    fifo_.push_back(std::move(b));
    return true;
  }

  // ---- SpiBus ----
  int transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) override {
    if (fail_next_spi != 0) return std::exchange(fail_next_spi, 0);
    if (tx.size() != 4 || rx.size() != 4) return EINVAL;
    std::fill(rx.begin(), rx.end(), std::uint8_t{0});
    const std::uint8_t op = tx[0], addr = tx[1];
    const auto value = static_cast<std::uint16_t>((tx[2] << 8) | tx[3]);
    if (op == hal::wire::kOpWrite) {
      log.push_back({op, addr, value});
      if (addr == hal::wire::kRegWatermark) watermark = std::min<std::uint16_t>(std::max<std::uint16_t>(value, 16), watermark_max);
      if (addr == hal::wire::kRegCtrl) {
        if (value & hal::wire::kCtrlFifoReset) {
          fifo_.clear();
          frame_counter = 0;
          sample_index = 0;
          overrun_pending = false;
        }
        ctrl = value & hal::wire::kCtrlRun;
      }
      return 0;
    }
    if (op == hal::wire::kOpRead) {
      std::uint16_t v = 0;
      switch (addr) {
        case hal::wire::kRegId: v = id; break;
        case hal::wire::kRegCtrl: v = ctrl; break;
        case hal::wire::kRegWatermark: v = watermark; break;
        case hal::wire::kRegBits: v = bits; break;
        case hal::wire::kRegRateKhz: v = rate_khz; break;
        case hal::wire::kRegFifoDepth: v = fifo_depth_register ? *fifo_depth_register : static_cast<std::uint16_t>(fifo_blocks); break;
        default: break;
      }
      log.push_back({op, addr, v});
      rx[2] = static_cast<std::uint8_t>(v >> 8);
      rx[3] = static_cast<std::uint8_t>(v);
      return 0;
    }
    return EINVAL;
  }

  int command_then_read(std::span<const std::uint8_t> command, std::span<std::uint8_t> rx) override {
    if (fail_next_spi != 0) return std::exchange(fail_next_spi, 0);
    if (command.size() != 1 || command[0] != hal::wire::kOpReadBlock) return EINVAL;
    ++block_reads;
    std::fill(rx.begin(), rx.end(), std::uint8_t{0});
    Block empty;
    empty.header.frame_counter = frame_counter;
    empty.header.sample_index = static_cast<std::uint32_t>(sample_index);
    if (!running()) empty.header.flags = hal::wire::kFlagNotRunning;
    const Block& b = fifo_.empty() ? empty : fifo_.front();
    if (hal::wire::encode_frame(b.header, b.pairs, rx) == 0) return EMSGSIZE;
    if (!fifo_.empty()) {
      if (corrupt_next) {
        rx[hal::wire::kHeaderBytes + 1] ^= 0x04;
        corrupt_next = false;
      }
      fifo_.pop_front();
    }
    return 0;
  }

  std::size_t max_message_bytes() const override { return max_message; }

 private:
  struct Block {
    hal::wire::FrameHeader header;
    std::vector<std::int16_t> pairs;
  };
  Generator generate_;
  std::deque<Block> fifo_;
};

/// DRDY of a FakeFrontEnd as a libgpiod backend. A wait that finds no edge
/// lets the front end close the next block (the clock moves by a block
/// period); when it has no more, the wait times out and the clock moves by
/// the timeout.
class FakeDrdyBackend final : public GpioEdgeBackend {
 public:
  FakeDrdyBackend(FakeFrontEnd& fe, FakeClock& clock) : fe_(fe), clock_(clock) {}

  int spurious_edges = 0;  ///< report this many edges with no block behind them

  int open(const std::string&, unsigned, const std::string&, std::string&) override {
    open_ = true;
    seen_ = fe_.rising_edges;
    return 0;
  }
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  int wait(std::chrono::nanoseconds timeout) override {
    if (pending() > 0) return 1;
    if (timeout == std::chrono::nanoseconds::zero()) return 0;
    if (spurious_edges > 0) {
      --spurious_edges;
      ++fake_;
      return 1;
    }
    if (fe_.produce()) {
      clock_.advance(std::chrono::nanoseconds(1'000'000ULL * fe_.watermark / fe_.rate_khz));
      if (pending() > 0) return 1;
      return 0;
    }
    clock_.advance(timeout);
    return 0;
  }
  int read(std::span<EdgeEvent> out) override {
    int n = 0;
    while (pending() > 0 && static_cast<std::size_t>(n) < out.size()) {
      if (fake_ > 0) {
        --fake_;
      } else {
        ++seen_;
      }
      out[static_cast<std::size_t>(n++)] = {0, ++seqno_, true};
    }
    return n;
  }
  int level() override { return fe_.drdy() ? 1 : 0; }
  std::string api() const override { return "fake DRDY"; }

 private:
  std::uint64_t pending() const { return fe_.rising_edges - seen_ + static_cast<std::uint64_t>(fake_); }
  FakeFrontEnd& fe_;
  FakeClock& clock_;
  bool open_ = false;
  std::uint64_t seen_ = 0, seqno_ = 0;
  int fake_ = 0;
};

/// A CAN port whose send results can be scripted per call, and which keeps
/// what it sent.
class FakeCanPort final : public CanPort {
 public:
  std::vector<fw::can::Frame> sent;
  std::deque<CanRx> rx;                ///< frames (and error frames) to receive
  std::deque<int> rx_errors;           ///< receive results (-errno) before the frames
  std::function<int(const fw::can::Frame&)> send_result;  ///< errno per send (0 = sent); null = always 0
  std::function<int(const std::string&)> open_result;     ///< errno per open; null = 0
  int opens = 0, sends = 0;
  bool fd_requested = false;

  int open(const std::string& ifname, const CanPortOptions& opt, std::string& error) override {
    ++opens;
    fd_requested = opt.fd;
    const int e = open_result ? open_result(ifname) : 0;
    if (e != 0) {
      error = "fake open of " + ifname + " failed";
      return e;
    }
    open_ = true;
    return 0;
  }
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  int send(const fw::can::Frame& f) override {
    if (!open_) return EBADF;
    ++sends;
    const int e = send_result ? send_result(f) : 0;
    if (e == 0) sent.push_back(f);
    return e;
  }
  int receive(CanRx& out) override {
    if (!open_) return -EBADF;
    if (!rx_errors.empty()) {
      const int e = rx_errors.front();
      rx_errors.pop_front();
      return e;
    }
    if (rx.empty()) return 0;
    out = rx.front();
    rx.pop_front();
    return 1;
  }
  int wait(CanWait what, std::chrono::milliseconds) override {
    if (!open_) return -EBADF;
    return what == CanWait::Writable || !rx.empty() || !rx_errors.empty() ? 1 : 0;
  }

 private:
  bool open_ = false;
};

/// The real-time system calls on a scripted process: what the thread's
/// affinity, scheduling and memory lock are, which calls fail with which
/// errno, and the limits and capabilities the refusals name.
class FakeRealtimeOs final : public RealtimeOs {
 public:
  // ---- the process ----
  std::vector<int> allowed{0, 1};   ///< CPUs the thread may use (the cgroup / machine)
  std::vector<int> cpus{0, 1};      ///< its affinity now
  int policy = 0, priority = 0;     ///< SCHED_OTHER
  bool locked = false;
  bool heap_reserved = false;
  std::uint64_t rtprio = 0, memlock = 8ULL << 20;
  bool cap_sys_nice = false, cap_ipc_lock = false;
  // ---- scripted failures (errno; 0 = the call succeeds) ----
  int set_affinity_error = 0, set_scheduler_error = 0, lock_error = 0, reserve_error = 0, restore_scheduler_error = 0;
  std::vector<std::string> calls;

  int get_affinity(std::vector<int>& out) override {
    out = cpus;
    return 0;
  }
  int set_affinity(const std::vector<int>& c) override {
    calls.push_back("set_affinity");
    if (set_affinity_error != 0) return set_affinity_error;
    for (const int x : c) {
      if (std::find(allowed.begin(), allowed.end(), x) == allowed.end()) return EINVAL;
    }
    cpus = c;
    return 0;
  }
  int get_scheduler(int& p, int& prio) override {
    p = policy;
    prio = priority;
    return 0;
  }
  int set_scheduler(int p, int prio) override {
    calls.push_back("set_scheduler " + std::to_string(p) + " " + std::to_string(prio));
    if (p != 0 && set_scheduler_error != 0) return set_scheduler_error;
    if (p == 0 && restore_scheduler_error != 0) return restore_scheduler_error;
    policy = p;
    priority = prio;
    return 0;
  }
  int lock_all() override {
    calls.push_back("lock_all");
    if (lock_error != 0) return lock_error;
    locked = true;
    return 0;
  }
  int unlock_all() override {
    calls.push_back("unlock_all");
    locked = false;
    return 0;
  }
  int reserve_heap(std::size_t) override {
    calls.push_back("reserve_heap");
    if (reserve_error != 0) return reserve_error;
    heap_reserved = true;
    return 0;
  }
  std::uint64_t rlimit_rtprio() override { return rtprio; }
  std::uint64_t rlimit_memlock() override { return memlock; }
  bool has_cap_sys_nice() override { return cap_sys_nice; }
  bool has_cap_ipc_lock() override { return cap_ipc_lock; }
  std::uint64_t mapped_bytes() override { return 120ULL << 20; }
  std::uint64_t locked_bytes() override { return locked ? 30ULL << 20 : 0; }
  int sched_fifo_max() override { return 99; }
};

}  // namespace rlg::test
