// The sample history the stages share: every ADC sample pair with the low 32
// bits of its x4 count, in a power-of-two ring indexed by the sample's
// stream index. The up/down counter writes it (updown_counter_block); the
// front end and the crossing analysis read windows from it around each
// turnaround.
#pragma once

#include <cstdint>

namespace rlg::fw {

inline constexpr std::uint32_t kMaxBlockSamples = 1024;  ///< sample pairs per pipeline_process() call
inline constexpr std::uint32_t kRingSamples = 4096;      ///< history kept for crossing windows (power of 2)
inline constexpr std::uint32_t kRingMask = kRingSamples - 1;
static_assert((kRingSamples & kRingMask) == 0, "the ring length must be a power of 2");
/// The pipeline's unit of block-level work: the stream's samples fall into
/// frames [k F, (k + 1) F), and the work that judges many samples at once
/// (the signal monitor's spans, the front end's solves, the crossing
/// analyses, the watchdog, the output instants) runs at the end of each
/// frame, whatever blocks the ADC delivered them in. The same samples then
/// give the same records, status words included, for any block partition.
/// 512: the STM32H7 port's DMA block, half the host's.
inline constexpr std::uint32_t kFrameSamples = 512;
static_assert((kMaxBlockSamples & (kMaxBlockSamples - 1)) == 0 && kMaxBlockSamples % kFrameSamples == 0 && kFrameSamples % 4 == 0,
              "frames tile the longest block (a power of 2); the trigger's every-4th samples stay on the frame grid");

/// One history entry: the raw codes and the low 32 bits of the x4 count.
/// 8 bytes, little-endian layout (ch1 in the low half of the first word): the
/// counter's kernel stores a pair and its count with one 64-bit write.
struct RingEntry {
  std::int16_t ch1;
  std::int16_t ch2;
  std::int32_t count_lo;
};
static_assert(sizeof(RingEntry) == 8, "ring entry: ch1, ch2, count_lo");

/// The full count of an entry from its low 32 bits and a count `near` it
/// (within +-2^31 counts: the whole ring spans a few thousand).
inline std::int64_t ring_full_count(std::int32_t count_lo, std::int64_t near) {
  return near + static_cast<std::int32_t>(static_cast<std::uint32_t>(count_lo) - static_cast<std::uint32_t>(near));
}

}  // namespace rlg::fw
