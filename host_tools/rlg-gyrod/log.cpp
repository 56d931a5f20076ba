#include "log.hpp"

#include <unistd.h>

#include <cstdlib>

#include "standard_streams.hpp"

namespace rlg::gyrod {

Logger::Logger(std::FILE* out, bool prefixes, bool debug) : out_(out), prefixes_(prefixes), debug_(debug) {}

Logger::Logger(Sink sink, bool debug) : debug_(debug), sink_(std::move(sink)) {}

void Logger::write(Priority p, const std::string& line) {
  if (sink_) {
    sink_(p, line);
    return;
  }
  // One write per line so concurrent writers (none today) cannot interleave;
  // a line the log cannot take is dropped (standard_streams.hpp).
  host::write_message(out_, prefixes_ ? fmt::format("<{}>{}\n", static_cast<int>(p), line)
                                      : fmt::format("rlg-gyrod: {}\n", line));
}

bool want_prefixes(int fd) { return std::getenv("JOURNAL_STREAM") != nullptr || isatty(fd) == 0; }

}  // namespace rlg::gyrod
