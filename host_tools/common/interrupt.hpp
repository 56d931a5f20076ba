// Ctrl-C and `kill` for the host programs: SIGINT and SIGTERM only set a
// flag; the program looks at it between blocks (rlg::hal::run_blocks'
// between() returns false) or between frames, stops there, keeps what is
// whole (every finished record, whole log lines, a sidecar for the pairs
// written), says how far it got and exits with kInterruptedExit.
//
// The handler is installed with SA_RESETHAND: a second signal has its
// default action and ends the program at once (temporary files of
// unfinished outputs, ".NAME.tmp-XXXXXX", may then stay behind).
//
// Used by rlg-run, rlg-sim, rlg-paper and rlg-canlog.
#pragma once

#include <string>

namespace rlg::host {

/// The exit code after SIGINT or SIGTERM (128 + SIGINT, for both).
inline constexpr int kInterruptedExit = 130;

enum class SyscallsAfterSignal : bool {
  Restart,    ///< SA_RESTART: a read or write in progress goes on (the programs that check between blocks)
  Interrupt,  ///< a blocking read returns EINTR, so a program waiting for input (a FIFO, a socket) sees the flag
};

/// Install the handler for SIGINT and SIGTERM (once, at start-up).
void install_interrupt_handlers(SyscallsAfterSignal mode = SyscallsAfterSignal::Restart);

/// True once SIGINT or SIGTERM arrived.
bool interrupted();

/// "SIGINT" or "SIGTERM" (the first that arrived), "" before.
std::string interrupt_name();

}  // namespace rlg::host
