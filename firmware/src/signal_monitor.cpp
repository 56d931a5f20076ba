#include "rlg/fw/signal_monitor.hpp"


namespace rlg::fw {

void channel_range_block(const std::int16_t* in, std::uint32_t pairs, ChannelRange& r) {
  constexpr std::uint32_t kLanes = 16;
  std::int16_t lo[kLanes], hi[kLanes];
  for (std::uint32_t j = 0; j < kLanes; ++j) {
    lo[j] = static_cast<std::int16_t>(j % 2 == 0 ? r.lo1 : r.lo2);
    hi[j] = static_cast<std::int16_t>(j % 2 == 0 ? r.hi1 : r.hi2);
  }
  const std::uint32_t n = 2 * pairs;
  std::uint32_t i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (std::uint32_t j = 0; j < kLanes; ++j) {
      lo[j] = in[i + j] < lo[j] ? in[i + j] : lo[j];
      hi[j] = in[i + j] > hi[j] ? in[i + j] : hi[j];
    }
  }
  for (; i < n; ++i) {
    const std::uint32_t j = i % 2;  // i - (multiple of 16) has the parity of i
    lo[j] = in[i] < lo[j] ? in[i] : lo[j];
    hi[j] = in[i] > hi[j] ? in[i] : hi[j];
  }
  for (std::uint32_t j = 0; j < kLanes; j += 2) {
    r.lo1 = lo[j] < r.lo1 ? lo[j] : r.lo1;
    r.hi1 = hi[j] > r.hi1 ? hi[j] : r.hi1;
    r.lo2 = lo[j + 1] < r.lo2 ? lo[j + 1] : r.lo2;
    r.hi2 = hi[j + 1] > r.hi2 ? hi[j + 1] : r.hi2;
  }
}

void channel_range_ref(const std::int16_t* in, std::uint32_t pairs, ChannelRange& r) {
  for (std::uint32_t i = 0; i < pairs; ++i) {
    const std::int32_t a = in[2 * i], b = in[2 * i + 1];
    if (a < r.lo1) r.lo1 = a;
    if (a > r.hi1) r.hi1 = a;
    if (b < r.lo2) r.lo2 = b;
    if (b > r.hi2) r.hi2 = b;
  }
}

void signal_monitor_init(SignalMonitorState& st, std::int32_t code_min, std::int32_t code_max,
                         std::int32_t loss_threshold_codes, std::uint32_t half_period_samples) {
  st = SignalMonitorState{};
  st.code_min = code_min;
  st.code_max = code_max;
  st.min_range_codes = 2 * loss_threshold_codes;
  st.span_frames = (half_period_samples + kFrameSamples - 1) / kFrameSamples;
  channel_range_reset(st.span);
}

void signal_monitor_find_clip(const SignalMonitorState& st, const RingEntry* ring, std::uint64_t first,
                              std::uint32_t pairs, std::uint64_t& first_clip, std::uint64_t& last_clip) {
  first_clip = first + pairs;
  last_clip = first;
  for (std::uint32_t i = 0; i < pairs; ++i) {
    const RingEntry& e = ring[(first + i) & kRingMask];
    if (e.ch1 <= st.code_min || e.ch2 <= st.code_min || e.ch1 >= st.code_max || e.ch2 >= st.code_max) {
      if (first_clip > first + i) first_clip = first + i;
      last_clip = first + i;
    }
  }
}

}  // namespace rlg::fw
