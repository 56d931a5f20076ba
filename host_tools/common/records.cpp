#include "records.hpp"

#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/status.hpp"
#include "rlg/sim/json_fields.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace rlg::host {

namespace {

constexpr const char* kHeader = "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings";

double parse_number(const std::string& s, const std::string& where, const char* field) {
  if (s.empty()) throw RecordsError(fmt::format("{}: field {} is empty", where, field));
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE || std::isspace(static_cast<unsigned char>(s[0]))) {
    throw RecordsError(fmt::format("{}: field {} is not a number: \"{}\"", where, field, s));
  }
  if (!std::isfinite(v)) throw RecordsError(fmt::format("{}: field {} is not finite: \"{}\"", where, field, s));
  return v;
}

/// A whole number in [0, 2^32 - 1] written in decimal digits (sequence,
/// crossings) or, with `hex`, as 0x and hex digits (status): never a value
/// narrowed to 32 bits unchecked (1e20, 30.5, -1 and 0x1FFFFFFFF are refused).
std::uint32_t parse_count(const std::string& s, const std::string& where, const char* field, bool hex) {
  const bool is_hex = hex && s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X');
  const std::size_t start = is_hex ? 2 : 0;
  const int base = is_hex ? 16 : 10;
  if (s.empty()) throw RecordsError(fmt::format("{}: field {} is empty", where, field));
  bool digits = s.size() > start;
  for (std::size_t i = start; i < s.size(); ++i) {
    const char c = s[i];
    digits = digits && (is_hex ? std::isxdigit(static_cast<unsigned char>(c)) != 0 : (c >= '0' && c <= '9'));
  }
  if (!digits) {
    throw RecordsError(fmt::format("{}: field {} is not a whole number{}: \"{}\"", where, field,
                                   hex ? " (0x... or decimal digits)" : " (decimal digits)", s));
  }
  if (s.size() - start > 12) {
    throw RecordsError(fmt::format("{}: field {} = {} is beyond 32 bits", where, field, s));
  }
  const unsigned long long v = std::strtoull(s.c_str() + start, nullptr, base);
  if (v > 0xFFFFFFFFULL) throw RecordsError(fmt::format("{}: field {} = {} is beyond 32 bits", where, field, s));
  return static_cast<std::uint32_t>(v);
}

constexpr const char* kMagic = "rlg-lockin records";

/// "# key: value" with key [a-z][a-z0-9_]*: the key and value, else false
/// (a comment, or a column description).
bool header_field(const std::string& line, std::string& key, std::string& value) {
  if (line.size() < 4 || line[0] != '#' || line[1] != ' ') return false;
  std::size_t i = 2;
  if (!(line[i] >= 'a' && line[i] <= 'z')) return false;
  while (i < line.size() && ((line[i] >= 'a' && line[i] <= 'z') || (line[i] >= '0' && line[i] <= '9') || line[i] == '_')) ++i;
  if (i + 1 >= line.size() || line[i] != ':' || line[i + 1] != ' ') return false;
  key = line.substr(2, i - 2);
  value = line.substr(i + 2);
  return true;
}

double header_number(const std::string& value, const std::string& where, const std::string& key) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end == value.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    throw RecordsError(fmt::format("{}: header field {}: \"{}\" is not a finite number", where, key, value));
  }
  return v;
}

void read_header_field(RecordsMeta& m, const std::string& key, const std::string& value, const std::string& where) {
  if (key == "source") {
    m.source = value;
  } else if (key == "input") {
    m.input = value;
  } else if (key == "sample_rate_hz") {
    m.sample_rate_hz = header_number(value, where, key);
  } else if (key == "adc_bits") {
    const double v = header_number(value, where, key);
    if (v != std::floor(v) || v < 1 || v > 32) {
      throw RecordsError(fmt::format("{}: header field adc_bits: \"{}\" is not a whole number of bits in [1, 32]", where, value));
    }
    m.adc_bits = static_cast<int>(v);
  } else if (key == "dither_frequency_hz") {
    m.dither_frequency_hz = header_number(value, where, key);
  } else if (key == "output_rate_hz") {
    m.output_rate_hz = header_number(value, where, key);
  } else if (key == "sync") {
    m.sync = value;
  } else if (key == "interpolation") {
    if (value != "on" && value != "off") {
      throw RecordsError(fmt::format("{}: header field interpolation: \"{}\" (expected on or off)", where, value));
    }
    m.interpolation = value == "on";
  } else if (key == "calibration") {
    m.calibration = value;
  } else {
    m.extra.emplace_back(key, value);
  }
}

