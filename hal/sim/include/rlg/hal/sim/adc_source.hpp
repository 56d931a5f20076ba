// Simulation binding: the simulator's stream, in-process. The simulator is
// reachable through simulator() for tests and tools (truth sinks, phase
// probe); the firmware never sees it.
#pragma once

#include "rlg/hal/adc_source.hpp"
#include "rlg/sim/simulator.hpp"

namespace rlg::hal {

class SimAdcSource {
 public:
  explicit SimAdcSource(const sim::Scenario& s, sim::SimulatorOptions options = {}) : sim_(s, options) {}
  AdcRead read(std::span<std::int16_t> interleaved) {
    AdcRead r;
    r.first_sample = next_;
    const std::int64_t left = sim_.total_samples() - static_cast<std::int64_t>(next_);
    const auto want = static_cast<std::int64_t>(interleaved.size() / 2);
    const auto n = static_cast<std::uint32_t>(left < want ? left : want);
    sim_.generate(interleaved.first(2 * static_cast<std::size_t>(n)));
    r.pairs = n;
    next_ += n;
    r.end = static_cast<std::int64_t>(next_) >= sim_.total_samples();
    return r;
  }
  double sample_rate_hz() const { return sim_.scenario().sample_rate_hz; }
  int bits() const { return sim_.scenario().adc_bits; }
  std::int64_t total_pairs() const { return sim_.total_samples(); }
  sim::Simulator& simulator() { return sim_; }

 private:
  sim::Simulator sim_;
  std::uint64_t next_ = 0;
};
static_assert(AdcSource<SimAdcSource>);

}  // namespace rlg::hal
