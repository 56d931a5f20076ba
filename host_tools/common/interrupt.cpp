#include "interrupt.hpp"

#include <csignal>

#include <fmt/format.h>

#include "standard_streams.hpp"

namespace rlg::host {

namespace {

static_assert(std::atomic<int>::is_always_lock_free && std::atomic<bool>::is_always_lock_free,
              "the signal handler needs lock-free atomics");

std::atomic<int> g_first_signal{0};
std::atomic<int> g_signals{0};
std::atomic<bool> g_stop{false};

extern "C" void on_interrupt(int sig) {
  g_signals.fetch_add(1, std::memory_order_relaxed);
  int none = 0;
  g_first_signal.compare_exchange_strong(none, sig, std::memory_order_relaxed);
  g_stop.store(true, std::memory_order_relaxed);
}

}  // namespace

void install_interrupt_handlers(SyscallsAfterSignal mode) {
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  // Neither interrupts the other's handler: the kernel sets up every pending
  // signal at once, the last set up running first, so SIGINT + SIGTERM would
  // otherwise record SIGTERM as the first.
  sigemptyset(&sa.sa_mask);
  sigaddset(&sa.sa_mask, SIGINT);
  sigaddset(&sa.sa_mask, SIGTERM);
  // No SA_RESETHAND: a second signal must not take the default action in the
  // middle of the writes the first one asked for.
  sa.sa_flags = mode == SyscallsAfterSignal::Restart ? SA_RESTART : 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool interrupted() { return g_stop.load(std::memory_order_relaxed); }

const std::atomic<bool>& stop_requested() { return g_stop; }

std::string interrupt_name() {
  switch (g_first_signal.load(std::memory_order_relaxed)) {
    case 0: return "";
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    default: return fmt::format("signal {}", g_first_signal.load(std::memory_order_relaxed));
  }
}

int interrupt_count() { return g_signals.load(std::memory_order_relaxed); }

std::string interrupt_text() {
  const int later = interrupt_count() - 1;
  if (later <= 0) return interrupt_name();
  return fmt::format("{} (and {} more signal{} while it stopped)", interrupt_name(), later, later == 1 ? "" : "s");
}

int interrupted_exit(std::string_view program, std::string_view output, bool written) {
  if (written) {
    message(stderr, "{}: interrupted by {} while it wrote {}: written whole\n", program, interrupt_text(), output);
  } else {
    message(stderr, "{}: interrupted by {} before {} was written: nothing written\n", program, interrupt_text(),
            output);
  }
  return kInterruptedExit;
}

}  // namespace rlg::host
