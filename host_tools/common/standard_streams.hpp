// The standard streams of a host program, and the messages it writes there.
//
// guard_standard_streams() is the first call of every main(): a program
// started with fd 0, 1 or 2 closed (`<&-`, `>&-`, a daemon manager) would
// otherwise hand the first file it opens that number, and then read its own
// output as stdin or write samples into a truth file. A closed one gets
// /dev/null; the caller learns which were closed and refuses (exit 2) when the
// closed one is its data stream (`--raw -` with no stdin, `--out -` with no
// stdout). SIGPIPE is ignored from then on: a reader that goes away is EPIPE
// on that write, never the silent end of the program.
//
// message() is how a program talks to a person (summaries, progress,
// warnings, errors): a message that cannot be written (stderr on a full disk,
// `2>/dev/full`, `| head` that has gone) is dropped, never thrown, so it
// cannot change the result: the records are still written whole and the exit
// code says what happened to the data. Data written to stdout (rlg-sim --out
// -, rlg-point's row, write_data()) is not a message: its writes are checked.
#pragma once

#include <cstdio>
#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace rlg::host {

struct StandardStreams {
  bool stdin_closed = false;
  bool stdout_closed = false;
  bool stderr_closed = false;
};

/// fds 0, 1, 2 open (/dev/null on a closed one), SIGPIPE ignored; which were closed.
StandardStreams guard_standard_streams();

/// Write `text` to `stream` and flush it; dropped if that fails.
void write_message(std::FILE* stream, std::string_view text) noexcept;

/// The program's data on stdout (a row, a scenario to copy): written and
/// flushed, or false with "PROGRAM: stdout: WHAT could not be written:
/// reason" on stderr.
bool write_data(std::string_view text, std::string_view program, std::string_view what) noexcept;

template <typename... Args>
void message(std::FILE* stream, fmt::format_string<Args...> format, Args&&... args) {
  write_message(stream, fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace rlg::host
