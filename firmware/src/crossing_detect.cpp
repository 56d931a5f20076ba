#include "rlg/fw/crossing_detect.hpp"


namespace rlg::fw {

namespace {

/// The dither frequency check on a firing whose extreme is at (the low 32
/// bits of) sample `extreme`: the whole period since the firing before the
/// last one counts against the frequency when it lies outside the 5 % band
/// and within 1/16 of the period before it (a dither is regular: the
/// turnarounds noise makes are not, and never add up to a wrong
/// frequency). (The first two firings judge periods from sample 0: at most
/// two bits of the first history, which cannot make 12.) A few
/// instructions, once per turnaround.
inline void frequency_check(CrossingDetectState& st, std::uint32_t extreme) {
  const std::uint32_t period = extreme - st.extreme_prev2;
  st.extreme_prev2 = st.extreme_prev;
  st.extreme_prev = extreme;
  const std::uint32_t last = st.period_last;
  st.period_last = period;
  const std::uint32_t change = period > last ? period - last : last - period;
  const std::uint32_t off = period - st.period_lo > st.period_span && change <= last >> 4 ? 1U : 0U;
  const std::uint32_t h = (st.period_history << 1) | off;
  st.period_history = h;
  st.periods_off += off - ((h >> CrossingDetectState::kPeriodHistory) & 1U);  // the bit that left the window
  st.frequency_off = st.periods_off >= CrossingDetectState::kPeriodsOff;
}

/// A confirmed turnaround at sample n (count `count`): queue its window.
[[gnu::always_inline]] inline void on_fire(CrossingDetectState& st, std::uint64_t n, std::int64_t count, int fired) {
  st.last_fire_sample = n;
  st.count_at_last_fire = count;
  if (st.n_pending < CrossingDetectState::kMaxPending) {
    st.pending[st.n_pending++] = PendingWindow{st.trigger.reported_sample, fired > 0 ? -1 : +1};
  }
  frequency_check(st, static_cast<std::uint32_t>(st.trigger.reported_sample));
}

/// trigger_update() on every 4th sample from block offset i on, while the
/// direction is Dir (+1 rising, -1 falling), in 32-bit arithmetic, with the
/// extreme's samples kept as ring pointers until the end. Returns the offset
/// after the last sample fed (after a firing, the next one; else past the
/// block).
template <int Dir>
std::uint32_t trigger_run(CrossingDetectState& st, const RingEntry* const ring, std::uint32_t idx0, std::uint32_t i,
                          std::uint32_t pairs, std::uint64_t first, std::int64_t c0, std::uint32_t c0lo) {
  TurnaroundTriggerState& t = st.trigger;
  auto ext = static_cast<std::uint32_t>(t.extreme);
  const std::int32_t hyst = t.hysteresis;
  const RingEntry* ext_first = nullptr;  // null: unchanged in this block
  const RingEntry* ext_last = nullptr;
  // Block offset of a pointer into the ring (runs wrap at most once).
  const auto offset_of = [ring, idx0](const RingEntry* e) {
    return (static_cast<std::uint32_t>(e - ring) - idx0) & kRingMask;
  };
  while (i < pairs) {
    const std::uint32_t r = (idx0 + i) & kRingMask;
    const std::uint32_t n_run = (pairs - i + 3) / 4;          // samples left to feed
    const std::uint32_t n_ring = (kRingSamples - r + 3) / 4;  // before the ring wraps
    const RingEntry* e = ring + r;
    const RingEntry* const stop = e + 4 * (n_run < n_ring ? n_run : n_ring);
    for (; e != stop; e += 4) {
      const auto c = static_cast<std::uint32_t>(e->count_lo);
      const auto diff = static_cast<std::int32_t>(c - ext);  // count - extreme
      if (Dir > 0 ? diff > 0 : diff < 0) {
        ext = c;
        ext_first = ext_last = e;
      } else if (diff == 0) {
        ext_last = e;
      } else if (Dir > 0 ? diff < -hyst : diff > hyst) {
        const std::uint64_t n = first + offset_of(e);
        const std::int64_t count = c0 + static_cast<std::int32_t>(c - c0lo);
        const std::uint64_t ef = ext_first != nullptr ? first + offset_of(ext_first) : t.extreme_sample;
        const std::uint64_t el = ext_last != nullptr ? first + offset_of(ext_last) : t.extreme_last;
        t.reported_sample = ef + (el - ef) / 2;
        t.direction = -Dir;
        t.extreme = count;
        t.extreme_sample = t.extreme_last = n;
        on_fire(st, n, count, Dir);
        return offset_of(e) + 4;
      }
    }
    i = offset_of(stop - 4) + 4;
  }
  t.extreme = c0 + static_cast<std::int32_t>(ext - c0lo);
  if (ext_first != nullptr) t.extreme_sample = first + offset_of(ext_first);
  if (ext_last != nullptr) t.extreme_last = first + offset_of(ext_last);
  return i;
}

/// The first block offset whose stream index is a multiple of 4.
std::uint32_t first_fed(std::uint64_t first) { return (4U - (static_cast<std::uint32_t>(first) & 3U)) & 3U; }

}  // namespace

void trigger_init(TurnaroundTriggerState& st, std::int32_t hysteresis_counts) {
  st = TurnaroundTriggerState{};
  st.hysteresis = hysteresis_counts;
}

int trigger_update(TurnaroundTriggerState& st, std::int64_t count, std::uint64_t n) {
  if (st.direction > 0) {
    if (count > st.extreme) {
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
    } else if (count == st.extreme) {
      st.extreme_last = n;
    } else if (count < st.extreme - st.hysteresis) {
      st.reported_sample = st.extreme_sample + (st.extreme_last - st.extreme_sample) / 2;
      st.direction = -1;
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
      return +1;
    }
    return 0;
  }
  if (st.direction < 0) {
    if (count < st.extreme) {
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
    } else if (count == st.extreme) {
      st.extreme_last = n;
    } else if (count > st.extreme + st.hysteresis) {
      st.reported_sample = st.extreme_sample + (st.extreme_last - st.extreme_sample) / 2;
      st.direction = +1;
      st.extreme = count;
      st.extreme_sample = st.extreme_last = n;
      return -1;
    }
    return 0;
  }
  if (!st.started) {
    st.started = true;
    st.lo = st.hi = count;
    st.lo_sample = st.hi_sample = n;
  }
  if (count > st.hi) {
    st.hi = count;
    st.hi_sample = n;
  }
  if (count < st.lo) {
    st.lo = count;
    st.lo_sample = n;
  }
  if (st.hi - st.lo > st.hysteresis) {
    // Moving away from whichever extreme came first.
    st.direction = st.hi_sample > st.lo_sample ? +1 : -1;
    st.extreme = st.direction > 0 ? st.hi : st.lo;
    st.extreme_sample = st.extreme_last = st.direction > 0 ? st.hi_sample : st.lo_sample;
  }
  return 0;
}

void crossing_detect_init(CrossingDetectState& st, std::int32_t hysteresis_counts, std::uint32_t half_period_nominal) {
  st = CrossingDetectState{};
  trigger_init(st.trigger, hysteresis_counts);
  st.half_period_nominal = half_period_nominal;
  st.half_period_q16 = static_cast<samples_q16>(half_period_nominal) << 16;
  // Within 5 % in frequency: f_d / 1.05 < f < f_d / 0.95, so a whole period P
  // (nominal P0 = 2 x the half period) is in [P0 / 1.05, P0 / 0.95] =
  // [20 P0 / 21, 20 P0 / 19], rounded inwards.
  const std::uint64_t p0x20 = 40ULL * half_period_nominal;
  const auto lo = static_cast<std::uint32_t>((p0x20 + 20) / 21);
  const auto hi = static_cast<std::uint32_t>(p0x20 / 19);
  st.period_lo = lo;
  st.period_span = hi - lo;
  st.half_period_q32 = static_cast<std::int64_t>(half_period_nominal) << 32;
}

void trigger_block(CrossingDetectState& st, const RingEntry* ring, std::uint64_t first, std::uint32_t pairs,
                   std::int64_t count_base) {
  const auto c0lo = static_cast<std::uint32_t>(count_base);
  const std::uint32_t idx0 = static_cast<std::uint32_t>(first) & kRingMask;
  TurnaroundTriggerState& trig = st.trigger;
  for (std::uint32_t i = first_fed(first); i < pairs;) {
    if (trig.direction > 0) {
      i = trigger_run<+1>(st, ring, idx0, i, pairs, first, count_base, c0lo);
    } else if (trig.direction < 0) {
      i = trigger_run<-1>(st, ring, idx0, i, pairs, first, count_base, c0lo);
    } else {
      // Start-up: the general form.
      const std::int64_t count = ring_full_count(ring[(idx0 + i) & kRingMask].count_lo, count_base);
      const int fired = trigger_update(trig, count, first + i);
      if (fired != 0) on_fire(st, first + i, count, fired);
      i += 4;
    }
  }
}

void trigger_block_ref(CrossingDetectState& st, const RingEntry* ring, std::uint64_t first, std::uint32_t pairs,
                       std::int64_t count_base) {
  for (std::uint32_t i = first_fed(first); i < pairs; i += 4) {
    const std::int64_t count = ring_full_count(ring[(first + i) & kRingMask].count_lo, count_base);
    const int fired = trigger_update(st.trigger, count, first + i);
    if (fired != 0) on_fire(st, first + i, count, fired);
  }
}

}  // namespace rlg::fw
