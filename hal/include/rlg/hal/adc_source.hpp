// The firmware's view of its ADC: blocks of interleaved sample pairs, each
// stamped with the stream index of its first sample. Bindings are chosen at
// build time (a concept, no virtual calls): hal/sim (the simulator,
// in-process), hal/replay (a capture file), and the board bindings.
#pragma once

#include <concepts>
#include <cstdint>
#include <span>

namespace rlg::hal {

/// One read: `pairs` sample pairs were written, the first being sample
/// `first_sample` of the stream; `end` once the source has no more.
struct AdcRead {
  std::uint32_t pairs = 0;
  std::uint64_t first_sample = 0;
  bool end = false;
};

template <typename T>
concept AdcSource = requires(T& s, std::span<std::int16_t> interleaved) {
  { s.read(interleaved) } -> std::same_as<AdcRead>;
  { s.sample_rate_hz() } -> std::convertible_to<double>;
  { s.bits() } -> std::convertible_to<int>;
  { s.total_pairs() } -> std::convertible_to<std::int64_t>;  ///< -1 when unknown (live)
};

}  // namespace rlg::hal
