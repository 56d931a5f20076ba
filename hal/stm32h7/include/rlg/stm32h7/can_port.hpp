// FDCAN1 for the gyro's CAN protocol (firmware/can-protocol.md): the frames of
// rlg::fw::can::TxQueue go to the TX FIFO, received command frames go to
// rlg::fw::can::node_on_frame. Polled from the main loop between blocks
// (no CAN interrupts): the node never blocks, a full TX FIFO leaves the
// frames in the node's queue for the next pass.
//
// Kernel clock 80 MHz (PLL2Q). Nominal 500 kbit/s (160 tq of 12.5 ns: sync 1
// + 127 + 32, sample point 80 %); with CAN FD, data phase 2 Mbit/s (40 tq:
// 1 + 29 + 10, 75 %) with transmitter delay compensation.
//
// Message RAM (FDCAN1 from the start of the shared 10 KB; FDCAN2 unused):
//   0x000  1 standard filter: range 0x140..0x14F -> RX FIFO 0; every other
//          standard id and every extended frame is rejected in hardware
//          (rlg::fw::can::parse_command does not take extended frames as
//          the gyro's either)
//   0x010  RX FIFO 0: 8 elements x 72 bytes (64-byte data fields)
//   0x250  TX FIFO: 32 elements x 72 bytes
// Remote frames pass the filters, so they too reach the node and are refused.
#pragma once

#include <cstdint>

#include "rlg/fw/can_node.hpp"
#include "rlg/fw/can_protocol.hpp"
#include "rlg/stm32h7/regs.hpp"

