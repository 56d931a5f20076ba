#include "rlg/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "rlg/sim/json_fields.hpp"
#include "rlg/sim/units.hpp"

namespace rlg::sim {

namespace builtin {
extern const std::string_view paper_json;
extern const std::string_view paper_noisy_json;
}  // namespace builtin

namespace {

using nlohmann::json;

using json_fields::type_name;

struct ScenarioFail {
  [[noreturn]] void operator()(const std::string& where, const std::string& what) const {
    throw ScenarioError(fmt::format("{}: {}", where, what));
  }
};

/// A scenario object read field by field (json_fields.hpp), errors as ScenarioError.
class ObjectReader : public json_fields::FieldReader<ScenarioFail> {
 public:
  ObjectReader(const json& obj, std::string path) : FieldReader(obj, std::move(path), ScenarioFail{}, "scenario") {}
};

std::vector<RatePoint> load_profile(const std::filesystem::path& file, const std::string& field) {
  // A regular file only: a device or FIFO (/dev/zero) would be read without end.
  std::error_code ec;
  if (std::filesystem::exists(file, ec) && !std::filesystem::is_regular_file(file, ec)) {
    throw ScenarioError(fmt::format("{}: rate profile \"{}\" is not a regular file", field, file.string()));
  }
  std::ifstream in(file);
  if (!in) throw ScenarioError(fmt::format("{}: cannot open rate profile \"{}\"", field, file.string()));
  std::vector<RatePoint> pts;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    if (lineno == 1 && line.find_first_of("0123456789-+.") != 0) continue;  // header
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    RatePoint p{};
    std::string extra;
    if (!(ls >> p.time_s >> p.rate_deg_per_h) || (ls >> extra) || !std::isfinite(p.time_s) ||
        !std::isfinite(p.rate_deg_per_h)) {
      throw ScenarioError(fmt::format("{}: \"{}\" line {}: expected \"time_s,rate_deg_per_h\"", field,
                                      file.string(), lineno));
    }
    if (!pts.empty() && p.time_s <= pts.back().time_s) {
      throw ScenarioError(
          fmt::format("{}: \"{}\" line {}: time {} s is not after the previous {} s", field, file.string(),
                      lineno, p.time_s, pts.back().time_s));
    }
    pts.push_back(p);
  }
  if (pts.empty()) throw ScenarioError(fmt::format("{}: rate profile \"{}\" has no points", field, file.string()));
  return pts;
}

}  // namespace

