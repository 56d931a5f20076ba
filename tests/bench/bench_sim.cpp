// Simulator speed at the default scenario ("paper": fs = 2 MHz, 14-bit ADC,
// readout with bandwidth, noise and ADC generation), one core.
// Figure of merit: simulated seconds per wall second (counter sim_s_per_s).
#include <benchmark/benchmark.h>

#include <vector>

#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"

namespace {

void BM_SimulatorPaper(benchmark::State& state) {
  rlg::sim::Scenario sc = rlg::sim::load_scenario(state.range(0) == 0 ? "paper" : "paper-noisy");
  sc.duration_s = 1e6;
  rlg::sim::Simulator sim(sc);
  constexpr std::size_t kPairs = 1 << 16;
  std::vector<std::int16_t> buf(2 * kPairs);
  for (auto _ : state) {
    sim.generate(buf);
    benchmark::DoNotOptimize(buf.data());
  }
  const double simulated = static_cast<double>(state.iterations()) * static_cast<double>(kPairs) / sc.sample_rate_hz;
  state.counters["sim_s_per_s"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
  state.counters["pairs_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kPairs, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulatorPaper)->Arg(0)->Arg(1)->ArgName("noisy")->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
