// libFuzzer target: the capture sidecar reader (hal/replay/capture_format.cpp)
// on arbitrary text. It must refuse with a CaptureError naming the file (and
// the field), never let the JSON library's own exception out, and what it
// accepts must be in range: sample_pairs in [0, 2^61] (so 4 x pairs cannot
// wrap the size check), bits in [2, 16], a finite positive sample rate; the
// size check against a real 400-byte data file then accepts exactly 100 pairs.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "rlg/hal/replay/capture_format.hpp"
#include "fuzz_frames.hpp"

namespace {

const std::filesystem::path& data_file() {
  static const std::filesystem::path p = [] {
    const auto f = std::filesystem::temp_directory_path() / "rlg_fuzz_sidecar_400.bin";
    std::ofstream(f, std::ios::binary) << std::string(400, '\0');
    return f;
  }();
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const char* name = "fuzz/capture.json";
  try {
    rlg::hal::CaptureInfo info = rlg::hal::parse_capture_sidecar(text, name);
    RLG_FUZZ_CHECK(info.sample_rate_hz >= 1e3 && info.sample_rate_hz <= 1e8);
    RLG_FUZZ_CHECK(info.bits >= 2 && info.bits <= 16);
    RLG_FUZZ_CHECK(info.sample_pairs >= 0 && info.sample_pairs <= (std::int64_t{1} << 61));
    RLG_FUZZ_CHECK(std::isfinite(info.full_scale_v) && info.full_scale_v >= 0);
    RLG_FUZZ_CHECK(!info.dither_frequency_hz || (*info.dither_frequency_hz > 0 && std::isfinite(*info.dither_frequency_hz)));
    RLG_FUZZ_CHECK(info.data_file.string().rfind("fuzz/", 0) == 0);
    RLG_FUZZ_CHECK(info.sidecar.is_object());
    info.data_file = data_file();
    bool size_ok = true;
    try {
      rlg::hal::check_capture_size(info, name);
    } catch (const rlg::hal::CaptureError& e) {
      size_ok = false;
      RLG_FUZZ_CHECK(std::strstr(e.what(), "holds 400 bytes but its sidecar") != nullptr);
    }
    RLG_FUZZ_CHECK(size_ok == (info.sample_pairs == 100));
  } catch (const rlg::hal::CaptureError& e) {
    RLG_FUZZ_CHECK(std::strncmp(e.what(), name, std::strlen(name)) == 0);
  }
  return 0;
}
