// Where rlg-canlog's frames come from and go to: a live bus (LiveBus,
// live_bus.cpp: the Linux binding's SocketCAN port, hal/linux/can_port.hpp,
// opened as a logger), a candump log file (LogBus), or a test's fake. Frame
// granularity, blocking with a timeout; failures throw PortError with what to
// do. The caller owns the timing.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "candump.hpp"
#include "rlg/fw/can_protocol.hpp"

namespace rlg::canlog {

/// The port cannot be used (no SocketCAN in the kernel, no such interface,
/// interface down, send failed); the message says which and what to do.
class PortError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Received {
  fw::can::Frame frame{};
  std::uint64_t time_us = 0;   ///< receive time (SO_TIMESTAMP, or the log's timestamp), microseconds since the epoch
  bool error_frame = false;    ///< a SocketCAN error frame (frame.id keeps CAN_ERR_FLAG and the error class)
  std::string iface;           ///< the interface it came from
  std::uint64_t line = 0;      ///< a log's line number (0 for a live bus)
};

enum class RxStatus : std::uint8_t {
  Frame,    ///< `out` holds a frame
  Timeout,  ///< nothing within the timeout (or a signal interrupted the wait)
  End,      ///< no more frames will come (end of a log file)
};

class Bus {
 public:
  virtual ~Bus() = default;
  /// Send one frame; throws PortError when it cannot.
  virtual void send(const fw::can::Frame& f) = 0;
  /// Wait up to `timeout` for the next frame.
  virtual RxStatus receive(Received& out, std::chrono::milliseconds timeout) = 0;
  /// "can0", or the log file's name.
  virtual std::string name() const = 0;
  /// Frames the kernel dropped because we did not read fast enough (SO_RXQ_OVFL).
  virtual std::uint64_t receive_drops() const { return 0; }
  /// Times the interface went down while we listened (ENETDOWN).
  virtual std::uint64_t down_events() const { return 0; }
};

/// The live bus on `iface`: the SocketCAN port with every id, CAN FD frames
/// when the kernel allows them, receive timestamps, every error class and a
/// 1 MB receive buffer. Throws PortError with the reason; on a kernel without
/// SocketCAN the message says so (EAFNOSUPPORT).
std::unique_ptr<Bus> open_live_bus(const std::string& iface);

/// Frames of a candump -L log, in file order; send() throws (a log cannot
/// answer). A malformed line throws host::CandumpError "file:line: reason".
class LogBus final : public Bus {
 public:
  explicit LogBus(const std::filesystem::path& file) : reader_(file), name_(file.string()) {}
  void send(const fw::can::Frame&) override { throw PortError(name_ + ": a log file cannot be sent commands"); }
  RxStatus receive(Received& out, std::chrono::milliseconds) override {
    host::CandumpEntry e;
    if (!reader_.next(e)) return RxStatus::End;
    out.frame = e.frame;
    out.time_us = e.time_us;
    out.error_frame = e.error_frame;
    out.iface = std::move(e.iface);
    out.line = reader_.line();
    return RxStatus::Frame;
  }
  std::string name() const override { return name_; }

 private:
  host::CandumpReader reader_;
  std::string name_;
};

}  // namespace rlg::canlog
