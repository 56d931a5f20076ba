#include "records.hpp"

#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/status.hpp"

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
  const double v = s.rfind("0x", 0) == 0 ? static_cast<double>(std::strtoull(s.c_str(), &end, 16)) : std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE) {
    throw RecordsError(fmt::format("{}: field {} is not a number: \"{}\"", where, field, s));
  }
  if (!std::isfinite(v)) throw RecordsError(fmt::format("{}: field {} is not finite: \"{}\"", where, field, s));
  return v;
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
      {fw::can::kStatusCanSaturated, "can_saturated"}};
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

double arcsec_per_count_from_capture(const std::filesystem::path& sidecar) {
  std::ifstream in(sidecar);
  if (!in) throw RecordsError(fmt::format("{}: cannot open the capture sidecar", sidecar.string()));
  try {
    const auto j = nlohmann::json::parse(in);
    return j.at("derived").at("fringe_arcsec").get<double>() / 4.0;
  } catch (const nlohmann::json::exception&) {
    throw RecordsError(fmt::format("{}: no derived.fringe_arcsec (scale factor) in the sidecar", sidecar.string()));
  }
}

RecordsFile read_records(const std::filesystem::path& file, Gaps gaps) {
  std::ifstream in(file);
  if (!in) throw RecordsError(fmt::format("{}: cannot open", file.string()));
  RecordsFile out;
  std::string line;
  int lineno = 0;
  bool header = false;
  const char* names[] = {"sequence", "t_end_s", "x_counts", "y_samples", "z_samples", "g_counts", "status", "crossings"};
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = fmt::format("{}:{}", file.string(), lineno);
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
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    if (cells.size() != 8) {
      throw RecordsError(fmt::format("{}: expected 8 fields, found {} (truncated line?)", where, cells.size()));
    }
    double v[8];
    for (int i = 0; i < 8; ++i) v[i] = parse_number(cells[static_cast<std::size_t>(i)], where, names[i]);
    Record r{static_cast<std::uint32_t>(v[0]), v[1], v[2], v[3], v[4], v[5], static_cast<std::uint32_t>(v[6]),
             static_cast<std::uint32_t>(v[7])};
    if (!out.records.empty() && r.sequence != out.records.back().sequence + 1) {
      const std::uint32_t last = out.records.back().sequence;
      if (gaps == Gaps::Allow && r.sequence > last) {
        out.missing_records += r.sequence - last - 1;
        ++out.gaps;
      } else if (gaps == Gaps::Allow && r.sequence == 0) {
        ++out.restarts;
      } else {
        throw RecordsError(fmt::format("{}: sequence {} does not follow {} ({})", where, r.sequence, last,
                                       gaps == Gaps::Allow ? "out of order"
                                                           : "records missing or out of order; this analysis needs "
                                                             "an unbroken series: use the longest gap-free part"));
      }
    }
    out.records.push_back(r);
  }
  if (!header) throw RecordsError(fmt::format("{}: no header line \"{}\" (empty or not a records file)", file.string(), kHeader));
  out.sample_rate_hz = out.meta.sample_rate_hz;
  out.output_rate_hz = out.meta.output_rate_hz;
  return out;
}

}  // namespace rlg::host