Scenario parse_scenario(const json& doc, const std::filesystem::path& base_dir) {
  Scenario s;
  ObjectReader top(doc, "");
  top.string("name", s.name);
  top.string("description", s.description);
  top.unsigned64("seed", s.seed);
  top.number("duration_s", s.duration_s, 1e-3, 1e6, "s");
  top.optional_number("initial_phase_deg", s.initial_phase_deg, -360.0, 360.0, "deg");

  if (const json* g = top.object("gyro")) {
    ObjectReader r(*g, "gyro");
    r.number("path_length_m", s.path_length_m, 0.01, 10.0, "m");
    r.choice("geometry", s.geometry, {{"triangle", Geometry::Triangle}, {"square", Geometry::Square}});
    r.number("wavelength_nm", s.wavelength_nm, 100.0, 20000.0, "nm");
    r.finish();
  }
  if (const json* in = top.object("input")) {
    ObjectReader r(*in, "input");
    r.choice("kind", s.input_kind,
             {{"earth", InputKind::Earth}, {"constant", InputKind::Constant}, {"profile", InputKind::Profile}});
    if (s.input_kind == InputKind::Earth) {
      r.number("latitude_deg", s.latitude_deg, -90.0, 90.0, "deg");
      r.choice("axis", s.earth_axis, {{"up", EarthAxis::Up}, {"north", EarthAxis::North}, {"east", EarthAxis::East}});
    } else if (s.input_kind == InputKind::Constant) {
      r.number("rate_deg_per_h", s.constant_rate_deg_per_h, -3.6e6, 3.6e6, "deg/h");
    } else {
      r.string("file", s.profile_file);
      if (s.profile_file.empty()) throw ScenarioError("input.file: a profile input needs a file name");
      std::filesystem::path p(s.profile_file);
      if (p.is_relative() && !base_dir.empty()) p = base_dir / p;
      s.profile = load_profile(p, "input.file");
      for (const auto& pt : s.profile) {
        if (std::fabs(pt.rate_deg_per_h) > 3.6e6) {
          throw ScenarioError(fmt::format("input.file: rate {} deg/h at {} s is out of range [-3.6e6, 3.6e6] deg/h",
                                          pt.rate_deg_per_h, pt.time_s));
        }
      }
    }
    r.finish();
  }
  if (const json* d = top.object("dither")) {
    ObjectReader r(*d, "dither");
    r.number("frequency_hz", s.dither_frequency_hz, 10.0, 5000.0, "Hz");
    const bool has_beat = r.has("peak_beat_hz");
    const bool has_amp = r.has("amplitude_arcsec");
    if (has_beat && has_amp) {
      throw ScenarioError("dither: give either peak_beat_hz or amplitude_arcsec, not both");
    }
    if (has_amp) {
      s.dither_peak_beat_hz.reset();
      r.optional_number("amplitude_arcsec", s.dither_amplitude_arcsec, 0.0, 3600.0, "arcsec");
    } else if (has_beat) {
      r.optional_number("peak_beat_hz", s.dither_peak_beat_hz, 0.0, 5.0e6, "Hz");
    }
    r.number("initial_phase_deg", s.dither_initial_phase_deg, -360.0, 360.0, "deg");
    if (const json* ni = r.object("noise_injection")) {
      ObjectReader n(*ni, "dither.noise_injection");
      n.choice("model", s.noise_model,
               {{"angle_envelope", NoiseInjectionModel::AngleEnvelope},
                {"rate_envelope", NoiseInjectionModel::RateEnvelope}});
      n.number("sigma_percent", s.noise_injection_percent, 0.0, 20.0, "%");
      n.finish();
    }
    if (const json* outages = r.get("outages")) {
      if (!outages->is_array()) {
        throw ScenarioError(fmt::format("dither.outages: expected an array of {{start_s, duration_s, ring_time_s}}, got {}",
                                        type_name(*outages)));
      }
      double end_before = -1.0;
      for (std::size_t i = 0; i < outages->size(); ++i) {
        const std::string path = fmt::format("dither.outages[{}]", i);
        ObjectReader o((*outages)[i], path);
        DitherOutage out;
        o.number("start_s", out.start_s, 0.0, 1e6, "s");
        o.number("duration_s", out.duration_s, 0.0, 1e6, "s");
        o.number("ring_time_s", out.ring_time_s, 0.005, 10.0, "s");
        o.finish();
        if (out.start_s < end_before) {
          throw ScenarioError(fmt::format("{}.start_s: {} s is before the end of the outage before it ({} s); outages must "
                                          "be in time order and must not overlap", path, out.start_s, end_before));
        }
        end_before = out.start_s + out.duration_s;
        s.dither_outages.push_back(out);
      }
    }
    r.finish();
  }
  if (const json* l = top.object("lockin")) {
    ObjectReader r(*l, "lockin");
    r.number("rate_deg_per_h", s.lockin_deg_per_h, 0.0, 1.0e5, "deg/h");
    r.number("phase_deg", s.lockin_phase_deg, -360.0, 360.0, "deg");
    if (const json* dr = r.object("drift")) {
      ObjectReader n(*dr, "lockin.drift");
      n.number("magnitude_percent", s.lockin_drift_percent, -90.0, 300.0, "% over the run");
      n.number("phase_deg", s.lockin_phase_drift_deg, -360.0, 360.0, "deg over the run");
      n.finish();
    }
    r.finish();
  }
  if (const json* q = top.object("intrinsic_noise")) {
    ObjectReader r(*q, "intrinsic_noise");
    r.number("arw_deg_per_rt_h", s.intrinsic_arw_deg_per_rt_h, 0.0, 1.0, "deg/sqrt(h)");
    r.finish();
  }
  if (const json* ro = top.object("readout")) {
    ObjectReader r(*ro, "readout");
    r.number("offset_angle_deg", s.offset_angle_deg, -360.0, 360.0, "deg");
    r.number("quadrature_error_deg", s.quadrature_error_deg, -30.0, 30.0, "deg");
    for (auto [key, ch] : {std::pair{"ch1", &s.ch1}, std::pair{"ch2", &s.ch2}}) {
      if (const json* c = r.object(key)) {
        ObjectReader cr(*c, fmt::format("readout.{}", key));
        cr.number("amplitude_v", ch->amplitude_v, 0.0, 100.0, "V");
        cr.number("offset_v", ch->offset_v, -100.0, 100.0, "V");
        cr.number("bandwidth_hz", ch->bandwidth_hz, 0.0, 1.0e9, "Hz (0 = unlimited)");
        cr.number("noise_v_rms", ch->noise_v_rms, 0.0, 10.0, "V rms");
        cr.finish();
      }
    }
    r.finish();
  }
  if (const json* a = top.object("adc")) {
    ObjectReader r(*a, "adc");
    r.integer("bits", s.adc_bits, 8, 16);
    r.number("full_scale_v", s.adc_full_scale_v, 1e-3, 100.0, "V");
    r.number("sample_rate_hz", s.sample_rate_hz, 1.0e3, 20.0e6, "Hz");
    r.finish();
  }
  if (const json* it = top.object("integrator")) {
    ObjectReader r(*it, "integrator");
    r.integer("substeps", s.integrator_substeps, 1, 16);
    r.finish();
  }
  if (const json* t = top.object("truth")) {
    ObjectReader r(*t, "truth");
    r.number("period_s", s.truth_period_s, 1e-4, 3600.0, "s");
    r.finish();
  }
  top.finish();

  // Cross-field checks.
  const Derived d = derive(s);
  const double nyquist_hz = 0.5 * s.sample_rate_hz;
  if (d.max_beat_hz >= 0.8 * nyquist_hz) {
    throw ScenarioError(fmt::format(
        "adc.sample_rate_hz: {} Hz would alias the beat signal: the beat reaches {:.0f} Hz (dither plus input), "
        "which must stay below 80 % of the Nyquist frequency ({:.0f} Hz); raise the sample rate to at least "
        "{:.0f} Hz or lower the dither",
        s.sample_rate_hz, d.max_beat_hz, nyquist_hz, d.max_beat_hz / 0.4));
  }
  const double wl_dt = d.lockin_beat_rad_per_s * (1.0 + std::fabs(s.lockin_drift_percent) / 100.0) /
                       (s.sample_rate_hz * s.integrator_substeps);
  if (wl_dt > 0.02) {
    throw ScenarioError(fmt::format(
        "integrator.substeps: {} grid points per sample leave {:.3f} rad of lock-in phase per grid step (at most "
        "0.02 allowed); raise integrator.substeps to at least {:.0f} or the sample rate",
        s.integrator_substeps, wl_dt, std::ceil(s.integrator_substeps * wl_dt / 0.02)));
  }
  const double per = s.truth_period_s * s.sample_rate_hz;
  if (std::fabs(per - std::round(per)) > 1e-6 * per) {
    throw ScenarioError(fmt::format("truth.period_s: {} s is not a whole number of samples at {} Hz",
                                    s.truth_period_s, s.sample_rate_hz));
  }
  if (s.input_kind == InputKind::Profile && s.profile.front().time_s > 0.0) {
    throw ScenarioError(fmt::format("input.file: the profile starts at {} s; it must start at or before 0 s",
                                    s.profile.front().time_s));
  }
  return s;
}

