#include "emulated_front_end.hpp"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace rlg::loadtest {

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

void LatencyHistogram::add(std::int64_t ns) {
  if (ns < 0) ns = 0;
  const auto us = static_cast<std::uint64_t>(ns / 1000);
  ++bins_[std::min<std::uint64_t>(us, kBins)];
  ++count_;
  max_ns_ = std::max(max_ns_, ns);
}

double LatencyHistogram::percentile_us(double q) const {
  if (count_ == 0) return 0;
  const auto want = static_cast<std::uint64_t>(q * static_cast<double>(count_) + 0.5);
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i <= kBins; ++i) {
    seen += bins_[i];
    if (seen >= std::max<std::uint64_t>(want, 1)) return i == kBins ? static_cast<double>(max_ns_) / 1e3 : static_cast<double>(i + 1);
  }
  return static_cast<double>(max_ns_) / 1e3;
}

std::vector<std::pair<std::uint32_t, std::uint64_t>> LatencyHistogram::nonzero() const {
  std::vector<std::pair<std::uint32_t, std::uint64_t>> v;
  for (std::size_t i = 0; i <= kBins; ++i) {
    if (bins_[i] != 0) v.emplace_back(static_cast<std::uint32_t>(i), bins_[i]);
  }
  return v;
}

namespace {
constexpr std::size_t kRiserRing = 1U << 16;
}

EmulatedFrontEnd::EmulatedFrontEnd(EmulatorConfig cfg, std::span<const std::int16_t> loop)
    : cfg_(cfg),
      loop_(loop),
      loop_pairs_(loop.size() / 2),
      device_(
          [&] {
            vm::AdcDevice::Config c;
            c.bits = 14;
            c.rate_khz = static_cast<std::uint16_t>(cfg.sample_rate_hz / 1000);
            c.fifo_blocks = cfg.fifo_blocks;
            c.max_blocks = cfg.max_blocks;
            return c;
          }(),
          [this](std::span<std::int16_t> out) {
            // Stream pair i is loop pair i mod L, for lost blocks too.
            const std::size_t n = out.size() / 2;
            for (std::size_t i = 0; i < n; ++i) {
              const std::uint64_t j = (source_pos_ + i) % loop_pairs_;
              out[2 * i] = loop_[2 * j];
              out[2 * i + 1] = loop_[2 * j + 1];
            }
            source_pos_ += n;
            return static_cast<std::uint32_t>(n);
          },
          [this](bool level) { on_drdy(level); }),
      riser_(kRiserRing),
      fate_(cfg.max_blocks) {
  efd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  mosi_.reserve(4096);
}

EmulatedFrontEnd::~EmulatedFrontEnd() {
  stop();
  if (efd_ >= 0) ::close(efd_);
}

std::string EmulatedFrontEnd::start() {
  if (efd_ < 0) return std::string("eventfd: ") + std::strerror(errno);
  std::string note;
  ticker_ = std::thread([this] { run_ticker(); });
  if (cfg_.ticker_priority > 0) {
    sched_param p{};
    p.sched_priority = cfg_.ticker_priority;
    const int e = pthread_setschedparam(ticker_.native_handle(), SCHED_FIFO, &p);
    if (e == 0) {
      ticker_rt_ = true;
    } else {
      note = std::string("the emulator's ticker runs without SCHED_FIFO (") + std::strerror(e) +
             "): its own lateness adds to the measured latencies";
    }
  }
  return note;
}

void EmulatedFrontEnd::stop() {
  stop_ = true;
  if (ticker_.joinable()) ticker_.join();
}

void EmulatedFrontEnd::on_drdy(bool level) {
  // Called under the device's lock, from tick() (the ticker) or a block read (the daemon).
  if (!level) return;
  // Only a block closing raises DRDY (the ticker, inside tick()).
  riser_[closing_fc_ % kRiserRing].store(monotonic_ns(), std::memory_order_release);
  const std::uint64_t one = 1;
  if (::write(efd_, &one, sizeof one) != static_cast<ssize_t>(sizeof one)) ++efd_failures_;
}

