#include "calibration.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <tuple>
#include <utility>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "records.hpp"
#include "rlg/fw/status.hpp"
#include "rlg/sim/json_fields.hpp"

namespace rlg::host {

Calibration calibrate(const std::vector<Record>& records, const CalibrationOptions& opt) {
  if (!(opt.sample_rate_hz > 0)) throw CalibrationError("the sample rate is needed (records header or --fs)");
  std::vector<const Record*> use;
  std::size_t flagged = 0;
  std::uint32_t flags_seen = 0;
  for (const auto& r : records) {
    flags_seen |= r.status;
    if (r.status != 0) {
      if (!opt.exclude_flagged) {
        throw CalibrationError(fmt::format("record {} has status 0x{:04x} (use the default exclusion of flagged "
                                           "records, or clean data)", r.sequence, r.status));
      }
      ++flagged;
      continue;
    }
    use.push_back(&r);
  }
  Calibration c;
  c.records_excluded = flagged;
  c.records_used = use.size();
  // Why the flagged records were left out, when they are why too few remain.
  const std::string left_out =
      flagged == 0 ? std::string()
                   : fmt::format(" ({} flagged records left out: {}){}", flagged, status_names(flags_seen),
                                 (flags_seen & fw::status_bits::kDynamicLockin) != 0
                                     ? "; the gyro was in dynamic lock-in (its crossings repeat their phase every dither "
                                       "cycle, as without noise injection): a and b cannot be measured there, calibrate "
                                       "with noise injection on"
                                     : "");
  if (use.size() < 3) {
    throw CalibrationError(fmt::format("only {} usable records: too short to calibrate{}", use.size(), left_out));
  }
  const double period = use.size() > 1 ? (use.back()->t_end_s - use.front()->t_end_s) / static_cast<double>(use.size() - 1) : 0;
  c.span_s = use.back()->t_end_s - use.front()->t_end_s + period;
  if (c.span_s < opt.min_span_s) {
    throw CalibrationError(fmt::format("{:.1f} s of usable records is too short: at least {:.0f} s are needed "
                                       "(the paper uses 10 min to 1 h){}", c.span_s, opt.min_span_s, left_out));
  }
  const auto n = static_cast<Eigen::Index>(use.size());
  Eigen::VectorXd X(n), Y(n), Z(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    X(i) = use[static_cast<std::size_t>(i)]->x_counts;
    Y(i) = use[static_cast<std::size_t>(i)]->y_samples;
    Z(i) = use[static_cast<std::size_t>(i)]->z_samples;
  }
  const double mx = X.mean(), my = Y.mean(), mz = Z.mean();
  const Eigen::VectorXd dx = X.array() - mx, dy = Y.array() - my, dz = Z.array() - mz;
  const double nn = static_cast<double>(n - 1);
  Eigen::Matrix2d C;
  C << dy.dot(dy) / nn, dy.dot(dz) / nn, dy.dot(dz) / nn, dz.dot(dz) / nn;
  const Eigen::Vector2d r(dx.dot(dy) / nn, dx.dot(dz) / nn);
  // Singular covariance: no crossings (Y, Z constant) or Y, Z collinear.
  const double scale = C.trace();
  if (!(scale > 0) || std::fabs(C.determinant()) <= 1e-12 * scale * scale) {
    throw CalibrationError("the covariance of Y and Z is singular (no crossings in the records?): cannot solve eq. 7");
  }
  const Eigen::Vector2d ab = C.ldlt().solve(r);
  c.a = ab(0);
  c.b = ab(1);
  const Eigen::VectorXd resid = dx - c.a * dy - c.b * dz;
  const double var_resid = resid.squaredNorm() / static_cast<double>(n - 3);
  const Eigen::Matrix2d cov_ab = C.inverse() * var_resid / nn;
  c.a_se = std::sqrt(cov_ab(0, 0));
  c.b_se = std::sqrt(cov_ab(1, 1));
  c.ab_cov = cov_ab(0, 1);
  c.explained_fraction = 1.0 - resid.squaredNorm() / dx.squaredNorm();
  // Records with absurd values (X = 1e308) overflow the sums: refuse rather
  // than hand a NaN on to the calibration file.
  for (const auto& [name, v] : {std::pair{"a", c.a}, std::pair{"b", c.b}, std::pair{"the standard error of a", c.a_se},
                                std::pair{"the standard error of b", c.b_se}}) {
    if (!std::isfinite(v)) {
      throw CalibrationError(fmt::format("the regression gives {} = {}: the records' X, Y, Z overflow the covariance "
                                         "sums (largest |X| {:.3g}, |Y| {:.3g}, |Z| {:.3g})", name, v,
                                         X.cwiseAbs().maxCoeff(), Y.cwiseAbs().maxCoeff(), Z.cwiseAbs().maxCoeff()));
    }
  }
  constexpr double kPi = 3.14159265358979323846;
  c.lockin_beat_rad_per_s = (2 * kPi / 4) * opt.sample_rate_hz * std::hypot(c.a, c.b);
  c.offset_angle_deg = (std::atan2(c.a, c.b) - kPi / 4) * 180.0 / kPi;
  // Their standard errors to first order: the gradients of |(a, b)|,
  // (a, b) / r, and of atan2(a, b), (b, -a) / r^2, through a and b's
  // covariance.
  const double r2 = c.a * c.a + c.b * c.b;
  if (r2 > 0) {
    const double len = std::sqrt(r2);
    const double var_len = (c.a * c.a * cov_ab(0, 0) + 2 * c.a * c.b * cov_ab(0, 1) + c.b * c.b * cov_ab(1, 1)) / r2;
    const double var_beta =
        (c.b * c.b * cov_ab(0, 0) - 2 * c.a * c.b * cov_ab(0, 1) + c.a * c.a * cov_ab(1, 1)) / (r2 * r2);
    c.lockin_beat_se_rad_per_s = c.lockin_beat_rad_per_s * std::sqrt(var_len > 0 ? var_len : 0.0) / len;
    c.offset_angle_se_deg = std::sqrt(var_beta > 0 ? var_beta : 0.0) * 180.0 / kPi;
  }
  if (opt.arcsec_per_count) {
    // One count = arcsec_per_count of rotation, 1/4 fringe: K = 1 / (4 * count in rad) fringes per rad.
    const double count_rad = *opt.arcsec_per_count * kPi / (180.0 * 3600.0);
    const double K = 1.0 / (4.0 * count_rad);
    c.lockin_deg_per_h = c.lockin_beat_rad_per_s / (2 * kPi * K) * 180.0 / kPi * 3600.0;
    c.lockin_se_deg_per_h = c.lockin_beat_se_rad_per_s / (2 * kPi * K) * 180.0 / kPi * 3600.0;
  }
  return c;
}

namespace {

/// Field errors as "<file>: <field>: <reason>".
struct CalibrationFail {
  std::string file;
  [[noreturn]] void operator()(const std::string& where, const std::string& what) const {
    throw CalibrationError(fmt::format("{}: {}: {}", file, where, what));
  }
};

constexpr double kTwo40 = 1099511627776.0;

/// A Q.40 coefficient: an integer within the firmware's limit, checked
/// before it becomes an int64 (an unsigned 2^64 - 95564146 is refused, not
/// wrapped to -95564146).
std::int64_t q40_field(json_fields::FieldReader<CalibrationFail>& r, const char* key) {
  const nlohmann::json* v = r.get(key);
  if (v == nullptr) r.fail_field(key, "missing (an integer, round(a x 2^40); write the file with rlg-calib)");
  if (!v->is_number_integer() && !v->is_number_unsigned()) {
    r.fail_field(key, fmt::format("expected an integer (round(coefficient x 2^40)), got {}{}", json_fields::type_name(*v),
                                  json_fields::shown_value(*v)));
  }
  const bool beyond = v->is_number_unsigned() ? v->get<std::uint64_t>() > static_cast<std::uint64_t>(kMaxCoefficientQ40)
                                              : (v->get<std::int64_t>() > kMaxCoefficientQ40 ||
                                                 v->get<std::int64_t>() < -kMaxCoefficientQ40);
  if (beyond) {
    r.fail_field(key, fmt::format("{} is beyond +-{} (+-{:g} counts per sample unit, the firmware's limit): not this "
                                  "gyro's calibration?", v->dump(), kMaxCoefficientQ40, kMaxCoefficient));
  }
  return v->get<std::int64_t>();
}

}  // namespace

std::int64_t coefficient_q40(double v, const char* what) {
  if (!std::isfinite(v)) throw CalibrationError(fmt::format("{} = {} is not a finite number", what, v));
  if (std::fabs(v) > kMaxCoefficient) {
    throw CalibrationError(fmt::format("{} = {:.6e} counts per sample unit is beyond the firmware's +-{:g}: these records "
                                       "are not of a gyro the firmware can compensate", what, v, kMaxCoefficient));
  }
  const auto q = static_cast<std::int64_t>(std::llround(v * kTwo40));  // |v| <= 2e-3: well within int64
  if (q > kMaxCoefficientQ40 || q < -kMaxCoefficientQ40) {
    throw CalibrationError(fmt::format("{} = {:.6e} counts per sample unit rounds to {} x 2^-40, beyond the firmware's "
                                       "+-{}", what, v, q, kMaxCoefficientQ40));
  }
  return q;
}

CalibrationFileValues parse_calibration(const std::string& text, const std::string& path,
                                        std::optional<double> run_sample_rate_hz) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw CalibrationError(fmt::format("{}: not JSON ({})", path, json_fields::library_text(e)));
  }
  if (!j.is_object()) {
    throw CalibrationError(fmt::format("{}: expected a JSON object (rlg-calib's calibration file), got {}", path,
                                       json_fields::type_name(j)));
  }
  json_fields::FieldReader<CalibrationFail> r(j, "", CalibrationFail{path}, "calibration file");
  CalibrationFileValues v;
  v.a_q40 = q40_field(r, "a_q40");
  v.b_q40 = q40_field(r, "b_q40");
  v.a = static_cast<double>(v.a_q40) / kTwo40;
  v.b = static_cast<double>(v.b_q40) / kTwo40;
  for (auto [key, q, out] : {std::tuple{"a", v.a_q40, &v.a}, std::tuple{"b", v.b_q40, &v.b}}) {
    std::optional<double> d;
    r.optional_number(key, d, -kMaxCoefficient, kMaxCoefficient, "counts per sample unit");
    if (!d) continue;
    const double want = std::round(*d * kTwo40);
    if (std::fabs(want - static_cast<double>(q)) > 1.0) {
      r.fail_field(fmt::format("{}_q40", key),
                   fmt::format("{} disagrees with {} = {:.17g}: round({} x 2^40) = {:.0f} (both must say the same "
                               "coefficient; was one of them edited?)", q, key, *d, key, want));
    }
    *out = *d;
  }
  r.optional_number("sample_rate_hz", v.sample_rate_hz, 1e3, 1e8, "Hz");
  if (run_sample_rate_hz) {
    if (!v.sample_rate_hz) {
      v.warning = fmt::format("{}: no sample_rate_hz: cannot check that it was made at this run's {} Hz (a and b are per "
                              "sample; rlg-calib writes the rate)", path, *run_sample_rate_hz);
    } else if (std::fabs(*v.sample_rate_hz - *run_sample_rate_hz) > 1e-9 * *run_sample_rate_hz) {
      throw CalibrationError(fmt::format("{}: sample_rate_hz: made at {} Hz, this run samples at {} Hz (a and b are per "
                                         "sample: calibrate on records of this rate)", path, *v.sample_rate_hz,
                                         *run_sample_rate_hz));
    }
  }
  return v;
}

CalibrationFileValues read_calibration_file(const std::string& path, std::optional<double> run_sample_rate_hz) {
  std::string text, why;
  if (!json_fields::read_text_file(path, text, why)) {
    throw CalibrationError(fmt::format("{}: {}", path, why == "is a folder, not a file" ? "is a folder, not a calibration file"
                                                                                       : "cannot open the calibration file: " + why));
  }
  return parse_calibration(text, path, run_sample_rate_hz);
}

}  // namespace rlg::host
