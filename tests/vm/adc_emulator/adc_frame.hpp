// Device side of hal/adc-wire-protocol.md: opcodes, registers and the block
// frame as the emulated front end puts it on MISO. The host-side decoder is
// hal/linux's; this encoder is kept apart on purpose (the VM test checks one
// against the other, and test_adc_emulator pins this one to the document).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace rlg::vm {

/// First MOSI byte of a transaction.
enum class Opcode : std::uint8_t { kWriteRegister = 0x02, kReadRegister = 0x03, kReadBlock = 0x0B };

/// Register addresses (all registers are 16 bit).
enum class Register : std::uint8_t {
  kId = 0x00,         ///< r, 0x524C ("RL")
  kCtrl = 0x01,       ///< r/w, bit 0 RUN, bit 1 FIFO_RESET (self-clearing)
  kWatermark = 0x02,  ///< r/w, pairs per block, 16..1016
  kBits = 0x03,       ///< r, ADC resolution in bits
  kRateKhz = 0x04,    ///< r, sample rate in kHz
  kOverruns = 0x05,   ///< r, FIFO overruns since FIFO_RESET, saturating
  kFifoDepth = 0x06,  ///< r, blocks the FIFO holds at the current WATERMARK (0: unknown, the paced mode)
};

inline constexpr std::uint16_t kIdValue = 0x524C;
inline constexpr std::uint16_t kCtrlRun = 0x0001;
inline constexpr std::uint16_t kCtrlFifoReset = 0x0002;
inline constexpr std::uint16_t kWatermarkMin = 16;
inline constexpr std::uint16_t kWatermarkMax = 1016;
inline constexpr std::uint16_t kWatermarkReset = 512;

inline constexpr std::uint8_t kMagic0 = 0xA5;
inline constexpr std::uint8_t kMagic1 = 0x5A;
inline constexpr std::uint8_t kFrameVersion = 1;
inline constexpr std::uint8_t kFlagOverrun = 0x01;     ///< blocks were lost before this one
inline constexpr std::uint8_t kFlagClip = 0x02;        ///< a code in this block hit a rail
inline constexpr std::uint8_t kFlagNotRunning = 0x04;  ///< no data: header only
inline constexpr std::size_t kHeaderBytes = 16;
inline constexpr std::size_t kCrcBytes = 2;

/// Bytes of a frame holding `pairs` sample pairs: 16 + 4 N + 2.
constexpr std::size_t frame_bytes(std::size_t pairs) { return kHeaderBytes + 4 * pairs + kCrcBytes; }

/// CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no
/// reflection, no final xor ("123456789" -> 0x29B1).
constexpr std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0xFFFF;
  for (const std::uint8_t b : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ (b << 8));
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021) : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

/// The header fields of one frame (offsets 3..13 of the document's table).
struct FrameHeader {
  std::uint8_t flags = 0;
  std::uint32_t frame_counter = 0;  ///< number of this block since FIFO_RESET, lost ones included (wraps)
  std::uint32_t sample_index = 0;   ///< stream index of the block's first pair, low 32 bits (wraps)
};

inline void put_be16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
inline void put_be32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}

/// Encode one frame: header, `interleaved.size() / 2` pairs (ch1, ch2 as
/// big-endian two's complement int16) and the CRC over everything before it.
inline std::vector<std::uint8_t> encode_frame(const FrameHeader& h, std::span<const std::int16_t> interleaved) {
  const std::size_t pairs = interleaved.size() / 2;
  std::vector<std::uint8_t> f(frame_bytes(pairs));
  f[0] = kMagic0;
  f[1] = kMagic1;
  f[2] = kFrameVersion;
  f[3] = h.flags;
  put_be32(&f[4], h.frame_counter);
  put_be32(&f[8], h.sample_index);
  put_be16(&f[12], static_cast<std::uint16_t>(pairs));
  put_be16(&f[14], 0);
  for (std::size_t i = 0; i < 2 * pairs; ++i) put_be16(&f[kHeaderBytes + 2 * i], static_cast<std::uint16_t>(interleaved[i]));
  const std::size_t body = kHeaderBytes + 4 * pairs;
  put_be16(&f[body], crc16_ccitt_false(std::span<const std::uint8_t>(f.data(), body)));
  return f;
}

}  // namespace rlg::vm
