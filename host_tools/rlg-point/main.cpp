// rlg-point: one point of a parameter sweep, in process. Input: a point as
// JSON (a scenario document, seed, duration, firmware and analysis options);
// simulator -> firmware -> calibration (eqs. 7-8) -> compensation (eq. 6)
// -> Allan analysis, against the simulator's truth; output: one JSON row on
// stdout. No capture is written. rlg-sweep runs it on every point.
//
//   rlg-point point.json            run one point (or - for stdin)
//   rlg-point --resolve points.jsonl  check and resolve points, one per line (no run)
//   rlg-point --version
//
// Exit codes: 0 done, 2 invalid input (the message names the field), 1 any other failure.
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "allan.hpp"
#include "allan_report.hpp"
#include "calibration.hpp"
#include "command_line.hpp"
#include "experiment.hpp"
#include "records.hpp"
#include "standard_streams.hpp"
#include "rlg/sim/json_fields.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/units.hpp"
#include "rlg_point_version.hpp"

using rlg::host::message;

namespace {

using nlohmann::json;

/// Invalid input; what() names the field.
class PointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Fail {
  [[noreturn]] void operator()(const std::string& where, const std::string& what) const {
    throw PointError(fmt::format("{}: {}", where, what));
  }
};

struct Point {
  rlg::sim::Scenario scenario;
  rlg::host::FirmwareOptions firmware;
  rlg::fw::PipelineConfig pipeline;
  double calibration_min_span_s = 60;
  json normalized;  ///< everything that decides the numbers (the resume key's material)
};

const char* sync_name(rlg::fw::SyncMethod m) { return m == rlg::fw::SyncMethod::MidwayPhase ? "midway" : "turnaround"; }

Point parse_point(const json& j) {
  Point p;
  rlg::json_fields::FieldReader<Fail> top(j, "", Fail{}, "point");
  const json* scen = top.object("scenario");
  if (!scen) throw PointError("scenario: missing (a scenario document, as rlg-sim --show-scenario prints it)");
  if (!scen->is_object()) throw PointError(fmt::format("scenario: expected an object, got {}", rlg::json_fields::type_name(*scen)));
  if (!top.has("seed")) throw PointError("seed: missing (a non-negative integer)");
  if (!top.has("duration_s")) throw PointError("duration_s: missing (simulated seconds)");
  std::uint64_t seed = 0;
  top.unsigned64("seed", seed);
  double duration = 0;
  top.number("duration_s", duration, 1.0, 1e6, "s");
  std::string base_dir;
  top.string("base_dir", base_dir);
  // A point resolved by another build (a worker with a stale rlg-point) would
  // give its numbers under the wrong key: refuse it.
  std::string version = RLG_POINT_VERSION;
  top.string("firmware_version", version);
  if (version != RLG_POINT_VERSION) {
    throw PointError(fmt::format("firmware_version: the point was resolved for {}, this rlg-point is {} "
                                 "(build the same sources on every worker)", version, RLG_POINT_VERSION));
  }
  if (const json* f = top.object("firmware")) {
    rlg::json_fields::FieldReader<Fail> r(*f, "firmware", Fail{});
    r.number("output_rate_hz", p.firmware.output_rate_hz, 0.001, 1000, "records/s");
    r.choice("sync", p.firmware.sync, {{"turnaround", rlg::fw::SyncMethod::Turnaround}, {"midway", rlg::fw::SyncMethod::MidwayPhase}});
    r.integer("boxcar", p.firmware.boxcar, 1, 16, "turnarounds");
    r.integer("window_half_width", p.firmware.window_half_width, 0, 1528, "samples (0 = 340 us worth at 359 Hz)");
    r.boolean("interpolation", p.firmware.interpolation);
    r.finish();
  }
  if (const json* a = top.object("analysis")) {
    rlg::json_fields::FieldReader<Fail> r(*a, "analysis", Fail{});
    r.number("calibration_min_span_s", p.calibration_min_span_s, 1.0, 1e6, "s");
    r.finish();
  }
  top.finish();
  json doc = *scen;
  doc["seed"] = seed;
  doc["duration_s"] = duration;
  try {
    p.scenario = rlg::sim::parse_scenario(doc, base_dir);
  } catch (const rlg::sim::ScenarioError& e) {
    throw PointError(fmt::format("scenario.{}", e.what()));
  }
  try {
    p.pipeline = rlg::host::pipeline_config(p.scenario, p.firmware);
  } catch (const std::invalid_argument& e) {
    throw PointError(fmt::format("firmware.{}", e.what()));
  }
  p.normalized = {{"scenario", rlg::sim::to_json(p.scenario)},
                  {"seed", seed},
                  {"duration_s", duration},
                  {"firmware",
                   {{"output_rate_hz", p.firmware.output_rate_hz},
                    {"sync", sync_name(p.firmware.sync)},
                    {"boxcar", p.firmware.boxcar},
                    {"window_half_width", p.firmware.window_half_width},
                    {"interpolation", p.firmware.interpolation}}},
                  {"analysis", {{"calibration_min_span_s", p.calibration_min_span_s}}},
                  {"firmware_version", RLG_POINT_VERSION}};
  if (!base_dir.empty()) p.normalized["base_dir"] = base_dir;
  return p;
}

json derived_json(const rlg::sim::Scenario& s) {
  const auto d = rlg::sim::derive(s);
  const double K = d.scale_factor_fringes_per_rad;
  return {{"scale_factor_fringes_per_rad", K},
          {"arcsec_per_count", d.fringe_arcsec / 4.0},
          {"dither_peak_beat_hz", d.dither_peak_beat_hz},
          // The dither bias: the peak rate of the mean dither, A w_d = peak beat / K.
          {"dither_bias_deg_per_h", rlg::sim::rad_per_s_to_deg_per_h(d.dither_peak_beat_hz / K)},
          {"input_rate_deg_per_h", rlg::sim::rad_per_s_to_deg_per_h(d.input_rate_rad_per_s)},
          {"lockin_beat_rad_per_s", d.lockin_beat_rad_per_s}};
}

json parse_text(const std::string& text, const std::string& source) {
  try {
    return json::parse(text, nullptr, true, true);
  } catch (const json::parse_error& e) {
    throw PointError(fmt::format("not valid JSON: {}", e.what()));
  }
  (void)source;
}

std::string read_all(const std::string& file) {
  std::FILE* f = file == "-" ? stdin : std::fopen(file.c_str(), "rb");
  if (!f) throw std::runtime_error(fmt::format("{}: cannot open", file));
  std::string out;
  char buf[65536];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) out.append(buf, n);
  const bool bad = std::ferror(f) != 0;
  if (f != stdin) std::fclose(f);
  if (bad) throw std::runtime_error(fmt::format("{}: read error", file));
  return out;
}

