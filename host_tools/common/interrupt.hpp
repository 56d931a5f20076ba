// Ctrl-C and `kill` for the host programs: the first SIGINT or SIGTERM asks
// the program to stop; it looks at the flag between blocks (rlg::hal::
// run_blocks' between() returns false), between frames or between points,
// stops there, keeps what is whole (every finished record, whole log lines, a
// sidecar for the pairs written), says how far it got and exits with
// kInterruptedExit.
//
// Later signals are counted and change nothing: a program that is stopping or
// writing its outputs finishes them. A second Ctrl-C, or `timeout -s INT`
// (which signals the child and then its whole process group), never loses
// what one signal keeps. SIGKILL still ends a program at once; the next run
// into the same folder names the temporary files it left (output_file.hpp).
//
// Used by every host program (rlg-gyrod polls stop_requested()).
#pragma once

#include <atomic>
#include <string>
#include <string_view>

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

/// The same flag, for a loop that takes an atomic (rlg-gyrod's run_daemon).
const std::atomic<bool>& stop_requested();

/// "SIGINT" or "SIGTERM" (the first that arrived), "" before.
std::string interrupt_name();

/// SIGINT and SIGTERM received so far (the first and the later ones).
int interrupt_count();

/// "SIGINT" with the later signals, for a message: "SIGINT (and 2 more
/// signals while it stopped)".
std::string interrupt_text();

/// A program that writes one output at the end (rlg-calib, rlg-allan), after
/// a signal: says whether `output` was written ("PROGRAM: interrupted by
/// SIGINT before OUTPUT was written: nothing written", or "... while it wrote
/// OUTPUT: written whole") and returns kInterruptedExit.
int interrupted_exit(std::string_view program, std::string_view output, bool written);

}  // namespace rlg::host
