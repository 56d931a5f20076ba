// Stage 7 of Fig. 1: the output record, one per output period.
#pragma once

#include <cstdint>

namespace rlg::fw {

struct OutputRecord {
  std::uint32_t sequence;     ///< 0, 1, 2, ... with no gaps
  std::uint64_t end_sample;   ///< sample index at the end of the period
  std::int64_t x_q24;         ///< X: dither-free angle increment, counts (1/4 fringe), Q.24
  std::int64_t y_q16;         ///< Y: increment of acc1 over the period, samples, Q.16
  std::int64_t z_q16;         ///< Z: increment of acc2, samples, Q.16
  std::int64_t g_q24;         ///< G = X - a Y - b Z (eq. 6), counts Q.24; = X without a calibration
  std::uint32_t status;       ///< status_bits
  std::uint32_t crossings;    ///< crossings analysed in the period
};

/// Receives records; called from process() (no allocation, no exceptions).
using RecordCallback = void (*)(void* context, const OutputRecord& record);

}  // namespace rlg::fw