json opt(const std::optional<double>& v) { return v && std::isfinite(*v) ? json(*v) : json(nullptr); }

json run_point(const Point& p, bool quiet) {
  using namespace rlg;
  const auto progress = [&](double f, double speed) {
    message(stderr, "\rrlg-point: {:5.1f} %, {:.1f}x real time {}", 100.0 * f, speed, f >= 1.0 ? "\n" : "");
  };
  const host::ExperimentRun run =
      host::run_experiment(p.scenario, p.pipeline, quiet ? host::Progress{} : host::Progress(progress));
  const double tau0 = static_cast<double>(run.output_period_samples) / run.fs;
  const double k = run.arcsec_per_count / tau0;  // counts per record -> deg/h
  json row;
  row["firmware_version"] = RLG_POINT_VERSION;
  row["seed"] = p.scenario.seed;
  row["duration_s"] = p.scenario.duration_s;
  // Calibration on the point's own records (flagged ones left out, as rlg-calib).
  host::CalibrationOptions co;
  co.sample_rate_hz = run.fs;
  co.arcsec_per_count = run.arcsec_per_count;
  co.min_span_s = p.calibration_min_span_s;
  std::optional<host::Calibration> cal;
  std::string cal_error;
  try {
    cal = host::calibrate(run.records, co);
  } catch (const host::CalibrationError& e) {
    cal_error = e.what();
  }
  // Before (X) and after (G) from the unflagged records, as rlg-paper does.
  std::vector<double> x, g;
  std::vector<const host::Record*> used;
  std::uint32_t status_or = 0;
  std::vector<std::uint64_t> bit_counts(32, 0);  // every bit of the 32-bit record status (the named ones become columns)
  for (const auto& r : run.records) {
    status_or |= r.status;
    for (std::size_t b = 0; b < bit_counts.size(); ++b) bit_counts[b] += (r.status >> b) & 1U;
    if (r.status != 0) continue;
    used.push_back(&r);
    x.push_back(r.x_counts * k);
    if (cal) g.push_back((r.x_counts - cal->a * r.y_samples - cal->b * r.z_samples) * k);
  }
  // The headline ARW of X, G and the truth floor: the IEEE 952 fit's N, as
  // rlg-paper reports it (the slope-line readings beside).
  std::vector<host::AdevPoint> adev_x, adev_g, adev_f;
  const auto few = [](const std::vector<double>& v) { return v.size() < 8; };
  const host::ArwReadings ax = few(x) ? host::ArwReadings{} : host::arw_readings(x, tau0, &adev_x);
  const host::ArwReadings ag = !cal || few(g) ? host::ArwReadings{} : host::arw_readings(g, tau0, &adev_g);
  const std::vector<double> floor_rate = host::truth_floor_rate_deg_h(run, used);
  const host::ArwReadings af = few(floor_rate) ? host::ArwReadings{} : host::arw_readings(floor_rate, tau0, &adev_f);
  const auto arw_x = ax.arw, arw_g = ag.arw, arw_floor = af.arw;
  row["arw_before_deg_rt_h"] = opt(arw_x);
  row["arw_after_deg_rt_h"] = opt(arw_g);
  row["arw_floor_deg_rt_h"] = opt(arw_floor);
  row["arw_before_slope_line_deg_rt_h"] = opt(ax.arw_line);
  row["arw_after_slope_line_deg_rt_h"] = opt(ag.arw_line);
  row["arw_floor_slope_line_deg_rt_h"] = opt(af.arw_line);
  row["angle_noise_after_arcsec"] = opt(ag.angle_noise_arcsec);
  // A ratio needs both readings: a fit without a white-noise term (N = 0,
  // too few records to resolve it) gives no ratio, not a ratio of 0.
  const auto ratio = [](const std::optional<double>& num, const std::optional<double>& den) {
    return num && den && *num > 0 && *den > 0 ? std::optional<double>(*num / *den) : std::nullopt;
  };
  row["improvement"] = opt(ratio(arw_x, arw_g));
  row["after_over_floor"] = opt(ratio(arw_g, arw_floor));
  row["calibrated"] = cal.has_value();
  row["calibration_error"] = cal_error;
  row["a"] = opt(cal ? std::optional<double>(cal->a) : std::nullopt);
  row["b"] = opt(cal ? std::optional<double>(cal->b) : std::nullopt);
  row["lockin_true_deg_h"] = p.scenario.lockin_deg_per_h;
  row["offset_angle_true_deg"] = p.scenario.offset_angle_deg;
  std::optional<double> lockin, lockin_err, lockin_se, offset, offset_err, offset_se;
  if (cal) {
    lockin = cal->lockin_deg_per_h;
    if (lockin && p.scenario.lockin_deg_per_h > 0) {
      lockin_err = 100.0 * (*lockin / p.scenario.lockin_deg_per_h - 1.0);
      lockin_se = 100.0 * *cal->lockin_se_deg_per_h / p.scenario.lockin_deg_per_h;
    }
    offset = cal->offset_angle_deg;
    offset_err = std::remainder(*offset - p.scenario.offset_angle_deg, 360.0);
    offset_se = cal->offset_angle_se_deg;
  }
  row["lockin_est_deg_h"] = opt(lockin);
  row["lockin_error_percent"] = opt(lockin_err);
  row["lockin_se_percent"] = opt(lockin_se);
  row["offset_angle_est_deg"] = opt(offset);
  row["offset_angle_error_deg"] = opt(offset_err);
  row["offset_angle_se_deg"] = opt(offset_se);
  const auto xe = host::x_error_vs_truth(run);
  row["x_error_rms_counts"] = opt(xe ? std::optional<double>(xe->rms_counts) : std::nullopt);
  row["x_error_periods"] = xe ? xe->spans : 0;
  row["status_or"] = status_or;
  for (std::size_t b = 0; b < bit_counts.size(); ++b) {
    const std::string name = host::status_names(1U << b);
    if (name.rfind("unknown", 0) != 0) row["flag_" + name] = bit_counts[b];
  }
  row["records"] = run.records.size();
  row["records_unflagged"] = x.size();
  row["crossings"] = run.firmware_crossings;
  row["truth_crossings"] = run.truth_crossings;
  const auto d = derived_json(p.scenario);
  row["dither_bias_deg_h"] = d["dither_bias_deg_per_h"];
  row["input_rate_deg_h"] = d["input_rate_deg_per_h"];
  row["wall_s"] = run.wall_s;
  // Processor time of the whole point (one thread): what a point costs on a shared machine.
  row["cpu_s"] = static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  const rlg::host::StandardStreams streams = rlg::host::guard_standard_streams();
  CLI::App app{"One sweep point in process: simulate -> firmware -> calibration -> compensation -> Allan analysis "
               "against the simulator's truth; one JSON row on stdout, no capture written."};
  std::string input;
  bool resolve = false, version = false, quiet = false;
  std::string show;
  app.add_option("point", input, "the point (JSON file, - for stdin); with --resolve one point per line");
  app.add_flag("--resolve", resolve, "check and resolve the points (one JSON per line), print each resolved "
               "point with its derived constants, run nothing");
  app.add_flag("--version", version, "print the version (part of rlg-sweep's resume key) and exit");
  app.add_flag("-q,--quiet", quiet, "no progress line");
  app.add_option("--show-scenario", show, "print a scenario (built-in name or JSON file) resolved, every field "
                 "filled in, as a point's scenario document, and exit");
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;
  if (streams.stdout_closed) {
    message(stderr, "rlg-point: stdout is closed (started with >&-): nowhere to write the result\n");
    return 2;
  }
  if (version) return rlg::host::write_data(fmt::format("{}\n", RLG_POINT_VERSION), "rlg-point", "the version") ? 0 : 1;
  if (!show.empty()) {
    std::string text;
    try {
      std::filesystem::path base;
      const auto doc = rlg::sim::scenario_document(show, &base);
      text = rlg::sim::to_json(rlg::sim::parse_scenario(doc, base)).dump(2) + "\n";
    } catch (const std::exception& e) {
      message(stderr, "rlg-point: invalid scenario: {}: {}\n", show, e.what());
      return 2;
    }
    return rlg::host::write_data(text, "rlg-point", "the scenario") ? 0 : 1;
  }
  if (input.empty()) {
    message(stderr, "rlg-point: give a point file (or - for stdin)\n");
    return 2;
  }
  if (input == "-" && streams.stdin_closed) {
    message(stderr, "rlg-point: -: stdin is closed (started with <&-): there is no point to read\n");
    return 2;
  }
  const std::string source = input == "-" ? "<stdin>" : input;
  std::string text;
  try {
    text = read_all(input);
  } catch (const std::exception& e) {
    message(stderr, "rlg-point: {}\n", e.what());
    return 2;
  }
  if (resolve) {
    std::istringstream lines(text);
    std::string line, out;
    int n = 0;
    try {
      while (std::getline(lines, line)) {
        ++n;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        const Point p = parse_point(parse_text(line, source));
        json resolved = p.normalized;
        resolved["derived"] = derived_json(p.scenario);
        out += resolved.dump() + "\n";
      }
    } catch (const PointError& e) {
      message(stderr, "rlg-point: invalid point: {}:{}: {}\n", source, n, e.what());
      return 2;
    }
    return rlg::host::write_data(out, "rlg-point", "the resolved points") ? 0 : 1;
  }
  Point p;
  try {
    p = parse_point(parse_text(text, source));
  } catch (const PointError& e) {
    message(stderr, "rlg-point: invalid point: {}: {}\n", source, e.what());
    return 2;
  }
  try {
    // The row is the point's whole result: a failed write (a closed pipe, a
    // full disk) must not look like success to rlg-sweep.
    return rlg::host::write_data(run_point(p, quiet).dump() + "\n", "rlg-point", "the row") ? 0 : 1;
  } catch (const std::exception& e) {
    message(stderr, "rlg-point: {}\n", e.what());
    return 1;
  }
}
