#include "standard_streams.hpp"

#include <fcntl.h>
#include <stdio_ext.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>

namespace rlg::host {

namespace {

/// Put /dev/null on `fd` if it is closed; true if it was.
bool open_if_closed(int fd, int flags) {
  if (::fcntl(fd, F_GETFD) != -1 || errno != EBADF) return false;
  // The lowest free descriptor is `fd` itself (0, 1 and 2 are checked in order).
  const int got = ::open("/dev/null", flags | O_CLOEXEC);
  if (got >= 0 && got != fd) {
    ::dup2(got, fd);  // dup2 leaves FD_CLOEXEC off on `fd`
    ::close(got);
  } else if (got == fd) {
    ::fcntl(fd, F_SETFD, 0);
  }
  return true;
}

}  // namespace

StandardStreams guard_standard_streams() {
  StandardStreams s;
  s.stdin_closed = open_if_closed(STDIN_FILENO, O_RDONLY);
  s.stdout_closed = open_if_closed(STDOUT_FILENO, O_WRONLY);
  s.stderr_closed = open_if_closed(STDERR_FILENO, O_WRONLY);
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGPIPE, &ign, nullptr);
  return s;
}

void write_message(std::FILE* stream, std::string_view text) noexcept {
  if (std::fwrite(text.data(), 1, text.size(), stream) != text.size() || std::fflush(stream) != 0) {
    // Dropped, with what is left of it in the buffer: the next message (and
    // the flush at exit) does not retry it.
    __fpurge(stream);
    std::clearerr(stream);
  }
}

bool write_data(std::string_view text, std::string_view program, std::string_view what) noexcept {
  errno = 0;
  if (std::fwrite(text.data(), 1, text.size(), stdout) == text.size() && std::fflush(stdout) == 0) return true;
  const int e = errno != 0 ? errno : EIO;
  __fpurge(stdout);
  std::clearerr(stdout);
  try {
    message(stderr, "{}: stdout: {} could not be written: {}\n", program, what, std::strerror(e));
  } catch (...) {  // formatting it failed (out of memory): the exit code still says so
  }
  return false;
}

}  // namespace rlg::host
