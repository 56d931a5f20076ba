// Prints a digest of everything a few simulations produce (ADC bytes and
// truth). Built twice, against the vectorised library and against the scalar
// one; the test compares the two outputs.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"
#include "rlg/sim/validation.hpp"

namespace {

struct Fnv {
  std::uint64_t h = 1469598103934665603ULL;
  void add(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  }
  void add(double v) { add(&v, sizeof v); }
};

}  // namespace

int main() {
  using namespace rlg::sim;
  const char* variants[][2] = {{"paper", ""},
                               {"paper-noisy", "rate_envelope"},
                               {"paper", "bandwidths"}};
  for (const auto& v : variants) {
    Scenario s = load_scenario(v[0]);
    s.duration_s = 0.5;
    if (std::strcmp(v[1], "rate_envelope") == 0) s.noise_model = NoiseInjectionModel::RateEnvelope;
    if (std::strcmp(v[1], "bandwidths") == 0) {
      s.ch1.bandwidth_hz = 300e3;
      s.ch2.bandwidth_hz = 0;
      s.integrator_substeps = 2;
    }
    Simulator sim(s);
    TruthCollector truth;
    sim.set_truth_sink(&truth);
    std::vector<std::int16_t> buf(static_cast<std::size_t>(2 * sim.total_samples()));
    sim.generate(buf);
    Fnv f;
    f.add(buf.data(), buf.size() * sizeof(std::int16_t));
    for (const auto& c : truth.crossings) {
      f.add(c.time_s);
      f.add(c.psi_lock_rad);
      f.add(c.error_rad);
    }
    for (const auto& p : truth.periods) f.add(p.raw_fringes);
    std::printf("%s/%s %016llx %zu crossings\n", v[0], v[1], static_cast<unsigned long long>(f.h),
                truth.crossings.size());
  }
  return 0;
}
