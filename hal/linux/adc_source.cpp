#include "rlg/hal/linux/adc_source.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "rlg/fw/pipeline_config.hpp"

namespace rlg::hal::lnx {

using wire::decode_frame;
using wire::decode_register_read;
using wire::FrameHeader;
using wire::DecodedFrame;
using wire::encode_register_read;
using wire::encode_register_write;
using wire::FrameError;
using wire::frame_error_text;

namespace {

std::string hex4(std::uint16_t v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", v);
  return b;
}

}  // namespace

std::uint32_t max_watermark(std::size_t max_message_bytes) {
  // One opcode byte, then 16 + 4 N + 2 frame bytes; N is a 16-bit field.
  const std::size_t overhead = 1 + wire::kHeaderBytes + wire::kCrcBytes;
  if (max_message_bytes <= overhead) return 0;
  return static_cast<std::uint32_t>(std::min<std::size_t>((max_message_bytes - overhead) / 4, 0xFFFF));
}

std::uint32_t min_fifo_blocks(std::chrono::microseconds bridge, std::uint32_t sample_rate_hz, std::uint32_t watermark) {
  return wire::min_fifo_blocks(static_cast<std::uint64_t>(bridge.count()), sample_rate_hz, watermark);
}

SpidevAdcSource::SpidevAdcSource(SpiBus& bus, DataReady& drdy, AdcConfig cfg)
    : bus_(bus), drdy_(drdy), cfg_(cfg), rx_(wire::frame_bytes(cfg.watermark)), block_(2U * cfg.watermark) {
  // 10 block periods without a block is the wire doc's "no data" condition.
  const std::uint64_t fs = cfg_.sample_rate_hz > 0 ? cfg_.sample_rate_hz : 1;
  timeout_ = cfg_.wait_timeout > std::chrono::nanoseconds::zero()
                 ? cfg_.wait_timeout
                 : std::chrono::nanoseconds(static_cast<std::int64_t>(10ULL * cfg_.watermark * 1'000'000'000ULL / fs));
}

int SpidevAdcSource::read_register(std::uint8_t addr, std::uint16_t& value) {
  std::uint8_t tx[4], rx[4] = {};
  encode_register_read(addr, tx);
  const int e = bus_.transfer(tx, rx);
  if (e == 0) value = decode_register_read(rx);
  return e;
}

int SpidevAdcSource::write_register(std::uint8_t addr, std::uint16_t value) {
  std::uint8_t tx[4], rx[4] = {};
  encode_register_write(addr, value, tx);
  return bus_.transfer(tx, rx);
}

bool SpidevAdcSource::start(std::string& error) {
  const std::uint32_t wm_max = max_watermark(cfg_.max_message_bytes);
  if (cfg_.watermark < 16 || cfg_.watermark > wm_max) {
    error = "watermark " + std::to_string(cfg_.watermark) + " pairs is outside [16, " + std::to_string(wm_max) +
            "]: a block frame (16 + 4 N + 2 bytes) and the opcode must fit one SPI message of " +
            std::to_string(cfg_.max_message_bytes) + " bytes";
    return false;
  }
  const std::size_t bus_max = bus_.max_message_bytes();
  if (bus_max != 0 && 1 + wire::frame_bytes(cfg_.watermark) > bus_max) {
    error = "a block of " + std::to_string(cfg_.watermark) + " pairs needs " + std::to_string(1 + wire::frame_bytes(cfg_.watermark)) +
            "-byte SPI messages but the driver takes " + std::to_string(bus_max) +
            " (spidev.bufsiz): lower the watermark or raise the module parameter";
    return false;
  }
  auto reg = [&](std::uint8_t addr, const char* name, std::uint16_t& v) {
    const int e = read_register(addr, v);
    if (e != 0) error = std::string("reading register ") + name + ": " + std::strerror(e);
    return e == 0;
  };
  std::uint16_t id = 0, bits = 0, rate = 0, wm = 0;
  if (!reg(wire::kRegId, "ID", id)) return false;
  if (id != wire::kIdValue) {
    error = "front end ID register reads " + hex4(id) + ", expected " + hex4(wire::kIdValue) +
            " (\"RL\"): not the RLG front end, or the SPI wiring or mode is wrong";
    return false;
  }
  if (!reg(wire::kRegBits, "BITS", bits)) return false;
  if (bits != cfg_.bits) {
    error = "front end says BITS = " + std::to_string(bits) + ", the configuration " + std::to_string(cfg_.bits);
    return false;
  }
  if (!reg(wire::kRegRateKhz, "RATE_KHZ", rate)) return false;
  if (static_cast<std::uint64_t>(rate) * 1000U != cfg_.sample_rate_hz) {
    error = "front end says RATE_KHZ = " + std::to_string(rate) + " (" + std::to_string(rate * 1000ULL) +
            " Hz), the configuration " + std::to_string(cfg_.sample_rate_hz) + " Hz";
    return false;
  }
  int e = write_register(wire::kRegWatermark, static_cast<std::uint16_t>(cfg_.watermark));
  if (e == 0) e = read_register(wire::kRegWatermark, wm);
  if (e != 0) {
    error = std::string("writing WATERMARK: ") + std::strerror(e);
    return false;
  }
  if (wm != cfg_.watermark) {
    error = "front end did not take WATERMARK = " + std::to_string(cfg_.watermark) + " (reads " + std::to_string(wm) +
            "; the wire protocol's range is 16..1016)";
    return false;
  }
  // Blocks at this watermark; a front end without the register reads 0.
  if (const int fe = read_register(wire::kRegFifoDepth, fifo_depth_); fe != 0) {
    error = std::string("reading register FIFO_DEPTH: ") + std::strerror(fe);
    return false;
  }
  e = write_register(wire::kRegCtrl, wire::kCtrlFifoReset);
  if (e == 0) e = write_register(wire::kRegCtrl, wire::kCtrlRun);
  if (e != 0) {
    error = std::string("writing CTRL: ") + std::strerror(e);
    return false;
  }
  wire::tracker_reset(tracker_);
  block_pairs_ = block_done_ = 0;
  return true;
}

int SpidevAdcSource::stop() { return write_register(wire::kRegCtrl, 0); }

void SpidevAdcSource::fetch() {
  switch (drdy_.wait(timeout_)) {
    case WaitStatus::Ready: break;
    case WaitStatus::Timeout:
      ++counters_.drdy_timeouts;
      last_event_ = AdcEvent::Timeout;
      return;
    case WaitStatus::Interrupted: last_event_ = AdcEvent::Interrupted; return;
    case WaitStatus::LineLost:
      last_event_ = AdcEvent::LineLost;
      last_error_ = drdy_.last_error();
      return;
  }
  const std::uint8_t op = wire::kOpReadBlock;
  const int e = bus_.command_then_read({&op, 1}, rx_);
  if (e != 0) {
    ++counters_.spi_errors;
    last_error_ = std::string("block read: ") + std::strerror(e);
    last_event_ = AdcEvent::SpiError;
    return;
  }
  const DecodedFrame d = decode_frame(rx_, cfg_.bits, block_);
  const wire::BlockVerdict v = wire::track(tracker_, d);
  if (d.error != FrameError::None) {
    // Discarded; the next good block's counter and index show the gap.
    last_error_ = std::string("frame discarded (") + frame_error_text(d.error) + "), frame counter field " +
                  std::to_string(d.header.frame_counter) + ", N field " + std::to_string(d.header.pairs);
    last_event_ = AdcEvent::BadFrame;
    return;
  }
  if (!v.process) {  // an N = 0 frame: a read before the FIFO had a block, or NOT_RUNNING
    last_event_ = AdcEvent::Empty;
    return;
  }
  block_first_ = v.first_sample;
  block_pairs_ = v.pairs;
  block_done_ = 0;
  last_event_ = AdcEvent::Data;
}

AdcRead SpidevAdcSource::next_piece(std::span<std::int16_t> interleaved) {
  const auto room = static_cast<std::uint32_t>(std::min<std::size_t>(interleaved.size() / 2, fw::kMaxBlockSamples));
  const std::uint32_t n = std::min(block_pairs_ - block_done_, room);
  AdcRead r;
  r.first_sample = block_first_ + block_done_;
  r.pairs = n;
  std::memcpy(interleaved.data(), block_.data() + 2U * block_done_, 2U * n * sizeof(std::int16_t));
  block_done_ += n;
  if (n > 0) {
    counters_.pairs += n;
    ++counters_.pieces;
  }
  last_event_ = AdcEvent::Data;
  return r;
}

AdcRead SpidevAdcSource::read(std::span<std::int16_t> interleaved) {
  if (block_done_ < block_pairs_) return next_piece(interleaved);
  fetch();
  if (last_event_ == AdcEvent::Data) return next_piece(interleaved);
  AdcRead r;
  r.first_sample = tracker_.next_index;
  return r;
}

}  // namespace rlg::hal::lnx
