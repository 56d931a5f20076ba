#include "rlg/fw/output_record.hpp"

#include "rlg/fw/status.hpp"

namespace rlg::fw {

void record_status_init(RecordStatusState& st, std::uint32_t period_samples, std::uint64_t hold_samples) {
  for (auto& v : st.status) v = 0;
  for (auto& v : st.crossings) v = 0;
  st.period_samples = period_samples;
  for (auto& v : st.gap_from) v = 0;
  for (auto& v : st.gap_until) v = 0;
  st.gaps = 0;
  st.hold_samples = hold_samples;
  st.held_head = 0;
  st.held_count = 0;
}

void record_flag_range(RecordStatusState& st, std::uint64_t from, std::uint64_t until, std::uint32_t bits) {
  if (bits == 0 || until <= from) return;
  const std::uint64_t p0 = from / st.period_samples;
  std::uint64_t p1 = (until - 1) / st.period_samples;
  if (p1 - p0 >= RecordStatusState::kSlots) p1 = p0 + RecordStatusState::kSlots - 1;
  for (std::uint64_t p = p0; p <= p1; ++p) st.status[p % RecordStatusState::kSlots] |= bits;
}

void record_gap(RecordStatusState& st, std::uint64_t from, std::uint64_t until) {
  if (st.gaps == RecordStatusState::kGaps) {
    st.gap_until[st.gaps - 1] = until;  // merged: its periods are flagged too
    return;
  }
  st.gap_from[st.gaps] = from;
  st.gap_until[st.gaps] = until;
  ++st.gaps;
}

void record_take(RecordStatusState& st, std::uint64_t end_sample, std::uint32_t& status, std::uint32_t& crossings) {
  const std::uint64_t period_index = end_sample / st.period_samples;  // the period ends at `end_sample`
  const auto slot = static_cast<std::uint32_t>((period_index - 1) % RecordStatusState::kSlots);
  status = st.status[slot];
  crossings = st.crossings[slot];
  st.status[slot] = 0;
  st.crossings[slot] = 0;
  // The period [end - P, end) against the pending gaps; a gap that resumed
  // before `end` is behind every later period and goes.
  const std::uint64_t start = end_sample >= st.period_samples ? end_sample - st.period_samples : 0;
  std::uint32_t kept = 0;
  for (std::uint32_t i = 0; i < st.gaps; ++i) {
    if (st.gap_from[i] < end_sample && st.gap_until[i] >= start) status |= status_bits::kSampleGap;
    if (st.gap_until[i] >= end_sample) {
      st.gap_from[kept] = st.gap_from[i];
      st.gap_until[kept] = st.gap_until[i];
      ++kept;
    }
  }
  st.gaps = kept;
}

bool record_make(RecordStatusState& st, const SyncOutput& o, std::uint32_t sequence, OutputRecord& r) {
  std::uint32_t status = 0, crossings = 0;
  record_take(st, o.instant, status, crossings);
  if (o.first) return false;
  if (o.from_counter) status |= status_bits::kNoTurnaroundSync;
  if (o.settling) status |= status_bits::kSettling;
  r = OutputRecord{sequence, o.instant, o.x_q24, o.y_q16, o.z_q16, o.x_q24, status, crossings};
  if ((status & status_bits::kNoValidSignal) != 0) {
    // No interferometer signal in the period: whatever the crossing analysis
    // made of it before the verdict is not claimed.
    r.y_q16 = 0;
    r.z_q16 = 0;
    r.crossings = 0;
  }
  return true;
}

}  // namespace rlg::fw
