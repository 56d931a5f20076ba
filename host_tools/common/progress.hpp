// Progress of a long run on stderr, for a person at a terminal and for a
// log nobody watches. On a TTY: one line rewritten in place with a carriage
// return every half second. Elsewhere (a file, a pipe, CI, journald): one
// plain line every few seconds, each ending with a newline and the wall
// time, so a 1-hour run leaves a readable log rather than one line of
// carriage returns. RLG_PROGRESS_INTERVAL_S sets the log interval (default
// 5 s); the terminal's stays 0.5 s. A line that cannot be written is dropped
// (standard_streams.hpp).
#pragma once

#include <chrono>
#include <cstdio>
#include <string>
#include <string_view>

namespace rlg::host {

class Progress {
 public:
  /// `program` starts every line ("rlg-sim"); nothing is printed when
  /// `enabled` is false. `out` defaults to stderr, a TTY or not.
  explicit Progress(std::string program, bool enabled = true, std::FILE* out = stderr);

  /// Whether a line is due now; always true for the last one (`last`), once.
  bool due(bool last = false);
  /// Print `text` as the progress line ("<program>: <text>").
  void print(std::string_view text);
  /// End the terminal's line (after the last print); nothing in a log.
  void finish();

  bool on_terminal() const { return tty_; }
  double elapsed_s() const;
  double interval_s() const { return interval_s_; }

 private:
  std::string program_;
  bool enabled_;
  std::FILE* out_;
  bool tty_;
  double interval_s_;
  std::chrono::steady_clock::time_point t0_, last_;
  bool printed_ = false;
  bool done_ = false;
};

}  // namespace rlg::host
