#include "rlg/hal/linux/can_link.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace rlg::hal::lnx {

const char* link_state_text(LinkState s) {
  switch (s) {
    case LinkState::Closed: return "closed";
    case LinkState::Up: return "up";
    case LinkState::Down: return "down";
    case LinkState::BusOff: return "bus-off";
  }
  return "?";
}

CanLink::CanLink(CanPort& port, CanLinkConfig cfg, Clock& clock) : port_(port), cfg_(std::move(cfg)), clock_(clock) {}

CanPortOptions CanLink::port_options() const {
  CanPortOptions o;
  o.fd = cfg_.fd;  // the gyro's command ids only, the link's error classes
  return o;
}

bool CanLink::open(std::string& error) {
  if (port_.open(cfg_.ifname, port_options(), error) != 0) {
    last_error_ = error;
    return false;
  }
  state_ = LinkState::Up;
  return true;
}

void CanLink::close() {
  port_.close();
  state_ = LinkState::Closed;
}

bool CanLink::retry_due() { return clock_.now() >= next_retry_; }

void CanLink::schedule_retry() {
  backoff_ = backoff_.count() == 0 ? cfg_.retry_min : std::min(cfg_.retry_max, backoff_ * 2);
  next_retry_ = clock_.now() + backoff_;
}

void CanLink::outage(LinkState s, int err) {
  if (state_ == LinkState::Up) ++outages_;
  if (s == LinkState::Down) ++counters_.netdown;
  if (s == LinkState::BusOff) ++counters_.busoff;
  if (s == LinkState::Closed) {
    ++counters_.gone;
    port_.close();
  }
  state_ = s;
  last_error_ = s == LinkState::BusOff ? std::string("bus-off reported by the controller") : std::string(std::strerror(err));
  backoff_ = std::chrono::milliseconds{0};
  schedule_retry();
}

void CanLink::back_up() {
  if (state_ == LinkState::Up) return;
  ++counters_.recoveries;
  state_ = LinkState::Up;
  backoff_ = std::chrono::milliseconds{0};
}

void CanLink::receive(const FrameHandler& on_frame) {
  for (std::uint32_t i = 0; i < cfg_.max_rx_per_pump; ++i) {
    CanRx rx;
    const int r = port_.receive(rx);
    if (r == 0) return;
    if (r < 0) {
      const int e = -r;
      if (e == EAGAIN || e == EWOULDBLOCK || e == EINTR) return;
      if (e == ENETDOWN) {
        // The socket reports the interface going down once.
        if (state_ != LinkState::Down) outage(LinkState::Down, e);
      } else if (e == ENODEV || e == ENXIO || e == EBADF) {
        outage(LinkState::Closed, e);
      } else {
        ++counters_.rx_errors;
        last_error_ = std::string("receive: ") + std::strerror(e);
      }
      return;
    }
    if (rx.error_frame) {
      ++counters_.rx_error_frames;
      if ((rx.error_class & can_err::kBusOff) != 0 && state_ != LinkState::BusOff) outage(LinkState::BusOff, 0);
      const bool active = (rx.error_class & can_err::kController) != 0 && (rx.frame.data[1] & can_err::kCtrlActive) != 0;
      if (((rx.error_class & can_err::kRestarted) != 0 || active) && state_ == LinkState::BusOff) back_up();
      continue;
    }
    // Traffic from the bus: whatever the outage was, it is over.
    if (state_ == LinkState::Down || state_ == LinkState::BusOff) back_up();
    ++counters_.rx_frames;
    if (on_frame) on_frame(rx.frame);
  }
}

void CanLink::send(fw::can::TxQueue& q) {
  fw::can::Frame f;
  int interrupted = 0;
  while (fw::can::tx_peek(q, f)) {
    const int r = port_.send(f);
    if (r == 0) {
      fw::can::tx_pop(q);
      ++counters_.frames_sent;
      // A send on a Down link that passes is the interface back up. (In
      // bus-off the kernel queues frames until the controller restarts.)
      if (state_ == LinkState::Down) back_up();
      continue;
    }
    if (r == ENOBUFS || r == EAGAIN || r == EWOULDBLOCK) {
      // Not an error: the device queue is full. The frame stays ours.
      ++counters_.enobufs;
      return;
    }
    if (r == EINTR && ++interrupted < 4) continue;
    if (r == ENETDOWN) {
      if (state_ == LinkState::Down) {
        schedule_retry();
      } else {
        outage(LinkState::Down, r);
      }
      return;
    }
    if (r == ENODEV || r == ENXIO || r == EBADF) {
      outage(LinkState::Closed, r);
      return;
    }
    // Refused for good (EINVAL: FD frame on a classic socket, EMSGSIZE, ...):
    // retrying would stall the queue forever. Drop and count it.
    fw::can::tx_pop(q);
    ++q.dropped_frames;
    ++counters_.frames_refused;
    char id[16];
    std::snprintf(id, sizeof id, "0x%03X", static_cast<unsigned>(f.id));
    last_error_ = std::string("frame ") + id + " refused: " + std::strerror(r);
  }
}

void CanLink::pump(fw::can::TxQueue& q, const FrameHandler& on_frame) {
  if (state_ == LinkState::Closed) {
    if (!retry_due()) return;
    std::string error;
    if (port_.open(cfg_.ifname, port_options(), error) != 0) {
      ++counters_.reopen_failures;
      last_error_ = error;
      schedule_retry();
      return;
    }
    ++counters_.recoveries;
    state_ = LinkState::Up;
    backoff_ = std::chrono::milliseconds{0};
  }
  receive(on_frame);
  if (state_ == LinkState::Closed) return;
  // A down interface is probed at the back-off interval, not every block.
  if (state_ == LinkState::Down && !retry_due()) return;
  send(q);
}

bool CanLink::flush(fw::can::TxQueue& q, Clock::time_point deadline) {
  const FrameHandler ignore;
  while (fw::can::tx_frames_waiting(q) > 0) {
    pump(q, ignore);
    if (fw::can::tx_frames_waiting(q) == 0) break;
    if (clock_.now() >= deadline) return false;
    clock_.sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

}  // namespace rlg::hal::lnx
