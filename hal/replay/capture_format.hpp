// The capture format the replay binding reads (and the simulator writes):
// raw little-endian interleaved int16 (ch1, ch2, ch1, ch2, ...) plus a JSON
// sidecar naming the parameters, or the same parameters given by hand for a
// capture that came from a user's own ADC.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace rlg::hal {

class CaptureError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kCaptureFormat = "int16le-interleaved";

/// What a capture declares about itself.
struct CaptureInfo {
  std::filesystem::path data_file;
  double sample_rate_hz = 0.0;
  int bits = 0;
  double full_scale_v = 0.0;
  std::int64_t sample_pairs = 0;
  std::optional<double> dither_frequency_hz;  ///< from the sidecar's scenario, if it has one
  nlohmann::json sidecar;                     ///< empty for a hand-described capture
};

/// Read a sidecar and check its capture: format, fields, and that the data
/// file holds exactly the declared number of sample pairs. Throws
/// CaptureError naming the file, the field, and expected versus actual size.
CaptureInfo read_capture_info(const std::filesystem::path& sidecar_path);

/// The sidecar's fields from its text, every one type- and range-checked
/// (sample_pairs a whole number in [0, 2^61], bits in [2, 16], ...); throws
/// CaptureError "<file>: sidecar field \"<field>\": <reason>". The data
/// file is not looked at (check_capture_size does that).
CaptureInfo parse_capture_sidecar(std::string_view text, const std::filesystem::path& sidecar_path);

/// The data file holds exactly the declared sample pairs; else CaptureError
/// with expected and actual sizes and whether it is truncated.
void check_capture_size(const CaptureInfo& info, const std::filesystem::path& sidecar_path);

/// Describe a raw capture by hand (no sidecar): the file must hold a whole
/// number of sample pairs; fs and bits must be in range.
CaptureInfo describe_raw_capture(const std::filesystem::path& data_file, double sample_rate_hz, int bits,
                                 double full_scale_v);

}  // namespace rlg::hal
