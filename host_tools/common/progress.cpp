#include "progress.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "standard_streams.hpp"

namespace rlg::host {

namespace {

double log_interval_s() {
  if (const char* e = std::getenv("RLG_PROGRESS_INTERVAL_S")) {
    char* end = nullptr;
    const double v = std::strtod(e, &end);
    if (end != e && *end == '\0' && std::isfinite(v) && v >= 0.01 && v <= 3600) return v;
    message(stderr, "RLG_PROGRESS_INTERVAL_S=\"{}\" is not a number of seconds in [0.01, 3600]: using 5 s\n", e);
  }
  return 5.0;
}

}  // namespace

Progress::Progress(std::string program, bool enabled, std::FILE* out)
    : program_(std::move(program)),
      enabled_(enabled),
      out_(out),
      tty_(::isatty(::fileno(out)) == 1),
      interval_s_(tty_ ? 0.5 : log_interval_s()),
      t0_(std::chrono::steady_clock::now()),
      last_(t0_) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
}

bool Progress::due(bool last) {
  if (!enabled_ || done_) return false;
  const auto now = std::chrono::steady_clock::now();
  if (last) {
    done_ = true;
    last_ = now;
    return true;
  }
  if (std::chrono::duration<double>(now - last_).count() < interval_s_) return false;
  last_ = now;
  return true;
}

void Progress::print(std::string_view text) {
  if (!enabled_) return;
  if (tty_) {
    message(out_, "\r{}: {} ", program_, text);
  } else {
    message(out_, "{}: {} [{:.1f} s wall]\n", program_, text, elapsed_s());
  }
  printed_ = true;
}

void Progress::finish() {
  if (enabled_ && tty_ && printed_) write_message(out_, "\n");
  printed_ = false;
}

}  // namespace rlg::host
