// Shared helpers of the simulator tests.
#pragma once

#include <algorithm>
#include <vector>

#include "rlg/sim/simulator.hpp"
#include "rlg/sim/validation.hpp"

namespace rlg::sim::test_util {

/// Run a scenario to its end in blocks of `block` pairs, collecting its truth,
/// and return the validation report.
inline ValidationReport run_and_validate(const Scenario& s, std::size_t block = 500000) {
  Simulator sim(s);
  TruthCollector truth;
  sim.set_truth_sink(&truth);
  std::vector<std::int16_t> buf(2 * block);
  for (std::int64_t done = 0; done < sim.total_samples(); done += static_cast<std::int64_t>(block)) {
    const auto n = std::min<std::int64_t>(static_cast<std::int64_t>(block), sim.total_samples() - done);
    sim.generate(std::span<std::int16_t>(buf.data(), static_cast<std::size_t>(2 * n)));
  }
  return validate(sim, truth);
}

}  // namespace rlg::sim::test_util
