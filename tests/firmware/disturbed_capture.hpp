// Disturbed captures: the simulator's ADC samples with the faults a board
// meets written into them (a channel driven to a rail, a dead channel, a
// burst of noise, a counter skip, missing samples), and the firmware run on
// them in any block partition. The undisturbed capture is the same samples
// without the faults, so a record's difference from the undisturbed run is
// what the fault did to it. (A stopped dither is physics: the simulator's
// dither.outages, not a fault written into samples.)
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "rlg/fw/pipeline.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"
#include "rlg/sim/validation.hpp"

namespace rlg::test {

struct Fault {
  enum class Kind {
    Rail,   ///< the channel driven to its top rail (an overdriven photodiode amplifier)
    Dead,   ///< the channel stuck at the code it had at the onset (photodiode or wire lost)
    Noise,  ///< both channels replaced by uniform noise over +-amplitude about their offsets (a burst of interference)
    Skip,   ///< one sample of both channels reflected about their offsets: a two-quadrant jump
    Gap,    ///< the samples are missing (a lost DMA block, an overrun)
  };
  Kind kind;
  int channel;       ///< 1 or 2 (Rail, Dead)
  double start_s;
  double duration_s;  ///< Skip: one sample whatever this says
};

struct DisturbedCapture {
  std::vector<std::int16_t> codes;                          ///< every sample pair, faults written in (gaps too: skipped when fed)
  std::vector<std::pair<std::uint64_t, std::uint64_t>> gaps;  ///< missing samples [from, until), in order
  double fs = 0;
  int bits = 14;
};

/// The scenario's samples (its seed: the same bytes every time), and its
/// truth periods into `truth` when given.
inline std::vector<std::int16_t> simulate(const sim::Scenario& s, std::vector<sim::PeriodTruth>* truth = nullptr) {
  sim::Simulator simulator(s);
  sim::TruthCollector collector;
  if (truth != nullptr) simulator.set_truth_sink(&collector);
  std::vector<std::int16_t> all(static_cast<std::size_t>(2 * simulator.total_samples()));
  simulator.generate(all);
  if (truth != nullptr) *truth = std::move(collector.periods);
  return all;
}

inline DisturbedCapture disturb(const sim::Scenario& s, std::vector<std::int16_t> codes, const std::vector<Fault>& faults,
                                std::uint32_t seed = 7) {
  DisturbedCapture c;
  c.fs = s.sample_rate_hz;
  c.bits = s.adc_bits;
  const double lsb_per_v = std::ldexp(1.0, s.adc_bits - 1) / s.adc_full_scale_v;
  const int hi = (1 << (s.adc_bits - 1)) - 1;
  const int offset[2] = {static_cast<int>(std::lround(s.ch1.offset_v * lsb_per_v)),
                         static_cast<int>(std::lround(s.ch2.offset_v * lsb_per_v))};
  const int amp[2] = {static_cast<int>(std::lround(s.ch1.amplitude_v * lsb_per_v)),
                      static_cast<int>(std::lround(s.ch2.amplitude_v * lsb_per_v))};
  const std::uint64_t total = codes.size() / 2;
  std::mt19937 g(seed);
  for (const Fault& f : faults) {
    const auto a = static_cast<std::uint64_t>(std::llround(f.start_s * c.fs));
    const auto b = std::min<std::uint64_t>(total, f.kind == Fault::Kind::Skip
                                                      ? a + 1
                                                      : a + static_cast<std::uint64_t>(std::llround(f.duration_s * c.fs)));
    const int k = f.channel - 1;
    const std::int16_t held = codes[2 * a + static_cast<std::uint64_t>(k < 0 ? 0 : k)];
    for (std::uint64_t n = a; n < b; ++n) {
      std::int16_t* p = &codes[2 * n];
      switch (f.kind) {
        case Fault::Kind::Rail: p[k] = static_cast<std::int16_t>(hi); break;
        case Fault::Kind::Dead: p[k] = held; break;
        case Fault::Kind::Noise:
          for (int j = 0; j < 2; ++j) {
            p[j] = static_cast<std::int16_t>(std::uniform_int_distribution<int>(offset[j] - amp[j], offset[j] + amp[j])(g));
          }
          break;
        case Fault::Kind::Skip:
          for (int j = 0; j < 2; ++j) p[j] = static_cast<std::int16_t>(std::clamp(2 * offset[j] - p[j], -hi - 1, hi));
          break;
        case Fault::Kind::Gap: break;
      }
    }
    if (f.kind == Fault::Kind::Gap) c.gaps.emplace_back(a, b);
  }
  std::sort(c.gaps.begin(), c.gaps.end());
  c.codes = std::move(codes);
  return c;
}

/// How a run cuts the stream into blocks: every block `fixed` pairs (1 to
/// fw::kMaxBlockSamples), or, with `fixed` 0, random lengths in [1, 1024]
/// drawn from `seed`. Blocks never reach across a gap.
struct Partition {
  std::uint32_t fixed = 1024;
  std::uint32_t seed = 0;
  std::string name() const { return fixed != 0 ? std::to_string(fixed) + "-pair blocks" : "random blocks (seed " + std::to_string(seed) + ")"; }
};

struct FirmwareRun {
  std::vector<fw::OutputRecord> records;
  std::uint64_t blocks = 0;
};

/// The firmware on a disturbed capture, the blocks cut by `p`, a and b of
/// the configuration in force. `setup` may attach sinks or change the state
/// before the first block.
template <typename Setup>
FirmwareRun run_capture(const DisturbedCapture& c, const fw::PipelineConfig& cfg, Partition p, Setup&& setup) {
  FirmwareRun out;
  auto st = std::make_unique<fw::PipelineState>();
  if (fw::pipeline_init(*st, cfg, fw::RecordSink{[](void* ctx, const fw::OutputRecord& r) {
        static_cast<FirmwareRun*>(ctx)->records.push_back(r);
      }, &out}) != fw::Status::Ok) {
    return out;
  }
  setup(*st);
  std::mt19937 g(p.seed);
  std::uniform_int_distribution<std::uint32_t> len(1, fw::kMaxBlockSamples);
  const std::uint64_t total = c.codes.size() / 2;
  std::size_t next_gap = 0;
  std::uint64_t n = 0;
  while (n < total) {
    if (next_gap < c.gaps.size() && n >= c.gaps[next_gap].first) {
      n = std::max(n, c.gaps[next_gap].second);
      ++next_gap;
      continue;
    }
    std::uint64_t end = std::min(total, n + (p.fixed != 0 ? p.fixed : len(g)));
    if (next_gap < c.gaps.size()) end = std::min(end, c.gaps[next_gap].first);
    if (fw::pipeline_process(*st, c.codes.data() + 2 * n, static_cast<std::uint32_t>(end - n), n) != fw::Status::Ok) {
      return out;
    }
    ++out.blocks;
    n = end;
  }
  return out;
}

inline FirmwareRun run_capture(const DisturbedCapture& c, const fw::PipelineConfig& cfg, Partition p = {}) {
  return run_capture(c, cfg, p, [](fw::PipelineState&) {});
}

}  // namespace rlg::test
