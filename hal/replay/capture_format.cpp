#include "rlg/hal/replay/capture_format.hpp"

#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include <fmt/format.h>

#include "rlg/hal/replay/npy_capture.hpp"
#include "rlg/hal/replay/wav_capture.hpp"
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
  if (!s.contains("data_file") && s.contains("data_stream")) {
    throw CaptureError(fmt::format("{}: the samples of this capture went to a stream ({}), not to a file: there is "
                                   "nothing to replay (save the stream and give it with --raw FILE --fs {} --bits {})",
                                   file, s["data_stream"].dump(), info.sample_rate_hz, info.bits));
  }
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
  if (is_stream_path(data_file)) {
    CaptureInfo info;
    info.data_file = data_file;
    info.sample_rate_hz = sample_rate_hz;
    info.bits = bits;
    info.full_scale_v = full_scale_v;
    info.sample_pairs = -1;
    return info;
  }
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

bool is_stream_path(const std::filesystem::path& path) {
  if (path == "-") return true;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return false;  // the open that follows says why
  return S_ISFIFO(st.st_mode) || S_ISCHR(st.st_mode) || S_ISSOCK(st.st_mode);
}

void check_code_range(std::span<const std::int16_t> codes, int bits, std::uint64_t first_pair,
                      const std::filesystem::path& file) {
  const std::int32_t lo = -(std::int32_t{1} << (bits - 1));
  const std::int32_t hi = (std::int32_t{1} << (bits - 1)) - 1;
  if (bits >= 16) return;  // every int16 is a 16-bit code
  for (std::size_t i = 0; i < codes.size(); ++i) {
    if (codes[i] < lo || codes[i] > hi) {
      throw CaptureError(fmt::format("{}: sample pair {} holds code {} outside the {}-bit range [{}, {}] (is the "
                                     "capture left-justified, or are the bits wrong?)",
                                     file.string(), first_pair + i / 2, codes[i], bits, lo, hi));
    }
  }
}

namespace {

std::optional<double> sidecar_number(const nlohmann::json& j, const char* key, const std::filesystem::path& file) {
  if (!j.contains(key)) return std::nullopt;
  if (!j[key].is_number()) {
    throw CaptureError(fmt::format("{}: sidecar field \"{}\" has the wrong type (a number is expected)", file.string(), key));
  }
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) throw CaptureError(fmt::format("{}: sidecar field \"{}\" is not finite", file.string(), key));
  return v;
}

}  // namespace

