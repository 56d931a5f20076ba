// Firmware pipeline speed on one core, on 4 s of the paper scenario generated
// into memory first (so the simulator is not timed).
//   bench_pipeline                 Google Benchmark: pairs_per_s
//   bench_pipeline --instructions  runs the pipeline once over the 4 s and
//                                  prints the pair count; with
//   valgrind --tool=callgrind --toggle-collect='rlg::fw::pipeline_process*' bench_pipeline --instructions
//   the collected Ir divided by the pairs is the instructions per sample pair
//   (tests/bench/instructions_per_pair.sh does exactly that).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "rlg/fw/pipeline.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"

namespace {

constexpr std::uint64_t kPairs = 8'000'000;  // 4 s at 2 MHz

const std::vector<std::int16_t>& samples() {
  static const std::vector<std::int16_t> s = [] {
    rlg::sim::Scenario sc = rlg::sim::load_scenario("paper");
    sc.duration_s = 4.0;
    rlg::sim::Simulator sim(sc);
    std::vector<std::int16_t> v(2 * kPairs);
    sim.generate(v);
    return v;
  }();
  return s;
}

rlg::fw::PipelineConfig config() { return rlg::fw::PipelineConfig{}; }  // the defaults are the paper's gyro

std::uint64_t run_once(rlg::fw::PipelineState& st) {
  const auto& s = samples();
  for (std::uint64_t i = 0; i < kPairs; i += rlg::fw::kMaxBlockSamples) {
    const auto n = static_cast<std::uint32_t>(kPairs - i < rlg::fw::kMaxBlockSamples ? kPairs - i : rlg::fw::kMaxBlockSamples);
    rlg::fw::pipeline_process(st, s.data() + 2 * i, n, i);
  }
  return st.acc.crossings;
}

void BM_PipelinePaper(benchmark::State& state) {
  (void)samples();
  auto st = std::make_unique<rlg::fw::PipelineState>();
  std::uint64_t pairs = 0;
  for (auto _ : state) {
    rlg::fw::pipeline_init(*st, config(), nullptr, nullptr);
    benchmark::DoNotOptimize(run_once(*st));
    pairs += kPairs;
  }
  state.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(pairs), benchmark::Counter::kIsRate);
  state.counters["ns_per_pair"] = benchmark::Counter(static_cast<double>(pairs), benchmark::Counter::kIsRate |
                                                                                    benchmark::Counter::kInvert);
  state.counters["crossings"] = static_cast<double>(st->acc.crossings);
}
BENCHMARK(BM_PipelinePaper)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::strcmp(argv[1], "--instructions") == 0) {
    (void)samples();
    auto st = std::make_unique<rlg::fw::PipelineState>();
    rlg::fw::pipeline_init(*st, config(), nullptr, nullptr);
    const std::uint64_t crossings = run_once(*st);
    std::printf("pairs %llu crossings %llu\n", static_cast<unsigned long long>(kPairs),
                static_cast<unsigned long long>(crossings));
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