Scenario parse_scenario_text(std::string_view text, std::string_view source_name,
                             const std::filesystem::path& base_dir) {
  json doc;
  try {
    doc = json::parse(text.begin(), text.end(), nullptr, true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {
    throw ScenarioError(fmt::format("{}: not valid JSON: {}", source_name, e.what()));
  }
  try {
    return parse_scenario(doc, base_dir);
  } catch (const ScenarioError& e) {
    throw ScenarioError(fmt::format("{}: {}", source_name, e.what()));
  }
}

std::vector<std::string> builtin_scenario_names() { return {"paper", "paper-noisy"}; }

std::string_view builtin_scenario_text(std::string_view name) {
  if (name == "paper") return builtin::paper_json;
  if (name == "paper-noisy") return builtin::paper_noisy_json;
  return {};
}

json scenario_document(const std::string& name_or_path, std::filesystem::path* base_dir) {
  std::string text;
  std::string source = name_or_path;
  if (const auto b = builtin_scenario_text(name_or_path); !b.empty()) {
    text = std::string(b);
    source = fmt::format("built-in scenario \"{}\"", name_or_path);
    if (base_dir) *base_dir = std::filesystem::current_path();
  } else {
    std::error_code ec;
    if (std::filesystem::is_directory(name_or_path, ec)) {
      throw ScenarioError(fmt::format("{}: is a folder, not a scenario file", name_or_path));
    }
    std::ifstream in(name_or_path, std::ios::binary);
    if (!in) {
      std::string names;
      for (const auto& n : builtin_scenario_names()) names += " " + n;
      throw ScenarioError(fmt::format("{}: no such scenario file (built-in names:{})", name_or_path, names));
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
    if (base_dir) *base_dir = std::filesystem::absolute(name_or_path).parent_path();
  }
  try {
    return json::parse(text, nullptr, true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {
    throw ScenarioError(fmt::format("{}: not valid JSON: {}", source, e.what()));
  }
}

Scenario load_scenario(const std::string& name_or_path) {
  std::filesystem::path base;
  const json doc = scenario_document(name_or_path, &base);
  try {
    return parse_scenario(doc, base);
  } catch (const ScenarioError& e) {
    throw ScenarioError(fmt::format("{}: {}", name_or_path, e.what()));
  }
}

void apply_override(json& doc, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ScenarioError(fmt::format("--set \"{}\": expected path=value, e.g. adc.bits=12", assignment));
  }
  const std::string path = assignment.substr(0, eq);
  const std::string value_text = assignment.substr(eq + 1);
  json value;
  try {
    value = json::parse(value_text);
  } catch (const json::parse_error&) {
    value = value_text;  // a bare word is a string: model=rate_envelope
  } catch (const json::out_of_range&) {
    throw ScenarioError(fmt::format("{}: value {} is not finite (number overflow)", path, value_text));
  }
  json* node = &doc;
  std::size_t start = 0;
  for (;;) {
    const auto dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (key.empty()) throw ScenarioError(fmt::format("--set \"{}\": empty field name", assignment));
    if (!node->is_object()) throw ScenarioError(fmt::format("--set \"{}\": {} is not an object", assignment, key));
    if (dot == std::string::npos) {
      (*node)[key] = value;
      return;
    }
    node = &(*node)[key];
    if (node->is_null()) *node = json::object();
    start = dot + 1;
  }
}

void apply_overrides(json& doc, const std::vector<std::string>& assignments) {
  const json input_before = doc.is_object() && doc.contains("input") ? doc["input"] : json();
  std::set<std::string> input_fields_set;
  for (const auto& a : assignments) {
    apply_override(doc, a);
    const std::string path = a.substr(0, a.find('='));
    if (path.rfind("input.", 0) == 0) input_fields_set.insert(path.substr(6));
  }
  if (!input_fields_set.count("kind") || !input_before.is_object() || !doc["input"].is_object()) return;
  if (input_before.contains("kind") && input_before["kind"] == doc["input"]["kind"]) return;
  for (const auto& [field, value] : input_before.items()) {
    if (!input_fields_set.count(field)) doc["input"].erase(field);
  }
}

std::vector<std::filesystem::path> scenario_files(const std::string& name_or_path, const Scenario& s,
                                                  const std::filesystem::path& base_dir) {
  std::vector<std::filesystem::path> files;
  if (builtin_scenario_text(name_or_path).empty()) files.emplace_back(name_or_path);
  if (s.input_kind == InputKind::Profile) {
    std::filesystem::path p(s.profile_file);
    files.push_back(p.is_relative() && !base_dir.empty() ? base_dir / p : p);
  }
  return files;
}

namespace {
const char* name_of(Geometry g) { return g == Geometry::Triangle ? "triangle" : "square"; }
const char* name_of(NoiseInjectionModel m) {
  return m == NoiseInjectionModel::AngleEnvelope ? "angle_envelope" : "rate_envelope";
}
const char* name_of(EarthAxis a) {
  return a == EarthAxis::Up ? "up" : (a == EarthAxis::North ? "north" : "east");
}
json channel_json(const ChannelReadout& c) {
  return {{"amplitude_v", c.amplitude_v}, {"offset_v", c.offset_v}, {"bandwidth_hz", c.bandwidth_hz},
          {"noise_v_rms", c.noise_v_rms}};
}
}  // namespace

json to_json(const Scenario& s) {
  json in;
  switch (s.input_kind) {
    case InputKind::Earth:
      in = {{"kind", "earth"}, {"latitude_deg", s.latitude_deg}, {"axis", name_of(s.earth_axis)}};
      break;
    case InputKind::Constant: in = {{"kind", "constant"}, {"rate_deg_per_h", s.constant_rate_deg_per_h}}; break;
    case InputKind::Profile: in = {{"kind", "profile"}, {"file", s.profile_file}}; break;
  }
  json dither = {{"frequency_hz", s.dither_frequency_hz},
                 {"initial_phase_deg", s.dither_initial_phase_deg},
                 {"noise_injection", {{"model", name_of(s.noise_model)}, {"sigma_percent", s.noise_injection_percent}}}};
  if (!s.dither_outages.empty()) {
    json outages = json::array();
    for (const auto& o : s.dither_outages) {
      outages.push_back({{"start_s", o.start_s}, {"duration_s", o.duration_s}, {"ring_time_s", o.ring_time_s}});
    }
    dither["outages"] = outages;
  }
  if (s.dither_amplitude_arcsec) {
    dither["amplitude_arcsec"] = *s.dither_amplitude_arcsec;
  } else {
    dither["peak_beat_hz"] = s.dither_peak_beat_hz.value_or(0.0);
  }
  json j = {
      {"name", s.name},
      {"description", s.description},
      {"seed", s.seed},
      {"duration_s", s.duration_s},
      {"gyro", {{"path_length_m", s.path_length_m}, {"geometry", name_of(s.geometry)}, {"wavelength_nm", s.wavelength_nm}}},
      {"input", in},
      {"dither", dither},
      {"lockin",
       {{"rate_deg_per_h", s.lockin_deg_per_h},
        {"phase_deg", s.lockin_phase_deg},
        {"drift", {{"magnitude_percent", s.lockin_drift_percent}, {"phase_deg", s.lockin_phase_drift_deg}}}}},
      {"intrinsic_noise", {{"arw_deg_per_rt_h", s.intrinsic_arw_deg_per_rt_h}}},
      {"readout",
       {{"offset_angle_deg", s.offset_angle_deg},
        {"quadrature_error_deg", s.quadrature_error_deg},
        {"ch1", channel_json(s.ch1)},
        {"ch2", channel_json(s.ch2)}}},
      {"adc", {{"bits", s.adc_bits}, {"full_scale_v", s.adc_full_scale_v}, {"sample_rate_hz", s.sample_rate_hz}}},
      {"integrator", {{"substeps", s.integrator_substeps}}},
      {"truth", {{"period_s", s.truth_period_s}}},
  };
  if (s.initial_phase_deg) j["initial_phase_deg"] = *s.initial_phase_deg;
  return j;
}

Derived derive(const Scenario& s) {
  Derived d{};
  const double L = s.path_length_m;
  const double lambda = s.wavelength_nm * 1e-9;
  const double area = s.geometry == Geometry::Triangle ? std::sqrt(3.0) / 36.0 * L * L : L * L / 16.0;
  d.scale_factor_fringes_per_rad = 4.0 * area / (L * lambda);
  const double K = d.scale_factor_fringes_per_rad;
  d.fringe_arcsec = 1.0 / K / kRadPerArcsec;
  d.lockin_beat_rad_per_s = kTwoPi * K * deg_per_h_to_rad_per_s(s.lockin_deg_per_h);
  const double wd = kTwoPi * s.dither_frequency_hz;
  if (s.dither_amplitude_arcsec) {
    d.dither_amplitude_rad = *s.dither_amplitude_arcsec * kRadPerArcsec;
  } else {
    d.dither_amplitude_rad = s.dither_peak_beat_hz.value_or(0.0) / (K * wd);
  }
  d.dither_peak_beat_hz = K * d.dither_amplitude_rad * wd;
  switch (s.input_kind) {
    case InputKind::Earth: {
      const double lat = s.latitude_deg * kRadPerDeg;
      const double f = s.earth_axis == EarthAxis::Up ? std::sin(lat)
                       : s.earth_axis == EarthAxis::North ? std::cos(lat) : 0.0;
      d.input_rate_rad_per_s = kEarthRate_rad_per_s * f;
      d.max_input_rate_rad_per_s = std::fabs(d.input_rate_rad_per_s);
      break;
    }
    case InputKind::Constant:
      d.input_rate_rad_per_s = deg_per_h_to_rad_per_s(s.constant_rate_deg_per_h);
      d.max_input_rate_rad_per_s = std::fabs(d.input_rate_rad_per_s);
      break;
    case InputKind::Profile:
      d.input_rate_rad_per_s = 0.0;
      for (const auto& p : s.profile) {
        d.max_input_rate_rad_per_s = std::max(d.max_input_rate_rad_per_s, std::fabs(deg_per_h_to_rad_per_s(p.rate_deg_per_h)));
      }
      break;
  }
  d.intrinsic_beat_rad_per_rt_s = kTwoPi * K * arw_deg_rt_h_to_rad_rt_s(s.intrinsic_arw_deg_per_rt_h);
  // Amplitudes are clamped to 1 +- 4 sigma of noise injection (simulator.cpp).
  // The angle-envelope model adds the envelope's own derivative: |dA/dphi| is
  // at most 15/(4 pi) = 1.2 times the step between two amplitudes (8 sigma),
  // so |rate| <= w (A + 1.2 dA).
  // An outage's ring-down or build-up moves the amplitude by up to
  // 1 / (2 f_d tau) of it per half cycle, a step like noise injection's.
  double outage_step = 0.0;
  for (const auto& o : s.dither_outages) outage_step = std::max(outage_step, 1.0 / (2.0 * s.dither_frequency_hz * o.ring_time_s));
  const double amp_max = 1.0 + 14.0 * s.noise_injection_percent / 100.0 + 2.4 * outage_step;
  d.max_beat_hz = d.dither_peak_beat_hz * amp_max + K * d.max_input_rate_rad_per_s +
                  d.lockin_beat_rad_per_s * (1.0 + std::fabs(s.lockin_drift_percent) / 100.0) / kTwoPi;
  return d;
}

}  // namespace rlg::sim
