// The firmware as a CAN node on the simulator's stream, with its bus
// traffic kept: the frames a real gyro would send (records, node status,
// ACKs), stamped with stream time, and the records the pipeline made.
// Shared by the rlg-canlog tests and the log fixture program.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "fw_sim_harness.hpp"
#include "rlg/fw/can_node.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"

namespace rlg::test {

struct StampedFrame {
  fw::can::Frame frame;
  std::uint64_t time_us;
};

class NodeBus {
 public:
  /// The paper scenario for `duration_s`, records at `output_hz`.
  NodeBus(double duration_s, double output_hz, fw::can::FrameFormat format) {
    scenario_ = sim::load_scenario("paper");
    scenario_.duration_s = duration_s;
    cfg_ = config_for(scenario_, output_hz);
    source_ = std::make_unique<hal::SimAdcSource>(scenario_);
    // See every record (the pipeline's own sink) before it enters the node's queue (attached after it).
    init_status_ = fw::pipeline_init(*pipeline_, cfg_, fw::RecordSink{[](void* ctx, const fw::OutputRecord& r) {
      static_cast<NodeBus*>(ctx)->records.push_back(r);
    }, this});
    if (init_status_ == fw::Status::Ok) init_status_ = fw::can::node_init(*node_, *pipeline_, format);
  }
  NodeBus(const NodeBus&) = delete;  // the pipeline holds `this`
  NodeBus& operator=(const NodeBus&) = delete;

  fw::Status init_status() const { return init_status_; }
  double fs() const { return scenario_.sample_rate_hz; }
  std::uint64_t total_samples() const { return static_cast<std::uint64_t>(source_->total_pairs()); }
  std::uint64_t done() const { return done_; }
  fw::can::NodeState& node() { return *node_; }
  fw::PipelineState& pipeline() { return *pipeline_; }

  /// Stream time now, microseconds, from a fixed epoch (2025-01-01).
  std::uint64_t now_us() const {
    return kEpochUs + static_cast<std::uint64_t>(static_cast<double>(done_) / fs() * 1e6);
  }

  /// Process up to `seconds` more of the stream; if `drain`, move the
  /// node's queue to `bus` after each block (a healthy bus), else let it fill.
  void advance(double seconds, bool drain = true) {
    advance_samples(static_cast<std::uint64_t>(std::llround(seconds * fs())), drain);
  }
  void advance_samples(std::uint64_t samples, bool drain) {
    const std::uint64_t until = std::min(done_ + samples, total_samples());
    if (done_ >= until) return;
    hal::BoundedSource<hal::SimAdcSource> part(*source_, done_, until);
    const hal::RunEnd e = hal::run_blocks(part, *pipeline_, buf_, [&](const hal::AdcRead& r) {
      done_ = r.first_sample + r.pairs;  // now_us() during drain_queue() is this block's end
      if (drain) drain_queue();
      return true;
    });
    if (e.status != fw::Status::Ok) init_status_ = e.status;
  }
  /// One block, its frames left in the node's queue (for ports that step
  /// the node while waiting); false at the end of the stream.
  bool step() {
    if (done_ >= total_samples()) return false;
    advance_samples(fw::kMaxBlockSamples, false);
    return true;
  }
  void drain_queue() {
    fw::can::Frame f;
    while (fw::can::tx_peek(node_->tx, f)) {
      fw::can::tx_pop(node_->tx);
      bus.push_back({f, now_us()});
    }
  }

  std::vector<StampedFrame> bus;          ///< every frame the node sent, in order
  std::vector<fw::OutputRecord> records;  ///< every record the pipeline made (sent or dropped)

  static constexpr std::uint64_t kEpochUs = 1'735'689'600ULL * 1'000'000ULL;

 private:
  sim::Scenario scenario_;
  fw::PipelineConfig cfg_{};
  std::unique_ptr<hal::SimAdcSource> source_;
  std::unique_ptr<fw::PipelineState> pipeline_ = std::make_unique<fw::PipelineState>();
  std::unique_ptr<fw::can::NodeState> node_ = std::make_unique<fw::can::NodeState>();
  std::vector<std::int16_t> buf_ = std::vector<std::int16_t>(2 * fw::kMaxBlockSamples);
  std::uint64_t done_ = 0;
  fw::Status init_status_ = fw::Status::Ok;
};

/// For each frame of a healthy run's bus, the index of the record it
/// belongs to: a record's frames, then its NODE_STATUS frame.
inline std::vector<std::size_t> record_of_frames(const std::vector<StampedFrame>& bus) {
  std::vector<std::size_t> out;
  out.reserve(bus.size());
  std::size_t rec = 0;
  for (const auto& sf : bus) {
    out.push_back(rec);
    if (sf.frame.id == fw::can::kIdNodeStatus) ++rec;
  }
  return out;
}

/// The frames with the records from `from_record` on saying protocol
/// `version` (their RLG_RECORD_SEQUENCE changed and resealed).
inline std::vector<StampedFrame> with_protocol_version(const std::vector<StampedFrame>& bus, std::size_t from_record,
                                                       std::uint8_t version) {
  const std::vector<std::size_t> rec_of = record_of_frames(bus);
  std::vector<StampedFrame> out = bus;
  for (std::size_t i = 0; i < out.size(); ++i) {
    fw::can::Frame& f = out[i].frame;
    if (f.id != fw::can::kIdRecordSequence || rec_of[i] < from_record) continue;
    f.data[3] = version;
    fw::can::seal(f, f.data[6]);
  }
  return out;
}

/// The frames as protocol version 1 sent them: no RLG_RECORD_SEQUENCE.
inline std::vector<StampedFrame> without_sequence_frames(const std::vector<StampedFrame>& bus) {
  std::vector<StampedFrame> out;
  for (const auto& sf : bus) {
    if (sf.frame.id != fw::can::kIdRecordSequence) out.push_back(sf);
  }
  return out;
}

}  // namespace rlg::test
