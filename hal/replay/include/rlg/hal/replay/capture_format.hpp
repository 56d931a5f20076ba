// The capture format the replay binding reads (and the simulator writes):
// raw little-endian interleaved int16 (ch1, ch2, ch1, ch2, ...) plus a JSON
// sidecar naming the parameters, or the same parameters given by hand for a
// capture that came from a user's own ADC. The same samples also arrive as
// a 2-channel 16-bit PCM WAV or a NumPy .npy of int16 shape (N, 2)
// (wav_capture.hpp, npy_capture.hpp: a header in front of the same bytes),
// or as a stream of unknown length (stdin, a FIFO, a character device:
// stream_adc_source.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace rlg::hal {

class CaptureError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kCaptureFormat = "int16le-interleaved";

/// What a capture declares about itself.
struct CaptureInfo {
  std::filesystem::path data_file;            ///< "-" is stdin
  std::uint64_t data_offset = 0;              ///< bytes in front of the first sample (a WAV or .npy header)
  double sample_rate_hz = 0.0;
  int bits = 0;
  double full_scale_v = 0.0;
  std::int64_t sample_pairs = 0;              ///< -1: a stream of unknown length (is_stream())
  std::optional<double> dither_frequency_hz;  ///< from the sidecar's scenario, if it has one
  nlohmann::json sidecar;                     ///< empty for a hand-described capture
  bool is_stream() const { return sample_pairs < 0; }
};

/// What the user said about a capture whose file does not say it all (a
/// WAV carries no ADC bits, a .npy no sample rate): 0 = not given.
struct CaptureHints {
  int bits = 0;
  double sample_rate_hz = 0.0;
  double full_scale_v = 0.0;
};

/// Read any capture --capture takes, by its first bytes: a WAV ("RIFF"), a
/// .npy ("\x93NUMPY"), otherwise a JSON sidecar. Throws CaptureError; a
/// stream (is_stream_path: a pipe, stdin) is refused saying to use --raw.
CaptureInfo open_capture(const std::filesystem::path& file, const CaptureHints& hints = {});

/// A path that is read as a stream of unknown length: "-" (stdin), a FIFO,
/// a character device or a socket.
bool is_stream_path(const std::filesystem::path& path);

/// Refuse codes outside the declared bit range (a left-justified capture,
/// wrong bits), naming the file and the sample pair: `codes` holds pairs
/// from `first_pair` of the stream on.
void check_code_range(std::span<const std::int16_t> codes, int bits, std::uint64_t first_pair,
                      const std::filesystem::path& file);

/// Complete the description of a WAV or .npy capture from the hints and a
/// sidecar beside it (same name, .json), if there is one: bits (never
/// guessed), full scale, the dither frequency, and the sample rate when the
/// header has none (`rate_from_header` false). Disagreements are refused,
/// naming both sources.
void complete_capture_info(CaptureInfo& info, const CaptureHints& hints, bool rate_from_header);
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

/// The files a capture is read from: its data file and, beside it, a
/// sidecar of the same name (.json) when there is one (for an rlg-sim
/// capture that is the sidecar named; for a WAV or .npy the one read with it).
std::vector<std::filesystem::path> capture_files(const CaptureInfo& info);

/// Describe a raw capture by hand (no sidecar): the file must hold a whole
/// number of sample pairs; fs and bits must be in range. A stream
/// (is_stream_path) gets sample_pairs -1: read it with StreamAdcSource.
CaptureInfo describe_raw_capture(const std::filesystem::path& data_file, double sample_rate_hz, int bits,
                                 double full_scale_v);

}  // namespace rlg::hal