std::string number_text(double v) { return fmt::format("{:.17g}", v); }

}  // namespace

std::string records_header_text(const RecordsMeta& m) {
  std::string t = fmt::format("# {}\n", kMagic);
  const auto field = [&t](const char* key, const std::string& value) {
    if (!value.empty()) t += fmt::format("# {}: {}\n", key, value);
  };
  field("source", m.source);
  field("input", m.input);
  if (m.sample_rate_hz) field("sample_rate_hz", number_text(*m.sample_rate_hz));
  if (m.adc_bits) field("adc_bits", std::to_string(*m.adc_bits));
  if (m.dither_frequency_hz) field("dither_frequency_hz", number_text(*m.dither_frequency_hz));
  if (m.output_rate_hz) field("output_rate_hz", number_text(*m.output_rate_hz));
  field("sync", m.sync);
  if (m.interpolation) field("interpolation", *m.interpolation ? "on" : "off");
  field("calibration", m.calibration);
  for (const auto& [k, v] : m.extra) field(k.c_str(), v);
  t += "# columns:\n"
       "#   x_counts: dither-free angle increment in counts (1 count = 1/4 fringe), with its fraction\n"
       "#   y_samples, z_samples: increments of acc1, acc2 (sums of the eq. 5 P1, P2 terms: sqrt(2 pi/psi'') in\n"
       "#     samples times a photodiode value)\n"
       "#   g_counts: G = X - a Y - b Z (paper eq. 6) with the calibration above (none: G = X)\n"
       "#   status: bit flags (README, \"Status bits\"); crossings: crossings analysed in the period\n";
  t += kHeader;
  t += "\n";
  return t;
}

RecordsWriter::RecordsWriter(const std::filesystem::path& file, const RecordsMeta& meta, Placement placement)
    : out_(file, placement) {
  out_.write(records_header_text(meta));
}

void RecordsWriter::add(const Record& r) {
  std::string line = record_line(r);
  line += '\n';
  out_.write(line);
  ++count_;
}

const char* const kRecordsHeader = kHeader;

std::string status_names(std::uint32_t s) {
  namespace sb = fw::status_bits;
  const std::pair<std::uint32_t, const char*> names[] = {
      {sb::kAdcClip, "adc_clip"},           {sb::kSignalLossCh1, "signal_loss_ch1"},
      {sb::kSignalLossCh2, "signal_loss_ch2"}, {sb::kDitherStopped, "dither_stopped"},
      {sb::kAboveDitherBias, "above_dither_bias"}, {sb::kSampleGap, "sample_gap"},
      {sb::kCounterSkip, "counter_skip"},   {sb::kFrontEndNotReady, "front_end_not_ready"},
      {sb::kCrossingRejected, "crossing_rejected"}, {sb::kNoTurnaroundSync, "no_turnaround_sync"},
      {sb::kEstimating, "estimating"},      {sb::kNoValidSignal, "no_valid_signal"},
      {sb::kOrientationReversed, "orientation_reversed"}, {sb::kDitherFrequencyOff, "dither_frequency_off"},
      {sb::kDynamicLockin, "dynamic_lockin"},   {fw::can::kStatusCanSaturated, "can_saturated"},
      {sb::kCalibrationMismatch, "calibration_mismatch"}, {sb::kSettling, "settling"},
      {sb::kCanRecordsDropped, "can_records_dropped"}};
  std::string out;
  std::uint32_t known = 0;
  for (const auto& [bit, name] : names) {
    known |= bit;
    if (s & bit) out += (out.empty() ? "" : ", ") + std::string(name);
  }
  if (s & ~known) out += fmt::format("{}unknown 0x{:04X}", out.empty() ? "" : ", ", s & ~known);
  return out.empty() ? "none" : out;
}

std::string record_line(const Record& r) {
  return fmt::format("{},{:.9f},{:.9f},{:.6f},{:.6f},{:.9f},0x{:04x},{}", r.sequence, r.t_end_s, r.x_counts, r.y_samples,
                     r.z_samples, r.g_counts, r.status, r.crossings);
}

namespace {
struct SidecarFail {
  [[noreturn]] void operator()(const std::string& where, const std::string& what) const {
    throw RecordsError(fmt::format("{}: {}", where, what));
  }
};
}  // namespace

