// libFuzzer target: the scenario reader (sim/src/scenario.cpp) on arbitrary
// JSON text. It must refuse with a ScenarioError naming the source and the
// field, never let the JSON library's own exception out, and a scenario it
// accepts must derive finite gyro constants within the checks it made (beat
// below 80 % of Nyquist) and write back (to_json) to a document that reads
// back to itself.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "fuzz_frames.hpp"
#include "rlg/sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // Profile files are looked for in an empty folder: the fuzzer reads no file it names.
  static const std::filesystem::path base = [] {
    const auto d = std::filesystem::temp_directory_path() / "rlg_fuzz_scenario_empty";
    std::filesystem::create_directories(d);
    return d;
  }();
  try {
    const rlg::sim::Scenario s = rlg::sim::parse_scenario_text(text, "fuzz.json", base);
    const rlg::sim::Derived d = rlg::sim::derive(s);
    RLG_FUZZ_CHECK(std::isfinite(d.scale_factor_fringes_per_rad) && d.scale_factor_fringes_per_rad > 0);
    RLG_FUZZ_CHECK(std::isfinite(d.max_beat_hz) && d.max_beat_hz < 0.4 * s.sample_rate_hz);
    RLG_FUZZ_CHECK(s.adc_bits >= 8 && s.adc_bits <= 16);
    RLG_FUZZ_CHECK(s.integrator_substeps >= 1 && s.integrator_substeps <= 16);
    RLG_FUZZ_CHECK(s.duration_s >= 1e-3 && s.duration_s <= 1e6);
    const nlohmann::json j = rlg::sim::to_json(s);
    const rlg::sim::Scenario back = rlg::sim::parse_scenario(j, base);
    RLG_FUZZ_CHECK(rlg::sim::to_json(back).dump() == j.dump());
  } catch (const rlg::sim::ScenarioError& e) {
    RLG_FUZZ_CHECK(std::strncmp(e.what(), "fuzz.json", 9) == 0);
  }
  return 0;
}
