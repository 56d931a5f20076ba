// The ADC/FIFO wire protocol of hal/adc-wire-protocol.md, host side, for
// every board binding (hal/linux over spidev, hal/stm32h7 over SPI + DMA):
// the register transactions, the block frame (big-endian header, pairs,
// CRC-16/CCITT-FALSE) and its checks, as pure functions on byte buffers.
//
// Portable: no heap, no exceptions, no OS or device headers; built for the
// host (library rlg_hal_adc_wire, hal/adc_wire/) and in the Cortex-M cross
// build. The decode is the fast one the STM32H7 image needs (one pass over
// the pairs feeding a slicing-by-4 CRC and the byte swap; ~13,500 Cortex-M4
// instructions for a 512-pair frame); the code-range check the Linux
// binding asks for is a second, optional pass.
//
// The frame encoder here is the bindings' own (tests, fakes). The VM
// emulator's encoder (tests/vm/adc_emulator/adc_frame.hpp) is written apart
// on purpose: it is the independent oracle that
// tests/vm/test_adc_frame_crosscheck.cpp compares this module against.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace rlg::hal::wire {

// ---- transactions (one CS# assertion each; the first byte is the opcode) ----
inline constexpr std::uint8_t kOpWrite = 0x02;      ///< 0x02 addr value_hi value_lo
inline constexpr std::uint8_t kOpRead = 0x03;       ///< 0x03 addr 0 0 -> MISO bytes 2-3
inline constexpr std::uint8_t kOpReadBlock = 0x0B;  ///< then 16 + 4 N + 2 dummy bytes

// ---- registers ----
inline constexpr std::uint8_t kRegId = 0x00;
inline constexpr std::uint8_t kRegCtrl = 0x01;
inline constexpr std::uint8_t kRegWatermark = 0x02;
inline constexpr std::uint8_t kRegBits = 0x03;
inline constexpr std::uint8_t kRegRateKhz = 0x04;
inline constexpr std::uint8_t kRegOverruns = 0x05;
/// Read-only: whole blocks of the current WATERMARK the FIFO holds before it
/// overflows (a FIFO of P pairs: floor(P / WATERMARK)); 0 from a front end
/// that predates the register (unknown addresses read 0): depth unknown.
inline constexpr std::uint8_t kRegFifoDepth = 0x06;

/// The smallest FIFO_DEPTH, in blocks of `watermark` pairs at
/// `sample_rate_hz`, that bridges `bridge_us` of the host not reading: one
/// block when DRDY rises, plus every block that closes before the host
/// starts reading, 1 + ceil(bridge / block period) (hal/adc-wire-protocol.md,
/// "FIFO depth"; the bridge holds the margin of 2 on the host's worst delay).
constexpr std::uint32_t min_fifo_blocks(std::uint64_t bridge_us, std::uint32_t sample_rate_hz, std::uint32_t watermark) {
  if (sample_rate_hz == 0 || watermark == 0) return 0;
  const std::uint64_t num = bridge_us * sample_rate_hz;  // us * Hz
  const std::uint64_t den = 1'000'000ULL * watermark;
  return static_cast<std::uint32_t>(1 + (num + den - 1) / den);
}

inline constexpr std::uint16_t kIdValue = 0x524C;  ///< "RL"
inline constexpr std::uint16_t kCtrlRun = 1U << 0;
inline constexpr std::uint16_t kCtrlFifoReset = 1U << 1;  ///< self-clearing
inline constexpr std::uint16_t kWatermarkMin = 16;        ///< pairs per block
inline constexpr std::uint16_t kWatermarkMax = 1016;      ///< a block fits one 4,096-byte spidev message

