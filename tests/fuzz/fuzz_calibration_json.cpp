// libFuzzer target: the calibration file reader (host_tools/common/calibration.cpp)
// on arbitrary JSON, at a run sample rate taken from the input's first byte.
// It must refuse with a CalibrationError naming the file (and the field),
// never let the JSON library's own exception out; what it accepts must be
// within the firmware's range (the firmware's own configuration check accepts
// it as compensation), agree with a and b (+-1 in Q.40), and have been made
// at the run's sample rate when it says its rate.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>

#include "calibration.hpp"
#include "fuzz_frames.hpp"
#include "pipeline_setup.hpp"

namespace host = rlg::host;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const double rates[] = {1e6, 2e6, 5e5};
  const std::optional<double> run_fs = data[0] % 4 == 3 ? std::nullopt : std::optional<double>(rates[data[0] % 4 % 3]);
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    const host::CalibrationFileValues v = host::parse_calibration(text, "fuzz.json", run_fs);
    RLG_FUZZ_CHECK(v.a_q40 >= -host::kMaxCoefficientQ40 && v.a_q40 <= host::kMaxCoefficientQ40);
    RLG_FUZZ_CHECK(v.b_q40 >= -host::kMaxCoefficientQ40 && v.b_q40 <= host::kMaxCoefficientQ40);
    RLG_FUZZ_CHECK(std::fabs(std::round(v.a * 1099511627776.0) - static_cast<double>(v.a_q40)) <= 1.0);
    RLG_FUZZ_CHECK(std::fabs(std::round(v.b * 1099511627776.0) - static_cast<double>(v.b_q40)) <= 1.0);
    if (run_fs && v.sample_rate_hz) RLG_FUZZ_CHECK(std::fabs(*v.sample_rate_hz - *run_fs) <= 1e-9 * *run_fs);
    RLG_FUZZ_CHECK(v.warning.empty() == (!run_fs || v.sample_rate_hz.has_value()));
    // The firmware takes what the host accepted.
    host::FirmwareSettings s = host::settings_for(run_fs.value_or(2e6), 14, 359);
    s.compensation = v;
    (void)host::pipeline_config(s);  // a SettingsError here escapes: a finding
  } catch (const host::CalibrationError& e) {
    RLG_FUZZ_CHECK(std::strncmp(e.what(), "fuzz.json", 9) == 0);
  }
  return 0;
}
