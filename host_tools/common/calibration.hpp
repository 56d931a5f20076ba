// Calibration of the lock-in compensation (paper eqs. 7-8): the covariance
// regression of X on Y and Z over a calibration span,
//   (a, b)^T = C(Y, Z)^-1 (cov(X, Y), cov(X, Z))^T,
// with the standard errors of a and b, and what they say about the gyro:
//   W_L = (2 pi / 4) fs sqrt(a^2 + b^2)   (rad/s of beat; a, b in counts per sample unit)
//   lock-in (deg/h) = W_L / (2 pi K) in deg/h, K the scale factor (fringes per rad)
//   offset angle beta = atan2(a, b) - pi/4
// (from a = W_L sin(beta + pi/4), b = W_L cos(beta + pi/4), the sign
// convention the firmware's tests prove).
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "records.hpp"

namespace rlg::host {

class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Calibration {
  double a = 0, b = 0;              ///< counts per sample unit (X = a Y + b Z + ...)
  double a_se = 0, b_se = 0;        ///< standard errors
  double explained_fraction = 0;    ///< of var(X), by a Y + b Z
  std::size_t records_used = 0;
  std::size_t records_excluded = 0; ///< flagged records left out
  double span_s = 0;                ///< calibration length
  double ab_cov = 0;                ///< the covariance of a and b (with a_se^2, b_se^2 the estimate's covariance)
  double lockin_beat_rad_per_s = 0; ///< W_L
  double lockin_beat_se_rad_per_s = 0;  ///< its standard error (from a, b's covariance, to first order)
  std::optional<double> lockin_deg_per_h;   ///< needs the scale factor
  std::optional<double> lockin_se_deg_per_h;
  double offset_angle_deg = 0;
  double offset_angle_se_deg = 0;   ///< its standard error (to first order)
};

struct CalibrationOptions {
  double sample_rate_hz = 0;                       ///< required
  std::optional<double> arcsec_per_count;          ///< for the lock-in in deg/h
  double min_span_s = 60;                          ///< refuse shorter calibrations
  bool exclude_flagged = true;                     ///< else refuse flagged records
};

/// Solve eqs. 7-8 on the records. Throws CalibrationError with the reason
/// (too short, flagged records when not excluding, singular covariance).
Calibration calibrate(const std::vector<Record>& records, const CalibrationOptions& opt);

/// The firmware's limit on |a| and |b| (fw::validate: CompensationOutOfRange),
/// in counts per sample unit and in Q.40.
inline constexpr double kMaxCoefficient = 2e-3;
inline constexpr std::int64_t kMaxCoefficientQ40 = 2'199'023'255LL;  // 2e-3 * 2^40

/// a and b of a calibration file written by rlg-calib, in the firmware's
/// fixed point (Q.40 counts per sample unit), with what the file says about
/// itself. read_calibration_file throws CalibrationError naming the file and
/// the field, and why: not JSON, a folder, a field of the wrong type (a
/// string "95564146", null), a_q40 or b_q40 beyond the firmware's +-2e-3
/// (an unsigned 2^64 - 95564146 included: never wrapped), a_q40 not
/// round(a x 2^40) (+-1) when the file has a, or a sample rate other than
/// the run's (a and b are per sample: a calibration made at 1 MHz is wrong
/// by 2x at 2 MHz). A file without sample_rate_hz (written by hand: rlg-calib
/// always writes it) is accepted with `warning` set, which the caller prints.
struct CalibrationFileValues {
  std::int64_t a_q40 = 0, b_q40 = 0;
  double a = 0, b = 0;                   ///< the file's a, b (or a_q40, b_q40 / 2^40 when it has none)
  std::optional<double> sample_rate_hz;  ///< the rate of the records it was made from
  std::string warning;                   ///< non-empty: the caller should print it
};
CalibrationFileValues read_calibration_file(const std::string& path, std::optional<double> run_sample_rate_hz = std::nullopt);
/// The same from the file's text (`path` only names it in messages).
CalibrationFileValues parse_calibration(const std::string& text, const std::string& path,
                                        std::optional<double> run_sample_rate_hz = std::nullopt);

/// round(v x 2^40) for |v| <= kMaxCoefficient; throws CalibrationError
/// naming `what` for a value that is not finite or beyond the limit (checked
/// before the narrowing: llround of 1e308 is undefined).
std::int64_t coefficient_q40(double v, const char* what);

}  // namespace rlg::host