void complete_capture_info(CaptureInfo& info, const CaptureHints& hints, bool rate_from_header) {
  const std::string file = info.data_file.string();
  std::filesystem::path beside = info.data_file;
  beside.replace_extension(".json");
  nlohmann::json side;
  if (std::filesystem::is_regular_file(beside)) {
    std::ifstream in(beside);
    try {
      side = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw CaptureError(fmt::format("{}: sidecar is not valid JSON: {}", beside.string(), e.what()));
    }
    if (!side.is_object()) throw CaptureError(fmt::format("{}: sidecar is not a JSON object", beside.string()));
  }
  const std::string bname = beside.filename().string();
  // Bits: from the user or the sidecar; a WAV's or a .npy's container width says nothing about the ADC.
  const std::optional<double> side_bits = sidecar_number(side, "bits", beside);
  if (side_bits && (*side_bits != std::floor(*side_bits) || *side_bits < 2 || *side_bits > 16)) {
    throw CaptureError(fmt::format("{}: sidecar field \"bits\" = {} is not a whole number in [2, 16]", beside.string(),
                                   *side_bits));
  }
  if (hints.bits > 0 && side_bits && static_cast<int>(*side_bits) != hints.bits) {
    throw CaptureError(fmt::format("{}: --bits {} but the sidecar {} says bits = {}", file, hints.bits, bname, *side_bits));
  }
  if (hints.bits > 0) {
    info.bits = hints.bits;
  } else if (side_bits) {
    info.bits = static_cast<int>(*side_bits);
  } else {
    throw CaptureError(fmt::format("{}: the file does not say the ADC's bits: give --bits N (codes right-justified) or "
                                   "put a sidecar {} with \"bits\" beside it",
                                   file, bname));
  }
  // Sample rate: the header's (WAV) or the user's / sidecar's (.npy has none).
  const std::optional<double> side_rate = sidecar_number(side, "sample_rate_hz", beside);
  if (rate_from_header) {
    if (hints.sample_rate_hz > 0 && hints.sample_rate_hz != info.sample_rate_hz) {
      throw CaptureError(fmt::format("{}: fmt chunk: sample rate {} Hz, but --fs says {} Hz", file, info.sample_rate_hz,
                                     hints.sample_rate_hz));
    }
    if (side_rate && *side_rate != info.sample_rate_hz) {
      throw CaptureError(fmt::format("{}: fmt chunk: sample rate {} Hz, but the sidecar {} says sample_rate_hz = {}",
                                     file, info.sample_rate_hz, bname, *side_rate));
    }
  } else {
    if (hints.sample_rate_hz > 0 && side_rate && *side_rate != hints.sample_rate_hz) {
      throw CaptureError(fmt::format("{}: --fs {} Hz but the sidecar {} says sample_rate_hz = {}", file,
                                     hints.sample_rate_hz, bname, *side_rate));
    }
    if (hints.sample_rate_hz > 0) {
      info.sample_rate_hz = hints.sample_rate_hz;
    } else if (side_rate) {
      info.sample_rate_hz = *side_rate;
    } else {
      throw CaptureError(fmt::format("{}: the file does not say its sample rate: give --fs HZ or put a sidecar {} with "
                                     "\"sample_rate_hz\" beside it",
                                     file, bname));
    }
  }
  // The sample count, when the sidecar has one, must be the file's.
  if (side.contains("sample_pairs")) {
    const auto& v = side["sample_pairs"];
    if (!v.is_number_integer() || v.get<std::int64_t>() != info.sample_pairs) {
      throw CaptureError(fmt::format("{}: holds {} sample pairs but its sidecar {} declares sample_pairs = {}", file,
                                     info.sample_pairs, bname, v.dump()));
    }
  }
  const std::optional<double> side_fs = sidecar_number(side, "full_scale_v", beside);
  if (hints.full_scale_v > 0 && side_fs && *side_fs != hints.full_scale_v) {
    throw CaptureError(fmt::format("{}: --full-scale {} V but the sidecar {} says full_scale_v = {}", file,
                                   hints.full_scale_v, bname, *side_fs));
  }
  info.full_scale_v = hints.full_scale_v > 0 ? hints.full_scale_v : side_fs.value_or(1.0);
  // The nominal dither frequency: a plain field, or an rlg-sim sidecar's scenario.
  if (const auto d = sidecar_number(side, "dither_frequency_hz", beside)) {
    info.dither_frequency_hz = *d;
  } else if (side.contains("scenario") && side["scenario"].is_object() && side["scenario"].contains("dither") &&
             side["scenario"]["dither"].is_object()) {
    if (const auto f = sidecar_number(side["scenario"]["dither"], "frequency_hz", beside)) info.dither_frequency_hz = *f;
  }
  info.sidecar = side;
  check_rate_bits(info.sample_rate_hz, info.bits, file);
}

std::vector<std::filesystem::path> capture_files(const CaptureInfo& info) {
  if (info.is_stream()) return {};
  std::vector<std::filesystem::path> files = {info.data_file};
  std::filesystem::path beside = info.data_file;
  beside.replace_extension(".json");
  std::error_code ec;
  if (std::filesystem::is_regular_file(beside, ec)) files.push_back(beside);
  return files;
}

CaptureInfo open_capture(const std::filesystem::path& file, const CaptureHints& hints) {
  if (is_stream_path(file)) {
    // Its first bytes would be gone once read, and a WAV's or .npy's header is
    // read by position (std::filesystem::file_size says "Operation not supported").
    throw CaptureError(fmt::format("{}: a stream (pipe, FIFO or device), not a capture file: --capture reads a "
                                   "sidecar, a WAV or a .npy from a file; stream raw int16 samples with --raw {} (for "
                                   "a WAV, without its header: sox FILE.wav -t raw -)", file.string(),
                                   file == "-" ? "-" : file.string()));
  }
  char magic[6] = {};
  {
    std::ifstream in(file, std::ios::binary);
    if (in) in.read(magic, sizeof magic);
  }
  if (std::memcmp(magic, "RIFF", 4) == 0 || std::memcmp(magic, "RF64", 4) == 0 || std::memcmp(magic, "RIFX", 4) == 0) {
    return read_wav_info(file, hints);
  }
  if (std::memcmp(magic, "\x93NUMPY", 6) == 0) return read_npy_info(file, hints);
  return read_capture_info(file);
}

}  // namespace rlg::hal
