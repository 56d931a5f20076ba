#include "capture_format.hpp"

#include <cmath>
#include <fstream>

#include <fmt/format.h>

#include "rlg/sim/json_fields.hpp"

namespace rlg::hal {

namespace {

/// Sidecar field errors as "<file>: sidecar field \"<path>\" ...": the file
/// and the field, and what was expected.
struct SidecarFail {
  std::string file;
  [[noreturn]] void operator()(const std::string& where, const std::string& what) const {
    throw CaptureError(fmt::format("{}: sidecar field \"{}\": {}", file, where, what));
  }
};
using Reader = json_fields::FieldReader<SidecarFail>;

/// The largest sample_pairs whose byte count (4 per pair) a file size can
/// hold without wrapping: 2^61 pairs, 8 EiB.
constexpr long long kMaxSamplePairs = 1LL << 61;

void need(Reader& r, const char* key, const std::string& file) {
  if (r.get(key) == nullptr) throw CaptureError(fmt::format("{}: sidecar field \"{}\" is missing", file, key));
}

void check_rate_bits(double fs, int bits, const std::string& where) {
  if (!(fs >= 1e3 && fs <= 1e8) || !std::isfinite(fs)) {
    throw CaptureError(fmt::format("{}: sample rate {} Hz is out of range [1e3, 1e8] Hz", where, fs));
  }
  if (bits < 2 || bits > 16) throw CaptureError(fmt::format("{}: bits = {} is out of range [2, 16]", where, bits));
}

}  // namespace

CaptureInfo read_capture_info(const std::filesystem::path& sidecar_path) {
  std::string text, why;
  if (!json_fields::read_text_file(sidecar_path, text, why)) {
    throw CaptureError(fmt::format("{}: {}", sidecar_path.string(),
                                   why == "is a folder, not a file" ? "is a folder, not a capture sidecar (give its capture.json)"
                                                                    : "cannot open the capture sidecar: " + why));
  }
  CaptureInfo info = parse_capture_sidecar(text, sidecar_path);
  check_capture_size(info, sidecar_path);
  return info;
}

CaptureInfo parse_capture_sidecar(std::string_view text, const std::filesystem::path& sidecar_path) {
  const std::string file = sidecar_path.string();
  CaptureInfo info;
  try {
    info.sidecar = nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    throw CaptureError(fmt::format("{}: sidecar is not valid JSON: {}", file, json_fields::library_text(e)));
  }
  const auto& s = info.sidecar;
  if (!s.is_object()) {
    throw CaptureError(fmt::format("{}: sidecar is not a JSON object (got {})", file, json_fields::type_name(s)));
  }
  // Every field type- and range-checked before it is narrowed (no library
  // type_error text, no wrapped sample_pairs, no bits of 14.5).
  Reader r(s, "", SidecarFail{file}, "sidecar");
  std::string format;
  need(r, "format", file);
  r.string("format", format);
  if (format != kCaptureFormat) {
    throw CaptureError(fmt::format("{}: format \"{}\" is not supported (expected \"{}\")", file, format, kCaptureFormat));
  }
  int channels = 0;
  need(r, "channels", file);
  r.integer("channels", channels, 1, 64);
  if (channels != 2) throw CaptureError(fmt::format("{}: \"channels\" must be 2 (ch1, ch2 interleaved), not {}", file, channels));
  need(r, "sample_rate_hz", file);
  r.number("sample_rate_hz", info.sample_rate_hz, 1e3, 1e8, "Hz");
  need(r, "bits", file);
  r.integer("bits", info.bits, 2, 16, "bits");
  need(r, "full_scale_v", file);
  r.number("full_scale_v", info.full_scale_v, 0.0, 1e4, "V");
  need(r, "sample_pairs", file);
  r.integer("sample_pairs", info.sample_pairs, 0, kMaxSamplePairs, "pairs");
  std::string data_file;
  need(r, "data_file", file);
  r.string("data_file", data_file, /*allow_empty=*/false);
  info.data_file = sidecar_path.parent_path() / data_file;
  // The nominal dither frequency, from the simulator's scenario when there is one.
  if (const nlohmann::json* sc = r.get("scenario"); sc != nullptr && sc->is_object() && sc->contains("dither")) {
    const nlohmann::json& d = sc->at("dither");
    Reader dr(d, "scenario.dither", SidecarFail{file}, "sidecar");
    std::optional<double> fd;
    dr.optional_number("frequency_hz", fd, 1e-3, 1e6, "Hz");
    info.dither_frequency_hz = fd;
  }
  return info;
}

void check_capture_size(const CaptureInfo& info, const std::filesystem::path& sidecar_path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(info.data_file, ec);
  if (ec) throw CaptureError(fmt::format("{}: cannot read the capture data: {}", info.data_file.string(), ec.message()));
  const auto expected = static_cast<std::uintmax_t>(info.sample_pairs) * 4U;  // sample_pairs <= 2^61: no wrap
  if (size != expected) {
    throw CaptureError(fmt::format(
        "{}: holds {} bytes but its sidecar {} declares {} sample pairs = {} bytes ({}); the capture is {}",
        info.data_file.string(), size, sidecar_path.filename().string(), info.sample_pairs, expected,
        size % 4 ? "not a whole number of int16 pairs" : fmt::format("{} pairs", size / 4),
        size < expected ? "truncated" : "longer than declared"));
  }
}

CaptureInfo describe_raw_capture(const std::filesystem::path& data_file, double sample_rate_hz, int bits,
                                 double full_scale_v) {
  check_rate_bits(sample_rate_hz, bits, data_file.string());
  std::error_code ec;
  const auto size = std::filesystem::file_size(data_file, ec);
  if (ec) throw CaptureError(fmt::format("{}: cannot read the capture: {}", data_file.string(), ec.message()));
  if (size % 4 != 0) {
    throw CaptureError(fmt::format("{}: {} bytes is not a whole number of sample pairs (4 bytes each: two "
                                   "little-endian int16); the last {} bytes are a partial pair (truncated?)",
                                   data_file.string(), size, size % 4));
  }
  CaptureInfo info;
  info.data_file = data_file;
  info.sample_rate_hz = sample_rate_hz;
  info.bits = bits;
  info.full_scale_v = full_scale_v;
  info.sample_pairs = static_cast<std::int64_t>(size / 4);
  return info;
}

}  // namespace rlg::hal