void EmulatedFrontEnd::run_ticker() {
  period_ns_ = static_cast<std::int64_t>(1'000'000'000ULL * device_.read_register(0x02) / cfg_.sample_rate_hz);
  // Wait for RUN (the host's start-up sequence), then close blocks on time.
  while (!stop_ && (device_.read_register(0x01) & 0x0001) == 0) {
    const timespec ts{0, 100'000};
    nanosleep(&ts, nullptr);
  }
  if (stop_) return;
  period_ns_ = static_cast<std::int64_t>(1'000'000'000ULL * device_.read_register(0x02) / cfg_.sample_rate_hz);
  const std::int64_t t_run = monotonic_ns();
  t_run_ns_ = t_run;
  std::uint64_t k = 0;  // frame counter of the next block to close
  while (!stop_ && k < cfg_.max_blocks) {
    const std::int64_t due = t_run + static_cast<std::int64_t>(k + 1) * period_ns_;
    timespec ts{static_cast<time_t>(due / 1'000'000'000LL), static_cast<long>(due % 1'000'000'000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const std::int64_t now = monotonic_ns();
    tick_late_.add(now - due);
    // Every block due by now, in order (a late ticker catches up at once).
    while (k < cfg_.max_blocks && t_run + static_cast<std::int64_t>(k + 1) * period_ns_ <= now) {
      riser_[k % kRiserRing].store(0, std::memory_order_relaxed);
      closing_fc_ = k;
      const auto before = device_.stats();
      device_.tick();
      const auto after = device_.stats();
      if (after.blocks_dropped > before.blocks_dropped) {
        fate_[k].store(static_cast<std::uint8_t>(BlockFate::Lost), std::memory_order_relaxed);
      }  // (Delivered is set by the reader; a closed block waits in the FIFO.)
      const std::uint64_t fill = after.blocks_closed - after.blocks_delivered;
      if (fill > high_water_.load(std::memory_order_relaxed)) high_water_.store(fill, std::memory_order_relaxed);
      ++k;
      ticks_.store(k, std::memory_order_release);
    }
  }
}

int EmulatedFrontEnd::transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) {
  if (tx.size() != rx.size()) return EINVAL;
  const std::vector<std::uint8_t> miso = device_.transaction(tx);
  std::copy(miso.begin(), miso.end(), rx.begin());
  return 0;
}

int EmulatedFrontEnd::command_then_read(std::span<const std::uint8_t> command, std::span<std::uint8_t> rx) {
  const std::int64_t t = monotonic_ns();
  mosi_.assign(command.begin(), command.end());
  mosi_.resize(command.size() + rx.size(), 0);
  const std::vector<std::uint8_t> miso = device_.transaction(mosi_);
  std::copy(miso.begin() + static_cast<std::ptrdiff_t>(command.size()), miso.end(), rx.begin());
  if (rx.size() >= 16) {
    const std::uint32_t fc = (std::uint32_t{rx[4]} << 24) | (std::uint32_t{rx[5]} << 16) | (std::uint32_t{rx[6]} << 8) | rx[7];
    const std::uint32_t n = (std::uint32_t{rx[12]} << 8) | rx[13];
    if (n > 0 && fc < fate_.size()) {
      fate_[fc].store(static_cast<std::uint8_t>(BlockFate::Delivered), std::memory_order_relaxed);
      const std::int64_t closed = t_run_ns_.load(std::memory_order_relaxed) + static_cast<std::int64_t>(fc + 1) * period_ns_;
      age_.add(t - closed);
      if (const std::int64_t rose = riser_[fc % kRiserRing].load(std::memory_order_acquire); rose != 0) wakeup_.add(t - rose);
    }
  }
  return 0;
}

std::vector<BlockFate> EmulatedFrontEnd::fates() const {
  const std::uint64_t n = ticks_.load(std::memory_order_acquire);
  std::vector<BlockFate> v(n);
  // A block closed but never read (still in the FIFO) reads NotClosed: the
  // caller's check that every frame is Lost or Delivered catches it.
  for (std::uint64_t i = 0; i < n; ++i) v[i] = static_cast<BlockFate>(fate_[i].load(std::memory_order_relaxed));
  return v;
}

int EmulatedDrdy::open(const std::string&, unsigned, const std::string&, std::string& error) {
  if (fe_.drdy_fd() < 0) {
    error = "the emulator has no eventfd";
    return EBADF;
  }
  open_ = true;
  return 0;
}

int EmulatedDrdy::wait(std::chrono::nanoseconds timeout) {
  if (pending_ > 0) return 1;
  pollfd p{fe_.drdy_fd(), POLLIN, 0};
  const auto ns = timeout.count() < 0 ? 0 : timeout.count();
  const timespec ts{static_cast<time_t>(ns / 1'000'000'000LL), static_cast<long>(ns % 1'000'000'000LL)};
  const int r = ppoll(&p, 1, &ts, nullptr);
  if (r < 0) return -errno;
  return r > 0 ? 1 : 0;
}

int EmulatedDrdy::read(std::span<hal::lnx::EdgeEvent> out) {
  if (pending_ == 0) {
    std::uint64_t v = 0;
    const ssize_t n = ::read(fe_.drdy_fd(), &v, sizeof v);
    if (n == sizeof v) {
      pending_ += v;
    } else if (n < 0 && errno != EAGAIN) {
      return -errno;
    }
  }
  int k = 0;
  const auto now = static_cast<std::uint64_t>(monotonic_ns());
  while (pending_ > 0 && static_cast<std::size_t>(k) < out.size()) {
    out[static_cast<std::size_t>(k++)] = {now, ++seqno_, true};
    --pending_;
  }
  return k;
}

}  // namespace rlg::loadtest
