// candump -L log files, the format can-utils (candump -L, canplayer, log2asc)
// and python-can (CanutilsLogReader) share:
//
//   (1436509053.650713) can0 110#0011223344556677     classic, 11-bit id (3 hex digits)
//   (1436509053.650713) can0 0001ABCD#0011            classic, 29-bit id (8 hex digits)
//   (1436509053.650713) can0 120##1001122...          CAN FD: "##", a flags nibble (1 BRS, 2 ESI), data
//   (1436509053.650713) can0 123#R  or  123#R5        remote request (optional length digit)
//   (1436509053.650713) can0 20000080#0000000000000000   error frame (CAN_ERR_FLAG in an 8-digit id)
//
// Data bytes may be separated by '.' (candump -L never does); a classic
// 8-byte frame may carry "_<dlc>" (a raw DLC 9..F, can-utils' len8_dlc); a
// trailing " R" or " T" (receive / transmit, candump -x) is accepted.
// rlg::fw::can::format_candump_line writes these lines.
//
// Nothing here trusts its input: every malformed line is refused with the
// reason (and, through CandumpReader, the file and line), never a crash.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <istream>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "rlg/fw/can_protocol.hpp"

namespace rlg::host {

class CandumpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  /// A malformed line (the reader goes on with the next one): its number and
  /// the reason without the "file:line: " prefix.
  CandumpError(const std::string& what, std::uint64_t line, std::string reason)
      : std::runtime_error(what), line_(line), reason_(std::move(reason)) {}
  /// 0 for an error that is not one line's (cannot open, read error).
  std::uint64_t line() const { return line_; }
  const std::string& reason() const { return reason_; }

 private:
  std::uint64_t line_ = 0;
  std::string reason_;
};

/// One line of a candump -L log.
struct CandumpEntry {
  std::uint64_t time_us = 0;    ///< the timestamp, microseconds (usually since the epoch)
  std::string iface;            ///< the interface name ("can0", "vcan0")
  fw::can::Frame frame{};       ///< id, len, flags (kFlagFd, kFlagBrs, kFlagEff, kFlagRtr), data
  std::uint8_t fd_flags = 0;    ///< the FD flags nibble as written (1 BRS, 2 ESI, 4 FDF)
  bool error_frame = false;     ///< CAN_ERR_FLAG: frame.id holds the error class bits (0..0x1FFFFFFF)
  char direction = 0;           ///< 'R' or 'T' when the line carried candump -x's marker, else 0
};

/// The longest line accepted (a 64-byte FD frame with '.' separators and a
/// long interface name is about 250 characters).
inline constexpr std::size_t kMaxCandumpLine = 512;

/// Parse one line (without its newline; a trailing '\r' is allowed). On
/// success returns true; otherwise false with the reason in `why` (what was
/// wrong and at which column). `out` is unspecified on failure.
bool parse_candump_line(std::string_view line, CandumpEntry& out, std::string& why);

/// The valid CAN FD data lengths are 0..8, 12, 16, 20, 24, 32, 48, 64.
bool is_fd_length(std::uint32_t len);

/// The candump -L line of a frame (no newline), via fw::can::format_candump_line.
std::string candump_line(const fw::can::Frame& f, std::uint64_t time_us, const std::string& iface);

/// Reads a candump -L log line by line. Empty lines are skipped; anything
/// else that is not a candump line throws CandumpError "file:line: reason"
/// (with line() and reason()), after which next() goes on with the next line:
/// a caller that counts and skips malformed lines (rlg-canlog --log) catches
/// it and calls next() again. A line longer than kMaxCandumpLine is refused
/// at that length and the rest of it skipped, never read whole (a 1 MB line).
class CandumpReader {
 public:
  /// Opens `file` (a log, or a FIFO / stdin that candump writes into);
  /// throws CandumpError "<file>: cannot open ..." or "<file>: is a folder".
  /// A file is read with read(2): a SIGINT or SIGTERM that arrives while it
  /// waits for input (interrupt.hpp, installed without SA_RESTART) ends the
  /// input there, interrupted() then says so.
  explicit CandumpReader(const std::filesystem::path& file);
  /// Reads from `in` (kept by reference), naming it `name` in errors.
  CandumpReader(std::istream& in, std::string name);
  ~CandumpReader();
  CandumpReader(const CandumpReader&) = delete;
  CandumpReader& operator=(const CandumpReader&) = delete;

  /// The next entry; false at the end of the input.
  bool next(CandumpEntry& out);
  /// The number of the line last read (1-based).
  std::uint64_t line() const { return line_; }
  const std::string& name() const { return name_; }
  /// The input ended because SIGINT / SIGTERM arrived while waiting for it.
  bool interrupted() const { return interrupted_; }

 private:
  enum class Got : std::uint8_t { Line, TooLong, End };
  Got next_line(std::string_view& line);
  Got next_line_stream(std::string_view& line);
  Got next_line_fd(std::string_view& line);

  int fd_ = -1;
  std::istream* in_ = nullptr;
  std::string name_;
  std::string buf_;          ///< fd input not yet consumed (from pos_)
  std::size_t pos_ = 0;
  bool eof_ = false;
  bool interrupted_ = false;
  std::string line_buf_;
  std::uint64_t line_ = 0;
};

}  // namespace rlg::host