// ---- block frame ----
inline constexpr std::uint8_t kMagic0 = 0xA5;
inline constexpr std::uint8_t kMagic1 = 0x5A;
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::uint8_t kFlagOverrun = 1U << 0;     ///< blocks were lost before this one
inline constexpr std::uint8_t kFlagClip = 1U << 1;        ///< a code hit a rail
inline constexpr std::uint8_t kFlagNotRunning = 1U << 2;  ///< no data: the frame is all header

inline constexpr std::size_t kHeaderBytes = 16;
inline constexpr std::size_t kCrcBytes = 2;
/// Frame bytes for a block of `pairs` pairs (header, 4 bytes a pair, CRC):
/// 2,066 for 512 pairs.
constexpr std::size_t frame_bytes(std::uint32_t pairs) { return kHeaderBytes + 4U * std::size_t{pairs} + kCrcBytes; }

/// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, not reflected, no xor-out
/// (check value 0x29B1 for "123456789"). Pass a previous result as `crc` to
/// continue over a further piece.
std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0xFFFF);

/// The 4 MOSI bytes of a register write / read transaction.
void encode_register_write(std::uint8_t addr, std::uint16_t value, std::uint8_t out[4]);
void encode_register_read(std::uint8_t addr, std::uint8_t out[4]);
/// The value of a register read from its 4 MISO bytes (big-endian, bytes 2-3).
constexpr std::uint16_t decode_register_read(const std::uint8_t miso[4]) {
  return static_cast<std::uint16_t>((miso[2] << 8) | miso[3]);
}

enum class FrameError : std::uint8_t {
  None = 0,
  TooShort,        ///< fewer bytes than a header and a CRC
  BadMagic,
  BadVersion,
  TooLong,         ///< N says more pairs than the bytes read hold, or than the sample buffer holds
  BadCrc,
  CodeOutOfRange,  ///< a code outside the checked bits (CRC correct: a front-end mismatch)
};
/// One line saying what was wrong, for logs ("CRC-16 mismatch", ...).
const char* frame_error_text(FrameError e);

struct FrameHeader {
  std::uint8_t flags = 0;           ///< kFlag*
  std::uint32_t frame_counter = 0;  ///< blocks closed since FIFO_RESET, lost ones included (wraps)
  std::uint32_t sample_index = 0;   ///< first pair's index since FIFO_RESET, low 32 bits (wraps)
  std::uint32_t pairs = 0;          ///< N
};

struct DecodedFrame {
  FrameError error = FrameError::None;
  FrameHeader header{};           ///< filled as far as the bytes go, also on error
  std::size_t first_bad_code = 0; ///< CodeOutOfRange: index in `interleaved` of the first bad code
};

/// `check_bits` of decode_frame(): no code-range check (the STM32H7 path).
inline constexpr int kNoCodeCheck = 0;

/// Decode the frame at the start of `bytes` (what was clocked in after the
/// READ_BLOCK opcode; bytes past the CRC are ignored). The N pairs go to
/// `interleaved` as ch1, ch2, ... (two's-complement codes); it must hold
/// 2 N values, else TooLong.
///
/// With 1 <= check_bits <= 15 every code is also checked against
/// [-2^(check_bits-1), 2^(check_bits-1) - 1] once the CRC has matched
/// (CodeOutOfRange, first_bad_code); any other value (kNoCodeCheck, or 16:
/// every int16 is a 16-bit code) checks nothing.
///
/// @warning `interleaved` is written before the CRC is known: its contents
///          are the block only when the result is None.
DecodedFrame decode_frame(std::span<const std::uint8_t> bytes, int check_bits, std::span<std::int16_t> interleaved);

/// Device side (tests, fakes): write the frame of `h` and its 2 h.pairs
/// values from `interleaved` into `out`; returns the bytes written,
/// frame_bytes(h.pairs), or 0 when `out` or `interleaved` is too short or
/// h.pairs does not fit the 16-bit N field.
std::size_t encode_frame(const FrameHeader& h, std::span<const std::int16_t> interleaved, std::span<std::uint8_t> out);

}  // namespace rlg::hal::wire