namespace rlg::stm32h7 {

/// One bit time in time quanta (the values as the bus sees them; the
/// registers hold each minus one).
struct CanBitTiming {
  std::uint32_t prescaler, seg1, seg2, sjw;
  constexpr std::uint32_t tq_per_bit() const { return 1 + seg1 + seg2; }
  constexpr std::uint32_t bitrate(std::uint32_t kernel_hz) const { return kernel_hz / (prescaler * tq_per_bit()); }
  constexpr std::uint32_t sample_permille() const { return 1000U * (1 + seg1) / tq_per_bit(); }
};

inline constexpr std::uint32_t kCanKernelHz = 80'000'000;
inline constexpr CanBitTiming kNominal500k{1, 127, 32, 32};
inline constexpr CanBitTiming kNominal1M{1, 63, 16, 16};
inline constexpr CanBitTiming kData2M{1, 29, 10, 10};

constexpr bool nominal_valid(const CanBitTiming& t) {  // NBRP 1..512, NTSEG1 2..256, NTSEG2 2..128, NSJW 1..128
  return t.prescaler >= 1 && t.prescaler <= 512 && t.seg1 >= 2 && t.seg1 <= 256 && t.seg2 >= 2 && t.seg2 <= 128 &&
         t.sjw >= 1 && t.sjw <= 128 && t.sjw <= t.seg2;
}
constexpr bool data_valid(const CanBitTiming& t) {  // DBRP 1..32, DTSEG1 1..32, DTSEG2 1..16, DSJW 1..16
  return t.prescaler >= 1 && t.prescaler <= 32 && t.seg1 >= 1 && t.seg1 <= 32 && t.seg2 >= 1 && t.seg2 <= 16 &&
         t.sjw >= 1 && t.sjw <= 16 && t.sjw <= t.seg2;
}
static_assert(nominal_valid(kNominal500k) && kNominal500k.bitrate(kCanKernelHz) == 500'000 &&
              kNominal500k.sample_permille() == 800);
static_assert(nominal_valid(kNominal1M) && kNominal1M.bitrate(kCanKernelHz) == 1'000'000 &&
              kNominal1M.sample_permille() == 800);
static_assert(data_valid(kData2M) && kData2M.bitrate(kCanKernelHz) == 2'000'000 && kData2M.sample_permille() == 750);

constexpr std::uint32_t nbtp_value(const CanBitTiming& t) {
  return ((t.sjw - 1) << fdcan::kNbtpNsjwShift) | ((t.prescaler - 1) << fdcan::kNbtpNbrpShift) |
         ((t.seg1 - 1) << fdcan::kNbtpNtseg1Shift) | (t.seg2 - 1);
}
constexpr std::uint32_t dbtp_value(const CanBitTiming& t) {
  return ((t.prescaler - 1) << fdcan::kDbtpDbrpShift) | ((t.seg1 - 1) << fdcan::kDbtpDtseg1Shift) |
         ((t.seg2 - 1) << fdcan::kDbtpDtseg2Shift) | (t.sjw - 1) | fdcan::kDbtpTdc;
}

struct FdcanConfig {
  CanBitTiming nominal = kNominal500k;
  CanBitTiming data = kData2M;
  bool fd = false;  ///< FDOE + BRSE: the record as one 64-byte FD frame
};

namespace canram {
inline constexpr std::uint32_t kStdFilter = 0x000;
inline constexpr std::uint32_t kRxFifo0 = 0x010;
inline constexpr std::uint32_t kRxFifo0Elements = 8;
inline constexpr std::uint32_t kTxFifo = 0x250;
inline constexpr std::uint32_t kTxFifoElements = 32;
inline constexpr std::uint32_t kElementBytes = 72;  ///< 2 header words + 64 data bytes
inline constexpr std::uint32_t kEnd = kTxFifo + kTxFifoElements * kElementBytes;
static_assert(kRxFifo0 + kRxFifo0Elements * kElementBytes <= kTxFifo);
static_assert(kEnd <= 0x2800 && kEnd == 0xB50);
}  // namespace canram

/// CAN FD data length code for a payload length (lengths between the FD
/// steps round up; the frame is padded with zeros).
constexpr std::uint32_t can_dlc(std::uint32_t len) {
  if (len <= 8) return len;
  if (len <= 12) return 9;
  if (len <= 16) return 10;
  if (len <= 20) return 11;
  if (len <= 24) return 12;
  if (len <= 32) return 13;
  if (len <= 48) return 14;
  return 15;
}
constexpr std::uint32_t can_dlc_bytes(std::uint32_t dlc, bool fd) {
  constexpr std::uint32_t kFd[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  if (!fd) return dlc > 8 ? 8 : dlc;
  return kFd[dlc & 0xFU];
}

struct FdcanCounters {
  std::uint64_t tx_frames = 0;       ///< frames handed to the TX FIFO
  std::uint64_t tx_fifo_full = 0;    ///< pumps that stopped on a full TX FIFO (frames stayed queued)
  std::uint64_t tx_invalid = 0;      ///< frames dropped: too long for their format, or FD on a classic controller
  std::uint64_t rx_frames = 0;       ///< frames taken from RX FIFO 0
  std::uint64_t rx_lost = 0;         ///< RX FIFO 0 overflows (IR.RF0L)
  std::uint64_t bus_off = 0;         ///< bus-off events recovered from
};

enum class FdcanStatus : std::uint8_t { Ok = 0, InitNotEntered, InitNotLeft };

enum class SendResult : std::uint8_t { Sent, Full, Invalid };

template <Register R>
class Fdcan {
 public:
  void attach(FdcanRegs<R>* can, FdcanCcuRegs<R>* ccu, CanMsgRam<R>* ram) {
    can_ = can;
    ccu_ = ccu;
    ram_ = ram;
  }

  /// Configure and start (FDCAN clock on, pins configured before).
  FdcanStatus init(const FdcanConfig& cfg, std::uint32_t polls) {
    fd_ = cfg.fd;
    FdcanRegs<R>& c = *can_;
    modify(c.CCCR, 0, fdcan::kCccrInit);
    if (!wait_for(c.CCCR, fdcan::kCccrInit, fdcan::kCccrInit, polls)) return FdcanStatus::InitNotEntered;
    c.CCCR.write(fdcan::kCccrInit | fdcan::kCccrCce);  // configuration change; every other mode bit cleared
    ccu_->CCFG.write(fdcan::kCcfgBcc);                  // kernel clock straight to the core, divider 1
    c.NBTP.write(nbtp_value(cfg.nominal));
    if (cfg.fd) {
      c.DBTP.write(dbtp_value(cfg.data));
      c.TDCR.write((cfg.data.prescaler * (1 + cfg.data.seg1)) << fdcan::kTdcrTdcoShift);  // offset = sample point
    }
    for (std::uint32_t w = 0; w < canram::kEnd / 4; ++w) ram_->word[w].write(0);
    ram_->word[canram::kStdFilter / 4].write(fdcan::kSfeRangeToFifo0 | (fw::can::kIdCommandRangeFirst << 16) |
                                             fw::can::kIdCommandRangeLast);
    c.SIDFC.write(canram::kStdFilter | (1U << fdcan::kListSizeShift));
    c.XIDFC.write(0);  // no extended filters
    c.XIDAM.write(0x1FFF'FFFFU);
    c.GFC.write(fdcan::kGfcAnfsReject | fdcan::kGfcAnfeReject);  // remote frames filtered like data frames
    c.RXF0C.write(canram::kRxFifo0 | (canram::kRxFifo0Elements << fdcan::kFifoSizeShift));  // blocking mode
    c.RXF1C.write(0);
    c.RXBC.write(0);
    c.RXESC.write(fdcan::kEsc64Bytes | (fdcan::kEsc64Bytes << 4) | (fdcan::kEsc64Bytes << 8));
    c.TXBC.write(canram::kTxFifo | (canram::kTxFifoElements << fdcan::kTxbcTfqsShift));  // FIFO mode, no dedicated buffers
    c.TXESC.write(fdcan::kEsc64Bytes);
    c.TXEFC.write(0);
    c.IE.write(0);
    c.ILE.write(0);
    c.IR.write(0xFFFF'FFFFU);
    const std::uint32_t mode = cfg.fd ? (fdcan::kCccrFdoe | fdcan::kCccrBrse) : 0U;
    c.CCCR.write(fdcan::kCccrInit | fdcan::kCccrCce | mode);
    c.CCCR.write(mode);  // leave INIT: integrates after 11 recessive bits (CCE clears by itself)
    if (!wait_for(c.CCCR, fdcan::kCccrInit, 0, polls)) return FdcanStatus::InitNotLeft;
    return FdcanStatus::Ok;
  }

  /// Put one frame into the TX FIFO.
  SendResult send(const fw::can::Frame& f) {
    using namespace fw::can;
    const bool fd = (f.flags & kFlagFd) != 0;
    if (f.len > (fd ? 64U : 8U) || (fd && !fd_)) {
      ++c_.tx_invalid;
      return SendResult::Invalid;
    }
    FdcanRegs<R>& c = *can_;
    const std::uint32_t fqs = c.TXFQS.read();
    if (fqs & fdcan::kTxfqsFull) return SendResult::Full;
    const std::uint32_t put = (fqs >> fdcan::kTxfqsPutShift) & fdcan::kTxfqsIndexMask;
    const std::uint32_t w0 = (canram::kTxFifo + put * canram::kElementBytes) / 4;
    const std::uint32_t t0 = (f.flags & kFlagEff) ? (fdcan::kT0Xtd | (f.id & 0x1FFF'FFFFU))
                                                   : ((f.id & 0x7FFU) << fdcan::kT0StdIdShift);
    const std::uint32_t dlc = can_dlc(f.len);
    ram_->word[w0].write(t0 | ((f.flags & kFlagRtr) ? fdcan::kT0Rtr : 0U));
    ram_->word[w0 + 1].write((dlc << fdcan::kT1DlcShift) | (fd ? fdcan::kT1Fdf : 0U) |
                             ((fd && (f.flags & kFlagBrs)) ? fdcan::kT1Brs : 0U));
    const std::uint32_t bytes = can_dlc_bytes(dlc, fd);
    for (std::uint32_t i = 0; i < bytes; i += 4) {
      std::uint32_t word = 0;
      for (std::uint32_t k = 0; k < 4; ++k) {
        const std::uint32_t at = i + k;
        const std::uint32_t b = at < f.len ? f.data[at] : 0U;  // FD padding bytes are zero
        word |= b << (8U * k);
      }
      ram_->word[w0 + 2 + i / 4].write(word);
    }
    c.TXBAR.write(1U << put);
    ++c_.tx_frames;
    return SendResult::Sent;
  }

  /// Take one frame from RX FIFO 0.
  bool receive(fw::can::Frame& f) {
    using namespace fw::can;
    FdcanRegs<R>& c = *can_;
    const std::uint32_t s = c.RXF0S.read();
    if ((s & fdcan::kRxf0sFillMask) == 0) return false;
    const std::uint32_t get = (s >> fdcan::kRxf0sGetShift) & fdcan::kRxf0sIndexMask;
    const std::uint32_t w0 = (canram::kRxFifo0 + get * canram::kElementBytes) / 4;
    const std::uint32_t r0 = ram_->word[w0].read();
    const std::uint32_t r1 = ram_->word[w0 + 1].read();
    f = Frame{};
    const bool xtd = (r0 & fdcan::kT0Xtd) != 0;
    f.id = xtd ? (r0 & 0x1FFF'FFFFU) : ((r0 >> fdcan::kT0StdIdShift) & 0x7FFU);
    const bool fd = (r1 & fdcan::kT1Fdf) != 0;
    std::uint8_t flags = 0;
    if (xtd) flags |= kFlagEff;
    if (r0 & fdcan::kT0Rtr) flags |= kFlagRtr;
    if (fd) flags |= kFlagFd;
    if (r1 & fdcan::kT1Brs) flags |= kFlagBrs;
    f.flags = flags;
    const std::uint32_t dlc = (r1 >> fdcan::kT1DlcShift) & 0xFU;
    f.len = static_cast<std::uint8_t>((r0 & fdcan::kT0Rtr) ? 0U : can_dlc_bytes(dlc, fd));
    for (std::uint32_t i = 0; i < f.len; i += 4) {
      const std::uint32_t word = ram_->word[w0 + 2 + i / 4].read();
      for (std::uint32_t k = 0; k < 4 && i + k < f.len; ++k) f.data[i + k] = static_cast<std::uint8_t>(word >> (8U * k));
    }
    c.RXF0A.write(get);
    ++c_.rx_frames;
    return true;
  }

  /// Move queued frames to the TX FIFO until it is full or the queue empty.
  std::uint32_t pump_tx(fw::can::TxQueue& q) {
    std::uint32_t n = 0;
    fw::can::Frame f;
    while (fw::can::tx_peek(q, f)) {
      const SendResult r = send(f);
      if (r == SendResult::Full) {
        ++c_.tx_fifo_full;
        break;
      }
      fw::can::tx_pop(q);  // sent, or invalid (counted): either way not retried
      if (r == SendResult::Sent) ++n;
    }
    return n;
  }

  /// Hand every received frame to the node (between blocks); returns how many.
  std::uint32_t pump_rx(fw::can::NodeState& node) {
    FdcanRegs<R>& c = *can_;
    if (c.IR.read() & fdcan::kIrRf0l) {
      ++c_.rx_lost;
      c.IR.write(fdcan::kIrRf0l);
    }
    std::uint32_t n = 0;
    fw::can::Frame f;
    while (n < canram::kRxFifo0Elements && receive(f)) {
      fw::can::node_on_frame(node, f);
      ++n;
    }
    return n;
  }

  /// Bus-off puts the controller into INIT; leaving INIT starts the
  /// recovery (128 x 11 recessive bits). Reported in the node status.
  /// Also restarts a controller left in INIT for any other reason (then
  /// without counting a bus-off).
  bool check_bus(fw::can::NodeState& node) {
    FdcanRegs<R>& c = *can_;
    const bool bus_off = (c.PSR.read() & fdcan::kPsrBo) != 0;
    if (!bus_off && !(c.CCCR.read() & fdcan::kCccrInit)) return false;
    if (bus_off) {
      ++c_.bus_off;
      node.bus_recovered = true;
      c.IR.write(fdcan::kIrBo);
    }
    modify(c.CCCR, fdcan::kCccrInit | fdcan::kCccrCce, 0);
    return true;
  }

  const FdcanCounters& counters() const { return c_; }

 private:
  FdcanRegs<R>* can_ = nullptr;
  FdcanCcuRegs<R>* ccu_ = nullptr;
  CanMsgRam<R>* ram_ = nullptr;
  bool fd_ = false;
  FdcanCounters c_{};
};

}  // namespace rlg::stm32h7
