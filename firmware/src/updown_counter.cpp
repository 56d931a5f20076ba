#include "rlg/fw/updown_counter.hpp"

#if defined(__ARM_FEATURE_DSP)
#include <arm_acle.h>
#endif

namespace rlg::fw {

namespace {

/// kCounterStep and kCounterSkip in one table: (step << 8) | skip, read as
/// int16 (count += e >> 8, skips += e & 0xFF).
constexpr std::int16_t step_skip(int i) { return static_cast<std::int16_t>(kCounterStep[i] * 256 + kCounterSkip[i]); }
constexpr std::int16_t kStepSkip[16] = {step_skip(0),  step_skip(1),  step_skip(2),  step_skip(3),
                                        step_skip(4),  step_skip(5),  step_skip(6),  step_skip(7),
                                        step_skip(8),  step_skip(9),  step_skip(10), step_skip(11),
                                        step_skip(12), step_skip(13), step_skip(14), step_skip(15)};

/// Count `len` pairs from `in` and store them with their counts at `out`
/// (contiguous ring entries). The sign code of a pair: bit 1 = ch1 < thr1,
/// bit 0 = ch2 < thr2 (counter_code()).
}  // namespace

namespace detail {

void count_run(CountRun& r, const std::int16_t* in, RingEntry* out, std::uint32_t len, CounterThresholds thr,
               ChannelRange& range) {
  std::uint32_t count = r.count, prev = r.prev & 3U, skips = r.skips;
  // One pair: its sign code from the packed word w (ch1 low, ch2 high), the
  // step and skip from (previous code << 2) | code, the ring entry.
#if defined(__ARM_FEATURE_DSP)
  const std::uint32_t t = static_cast<std::uint16_t>(thr.thr1) |
                          (static_cast<std::uint32_t>(static_cast<std::uint16_t>(thr.thr2)) << 16);
  std::uint32_t lo = r.lo, hi = r.hi;
  const auto code_of = [t](std::uint32_t w) {
    const auto d = static_cast<std::uint32_t>(__qsub16(static_cast<int16x2_t>(w), static_cast<int16x2_t>(t)));
    return ((d >> 14) & 2U) | (d >> 31);
  };
  const auto track = [&lo, &hi](std::uint32_t w) {
    (void)__ssub16(static_cast<int16x2_t>(w), static_cast<int16x2_t>(lo));
    lo = __sel(lo, w);
    (void)__ssub16(static_cast<int16x2_t>(w), static_cast<int16x2_t>(hi));
    hi = __sel(w, hi);
  };
  (void)range;
#else
  const std::int32_t t1 = thr.thr1, t2 = thr.thr2;
  const auto code_of = [t1, t2](std::uint32_t w) {
    const std::int32_t x = static_cast<std::int16_t>(w & 0xFFFFU);
    const std::int32_t y = static_cast<std::int16_t>(w >> 16);
    return (static_cast<std::uint32_t>(x - t1) >> 31 << 1) | (static_cast<std::uint32_t>(y - t2) >> 31);
  };
  // The ranges in a separate pass (channel_range_block()), which vectorises.
  const auto track = [](std::uint32_t) {};
#endif
  const auto step = [&count, &skips](std::uint32_t idx) {
    const std::int32_t e = kStepSkip[idx];
    count += static_cast<std::uint32_t>(e >> 8);
    skips += static_cast<std::uint32_t>(e & 0xFF);
  };
  const auto store = [](RingEntry* o, std::uint32_t w, std::uint32_t c) {
    const std::uint64_t v = w | (static_cast<std::uint64_t>(c) << 32);  // the entry's layout, little-endian
    __builtin_memcpy(o, &v, 8);
  };
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the packed pair has ch1 in its low half");
  std::uint32_t i = 0;
  // Two pairs per iteration: the second code indexes with the first directly.
#pragma GCC unroll 4
  for (; i + 2 <= len; i += 2) {
    std::uint32_t w0, w1;
    __builtin_memcpy(&w0, in + 2 * i, 4);
    __builtin_memcpy(&w1, in + 2 * i + 2, 4);
    const std::uint32_t k0 = code_of(w0);
    const std::uint32_t k1 = code_of(w1);
    track(w0);
    track(w1);
    step((prev << 2) | k0);
    store(out + i, w0, count);
    step((k0 << 2) | k1);
    store(out + i + 1, w1, count);
    prev = k1;
  }
  if (i < len) {
    std::uint32_t w0;
    __builtin_memcpy(&w0, in + 2 * i, 4);
    const std::uint32_t k0 = code_of(w0);
    track(w0);
    step((prev << 2) | k0);
    store(out + i, w0, count);
    prev = k0;
  }
#if defined(__ARM_FEATURE_DSP)
  r.lo = lo;
  r.hi = hi;
#else
  channel_range_block(in, len, range);
#endif
  r.count = count;
  r.prev = prev;
  r.skips = skips;
}

}  // namespace detail

void updown_counter_init(UpDownCounterState& st) { st = UpDownCounterState{}; }

void updown_counter_block_ref(UpDownCounterState& st, CounterThresholds thr, const std::int16_t* in,
                              std::uint32_t pairs, std::uint64_t first, RingEntry* ring, ChannelRange& range) {
  channel_range_reset(range);
  std::uint32_t prev_quadrant = code_quadrant(st.prev_code);
  for (std::uint32_t i = 0; i < pairs; ++i) {
    const std::int16_t ch1 = in[2 * i], ch2 = in[2 * i + 1];
    const std::uint32_t code = counter_code(ch1, ch2, thr.thr1, thr.thr2);
    const std::uint32_t quadrant = code_quadrant(code);
    bool skip = false;
    st.count_x4 += counter_step(prev_quadrant, quadrant, skip);
    st.skips += skip ? 1U : 0U;
    prev_quadrant = quadrant;
    st.prev_code = code;
    ring[(first + i) & kRingMask] = RingEntry{ch1, ch2, static_cast<std::int32_t>(static_cast<std::uint32_t>(st.count_x4))};
  }
  channel_range_ref(in, pairs, range);
}

void updown_counter_find_skips(const RingEntry* ring, std::uint64_t first, std::uint32_t pairs, CounterThresholds thr,
                               std::uint32_t prev_code, std::uint64_t& first_skip, std::uint64_t& last_skip) {
  first_skip = first + pairs;
  last_skip = first;
  std::uint32_t prev = prev_code & 3U;
  for (std::uint32_t i = 0; i < pairs; ++i) {
    const RingEntry& e = ring[(first + i) & kRingMask];
    const std::uint32_t code = counter_code(e.ch1, e.ch2, thr.thr1, thr.thr2);
    if (kCounterSkip[(prev << 2) | code] != 0) {
      if (first_skip > first + i) first_skip = first + i;
      last_skip = first + i;
    }
    prev = code;
  }
}

}  // namespace rlg::fw