double arcsec_per_count_from_capture(const std::filesystem::path& sidecar) {
  const nlohmann::json j = json_fields::read_file(sidecar, SidecarFail{});
  const std::string file = sidecar.string();
  const auto* derived = j.is_object() && j.contains("derived") ? &j.at("derived") : nullptr;
  if (derived == nullptr || !derived->is_object() || !derived->contains("fringe_arcsec")) {
    throw RecordsError(fmt::format("{}: no derived.fringe_arcsec (scale factor) in the sidecar: give --arcsec-per-count",
                                   file));
  }
  const auto& v = derived->at("fringe_arcsec");
  if (!v.is_number()) {
    throw RecordsError(fmt::format("{}: derived.fringe_arcsec: expected a number (arcsec per fringe), got {}", file,
                                   json_fields::type_name(v)));
  }
  const double f = v.get<double>();
  if (!(f > 0 && f < 1e6)) {
    throw RecordsError(fmt::format("{}: derived.fringe_arcsec: {} is out of range (0, 1e6) arcsec", file, v.dump()));
  }
  return f / 4.0;
}

RecordsFile read_records(const std::filesystem::path& file, Gaps gaps) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throw RecordsError(fmt::format("{}: is a folder, not a records file", file.string()));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RecordsError(fmt::format("{}: cannot open", file.string()));
  return read_records(in, file.string(), gaps);
}

RecordsFile read_records(std::istream& in, const std::string& name, Gaps gaps) {
  RecordsFile out;
  std::string line;
  int lineno = 0;
  bool header = false;
  bool after_restart = false;
  while (std::getline(in, line)) {
    ++lineno;
    // getline stopped at the end of the input rather than at a newline: the
    // line is the file's last and was cut short (a record cut inside its
    // last field, 718 -> 7, still parses; only the missing newline tells).
    const bool ended = in.eof();
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = fmt::format("{}:{}", name, lineno);
    if (line.empty()) continue;
    if (line[0] == '#') {
      std::string key, value;
      if (!header && header_field(line, key, value)) read_header_field(out.meta, key, value, where);
      continue;
    }
    if (!header) {
      if (line != kHeader) {
        throw RecordsError(fmt::format("{}: expected the header \"{}\", got \"{}\"", where, kHeader, line));
      }
      header = true;
      continue;
    }
    if (ended) {
      throw RecordsError(fmt::format("{}: the last record has no newline: the file was cut short (its last field may be "
                                     "incomplete: \"{}\")", where, line.size() > 80 ? line.substr(line.size() - 80) : line));
    }
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    if (cells.size() != 8) {
      throw RecordsError(fmt::format("{}: expected 8 fields, found {} (truncated line?)", where, cells.size()));
    }
    Record r{};
    r.sequence = parse_count(cells[0], where, "sequence", false);
    r.t_end_s = parse_number(cells[1], where, "t_end_s");
    r.x_counts = parse_number(cells[2], where, "x_counts");
    r.y_samples = parse_number(cells[3], where, "y_samples");
    r.z_samples = parse_number(cells[4], where, "z_samples");
    r.g_counts = parse_number(cells[5], where, "g_counts");
    r.status = parse_count(cells[6], where, "status", true);
    r.crossings = parse_count(cells[7], where, "crossings", false);
    after_restart = false;
    if (!out.records.empty() && r.sequence != out.records.back().sequence + 1) {
      const std::uint32_t last = out.records.back().sequence;
      if (gaps == Gaps::Allow && r.sequence > last) {
        out.missing_records += r.sequence - last - 1;
        ++out.gaps;
      } else if (gaps == Gaps::Allow && r.sequence == 0) {
        ++out.restarts;
        after_restart = true;  // the gyro was reset: its stream time starts again too
      } else {
        throw RecordsError(fmt::format("{}: sequence {} does not follow {} ({})", where, r.sequence, last,
                                       gaps == Gaps::Allow ? "out of order"
                                                           : "records missing or out of order; this analysis needs "
                                                             "an unbroken series: use the longest gap-free part"));
      }
    }
    if (!out.records.empty() && !after_restart && !(r.t_end_s > out.records.back().t_end_s)) {
      throw RecordsError(fmt::format("{}: t_end_s {} does not increase (the previous record ends at {})", where,
                                     cells[1], out.records.back().t_end_s));
    }
    out.records.push_back(r);
  }
  if (in.bad()) throw RecordsError(fmt::format("{}: read error after line {}", name, lineno));
  if (!header) throw RecordsError(fmt::format("{}: no header line \"{}\" (empty or not a records file)", name, kHeader));
  out.sample_rate_hz = out.meta.sample_rate_hz;
  out.output_rate_hz = out.meta.output_rate_hz;
  return out;
}

}  // namespace rlg::host
