// A simulation scenario: every physical and instrument parameter of one run.
//
// Scenarios are JSON files (sim/scenarios/*.json are the named ones, embedded
// in the programs). Each field, its unit and its allowed range are listed in
// README.md ("Scenario files"); parse_scenario() refuses an unknown field, a
// wrong type, a non-finite or out-of-range value with a message that names the
// field's full path and the allowed range.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace rlg::sim {

/// Raised for every invalid scenario; what() names the field.
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Geometry { Triangle, Square };
enum class InputKind { Earth, Constant, Profile };
enum class EarthAxis { Up, North, East };
/// How the dither amplitude is randomised every half cycle (noise injection).
enum class NoiseInjectionModel {
  AngleEnvelope,  ///< the dither *angle* amplitude changes near each rate peak
  RateEnvelope,   ///< the dither *rate* amplitude changes; angle = its integral
};

struct RatePoint {
  double time_s;
  double rate_deg_per_h;
};

/// The dither stopping and starting again (a drive fault, a loop losing
/// lock): from `start_s` the block rings down with the time constant
/// `ring_time_s` (Q / (pi f_d)), and after `duration_s` the drive builds the
/// amplitude up again with the same time constant.
struct DitherOutage {
  double start_s = 0.0;
  double duration_s = 0.0;
  double ring_time_s = 0.05;
};

struct ChannelReadout {
  double amplitude_v = 0.8;      ///< fringe amplitude at the ADC input
  double offset_v = 0.0;         ///< DC offset at the ADC input
  double bandwidth_hz = 2.0e6;   ///< first-order -3 dB bandwidth; 0 = unlimited
  double noise_v_rms = 3.0e-4;   ///< additive white noise at the ADC input
};

struct Scenario {
  std::string name = "custom";
  std::string description;
  std::uint64_t seed = 1;
  double duration_s = 60.0;

  // gyro
  double path_length_m = 0.28;
  Geometry geometry = Geometry::Triangle;
  double wavelength_nm = 632.8;

  // input rate
  InputKind input_kind = InputKind::Earth;
  double latitude_deg = 28.2;
  EarthAxis earth_axis = EarthAxis::Up;
  double constant_rate_deg_per_h = 0.0;
  std::string profile_file;            ///< as written in the scenario
  std::vector<RatePoint> profile;      ///< loaded, time-sorted

  // dither
  double dither_frequency_hz = 359.0;
  std::optional<double> dither_peak_beat_hz = 150.0e3;   ///< exactly one of these two
  std::optional<double> dither_amplitude_arcsec;
  double dither_initial_phase_deg = 0.0;
  NoiseInjectionModel noise_model = NoiseInjectionModel::AngleEnvelope;
  double noise_injection_percent = 3.0;
  std::vector<DitherOutage> dither_outages;  ///< time-ordered, not overlapping

  // lock-in
  double lockin_deg_per_h = 109.0;
  double lockin_phase_deg = 0.0;
  double lockin_drift_percent = 0.0;    ///< change of magnitude over the run (linear)
  double lockin_phase_drift_deg = 0.0;  ///< change of coupling phase over the run (linear)

  // intrinsic white rate noise (quantum limit)
  double intrinsic_arw_deg_per_rt_h = 0.0;
  std::optional<double> initial_phase_deg;  ///< beat phase at t = 0; random from seed if absent

  // readout
  double offset_angle_deg = 30.0;
  double quadrature_error_deg = 0.0;
  ChannelReadout ch1{};
  ChannelReadout ch2{};

  // adc
  int adc_bits = 14;
  double adc_full_scale_v = 1.0;        ///< input range is +-full_scale_v
  double sample_rate_hz = 2.0e6;

  // integrator and truth
  int integrator_substeps = 1;          ///< grid points per ADC sample
  double truth_period_s = 1.0;
};

/// Parse and validate a scenario document. `base_dir` resolves a relative
/// rate-profile file name. Throws ScenarioError naming the offending field.
Scenario parse_scenario(const nlohmann::json& doc, const std::filesystem::path& base_dir = {});

/// Parse scenario text (JSON); syntax errors name the line and column.
Scenario parse_scenario_text(std::string_view text, std::string_view source_name,
                             const std::filesystem::path& base_dir = {});

/// Load a scenario from a file path, or a named built-in scenario
/// ("paper", "paper-noisy") when `name_or_path` is one of those names.
Scenario load_scenario(const std::string& name_or_path);

/// Apply "a.b.c=value" overrides (value is JSON: 12, 0.5, "rate_envelope")
/// to a scenario document before it is parsed.
void apply_override(nlohmann::json& doc, const std::string& assignment);

/// Apply every --set in order (apply_override). One that changes input.kind
/// drops the document's own fields of the input it replaces (an Earth
/// input's latitude_deg and axis when it becomes constant), unless a --set
/// gave them: `--set input.kind=constant --set input.rate_deg_per_h=300`.
void apply_overrides(nlohmann::json& doc, const std::vector<std::string>& assignments);

/// The scenario document for a name or path, before parsing (for overrides).
nlohmann::json scenario_document(const std::string& name_or_path, std::filesystem::path* base_dir);

/// The files a scenario was read from: its file (none for a built-in name)
/// and its rate profile (input.file), for a program to tell its outputs from.
std::vector<std::filesystem::path> scenario_files(const std::string& name_or_path, const Scenario& s,
                                                  const std::filesystem::path& base_dir);

/// Names of the built-in scenarios and their JSON text.
std::vector<std::string> builtin_scenario_names();
std::string_view builtin_scenario_text(std::string_view name);

/// The fully resolved scenario as JSON (every field, defaults filled in).
nlohmann::json to_json(const Scenario& s);

/// Quantities derived from a scenario that the physics uses.
struct Derived {
  double scale_factor_fringes_per_rad;   ///< K = 4A/(L lambda)
  double fringe_arcsec;                  ///< rotation angle of one beat fringe
  double lockin_beat_rad_per_s;          ///< W_L = 2 pi K Omega_L
  double dither_amplitude_rad;           ///< mean dither angle amplitude
  double dither_peak_beat_hz;            ///< K * amplitude * w_d
  double input_rate_rad_per_s;           ///< for Earth/constant input (profile: 0)
  double max_input_rate_rad_per_s;       ///< largest |input| (profile: its max)
  double intrinsic_beat_rad_per_rt_s;    ///< beat-phase white noise density
  double max_beat_hz;                    ///< bound on |psi'|/2pi over the run
};
Derived derive(const Scenario& s);

}  // namespace rlg::sim
