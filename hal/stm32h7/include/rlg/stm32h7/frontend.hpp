// Start-up of the ADC front end (hal/adc-wire-protocol.md, "Start-up
// sequence"): read ID, BITS and RATE_KHZ and refuse to start when they differ
// from the configuration; then WATERMARK, and FIFO_DEPTH: refuse a FIFO
// shallower than the image's worst block needs (as the Linux binding reads
// it; 0, a front end that predates the register, is taken as it comes);
// then CTRL = FIFO_RESET, CTRL = RUN.
#pragma once

#include <cstdint>

#include "rlg/hal/adc_wire.hpp"
#include "rlg/stm32h7/spi.hpp"

namespace rlg::stm32h7 {

struct FrontEndConfig {
  std::uint16_t watermark = 512;   ///< pairs per block
  std::uint16_t bits = 14;         ///< expected BITS
  std::uint16_t rate_khz = 2000;   ///< expected RATE_KHZ
  std::uint32_t min_fifo_blocks = 1;  ///< the shallowest FIFO_DEPTH accepted (board::kMinFifoBlocks)
};

enum class FrontEndStatus : std::uint8_t {
  Ok = 0,
  SpiError,          ///< a register transaction timed out
  BadId,             ///< ID is not 0x524C: no front end, or not this one
  BitsMismatch,
  RateMismatch,
  WatermarkInvalid,  ///< the configured watermark is outside 16..1016
  WatermarkNotSet,   ///< WATERMARK did not read back
  FifoTooShallow,    ///< FIFO_DEPTH below min_fifo_blocks: the worst block would lose blocks
};

inline const char* frontend_status_text(FrontEndStatus s) {
  switch (s) {
    case FrontEndStatus::Ok: return "ok";
    case FrontEndStatus::SpiError: return "SPI transaction timed out";
    case FrontEndStatus::BadId: return "front end ID is not 0x524C";
    case FrontEndStatus::BitsMismatch: return "front end BITS differs from the configuration";
    case FrontEndStatus::RateMismatch: return "front end RATE_KHZ differs from the configuration";
    case FrontEndStatus::WatermarkInvalid: return "configured watermark outside 16..1016";
    case FrontEndStatus::WatermarkNotSet: return "WATERMARK did not read back";
    case FrontEndStatus::FifoTooShallow: return "front end FIFO_DEPTH is below what the worst block needs";
  }
  return "unknown front-end status";
}

struct FrontEndInfo {
  std::uint16_t id = 0, bits = 0, rate_khz = 0, watermark = 0;
  std::uint16_t fifo_depth = 0;  ///< FIFO_DEPTH: blocks of the watermark; 0 not reported
};

template <Register R>
class FrontEnd {
 public:
  FrontEnd(SpiRegs<R>& s, GpioRegs<R>& cs_port, ChipSelect cs, std::uint32_t polls)
      : spi_(s), cs_port_(cs_port), cs_(cs), polls_(polls) {}

  bool read(std::uint8_t addr, std::uint16_t& value) {
    std::uint8_t tx[4], rx[4] = {};
    hal::wire::encode_register_read(addr, tx);
    if (spi_transfer_polled(spi_, cs_port_, cs_, tx, rx, 4, polls_) != SpiStatus::Ok) return false;
    value = hal::wire::decode_register_read(rx);
    return true;
  }

  bool write(std::uint8_t addr, std::uint16_t value) {
    std::uint8_t tx[4], rx[4] = {};
    hal::wire::encode_register_write(addr, value, tx);
    return spi_transfer_polled(spi_, cs_port_, cs_, tx, rx, 4, polls_) == SpiStatus::Ok;
  }

  /// The whole start-up sequence; `info` gets what was read.
  FrontEndStatus start(const FrontEndConfig& cfg, FrontEndInfo& info) {
    if (cfg.watermark < hal::wire::kWatermarkMin || cfg.watermark > hal::wire::kWatermarkMax) {
      return FrontEndStatus::WatermarkInvalid;
    }
    if (!read(hal::wire::kRegId, info.id)) return FrontEndStatus::SpiError;
    if (info.id != hal::wire::kIdValue) return FrontEndStatus::BadId;
    if (!read(hal::wire::kRegBits, info.bits) || !read(hal::wire::kRegRateKhz, info.rate_khz)) return FrontEndStatus::SpiError;
    if (info.bits != cfg.bits) return FrontEndStatus::BitsMismatch;
    if (info.rate_khz != cfg.rate_khz) return FrontEndStatus::RateMismatch;
    if (!write(hal::wire::kRegWatermark, cfg.watermark) || !read(hal::wire::kRegWatermark, info.watermark)) {
      return FrontEndStatus::SpiError;
    }
    if (info.watermark != cfg.watermark) return FrontEndStatus::WatermarkNotSet;
    if (!read(hal::wire::kRegFifoDepth, info.fifo_depth)) return FrontEndStatus::SpiError;
    if (info.fifo_depth != 0 && info.fifo_depth < cfg.min_fifo_blocks) return FrontEndStatus::FifoTooShallow;
    if (!write(hal::wire::kRegCtrl, hal::wire::kCtrlFifoReset) || !write(hal::wire::kRegCtrl, hal::wire::kCtrlRun)) {
      return FrontEndStatus::SpiError;
    }
    return FrontEndStatus::Ok;
  }

  /// Sampling off (before a re-start).
  bool stop() { return write(hal::wire::kRegCtrl, 0); }

 private:
  SpiRegs<R>& spi_;
  GpioRegs<R>& cs_port_;
  ChipSelect cs_;
  std::uint32_t polls_;
};

}  // namespace rlg::stm32h7
