#include "rlg/fw/sync_lowpass.hpp"

namespace rlg::fw {

void sync_init(SyncLowpassState& st, std::uint32_t period_samples, std::uint32_t boxcar) {
  st = SyncLowpassState{};
  st.period = period_samples;
  st.next_out = period_samples;
  st.box_len = boxcar < 1 ? 1 : (boxcar > SyncLowpassState::kMaxBoxcar ? SyncLowpassState::kMaxBoxcar : boxcar);
}

void sync_snapshot(SyncLowpassState& st, const CounterSnapshot& snap) {
  if (st.snap_count == SyncLowpassState::kSnapshots) {
    st.snap_head = (st.snap_head + 1) % SyncLowpassState::kSnapshots;
    --st.snap_count;
  }
  st.snaps[(st.snap_head + st.snap_count) % SyncLowpassState::kSnapshots] = snap;
  ++st.snap_count;
}

}  // namespace rlg::fw
