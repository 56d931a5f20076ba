// The Lissajous orientation check: are the photodiode channels wired the
// way the calibration in force was made (neither swapped nor inverted)?
//
// What can be observed. Swapping the channels or inverting one of them
// turns the readout phase round, psi' = c - psi (c = pi/2 swapped, pi ch2
// inverted, 0 ch1 inverted). The beat equation psi_t = W + W_L cos(psi +
// phi_L) keeps its form under that map (W' = -W, phi_L' = pi - c - phi_L), so
// every crossing is still a crossing of a genuine gyro: the counter and the
// fine phase turn round together, a phase maximum becomes a minimum with
// psi'' changing sign with it, the lock-in step keeps its sign convention
// (the error is W_L sqrt(2 pi/|psi''|) cos(psi_lock + direction pi/4) in
// either frame), and the records are exactly those of a gyro turning the
// other way: X' = -X, and (Y', Z') = (Y, -Z) swapped, (-Z, -Y) with ch2
// inverted (tests/firmware/test_plausibility.cpp shows it on the
// simulator). No test on the signals alone can tell; the orientation is only
// defined against a reference. The firmware has one: a calibration (a, b)
// of eq. 6, made in the right orientation. In the mirrored frame the errors
// follow (a', b') = (-a, b) swapped, (b, a) ch2 inverted, (-b, -a) ch1
// inverted, (a, -b) swapped and both inverted -- the offset angle beta goes
// to C - beta -- while a rotation of the channels (swapped and one inverted)
// turns (a, b) by a multiple of 90 degrees.
//
// The check: with a calibration configured, the regression of X on Y and Z
// (eqs. 7-8, with an intercept for the input rate) gives the lock-in vector
// (a^, b^) the signal carries. Its points are 1 s sums of the records (sums
// of X, Y and Z over whole seconds obey the same law, and X's turnaround
// noise, an angle difference, does not grow with the sum, so a 100 Hz or
// 1 kHz gyro is judged as surely as a 1 Hz one); a second holding a flagged
// record is left out. From 8 points on, each point solves the regression,
// and once the estimate's standard error is below 7 % of |(a, b)| (about
// 3 degrees: a gyro at rest, as a calibration needs -- a moving gyro's input
// swamps it and gives no verdict) and its length is within a factor 2 of
// the calibration's, it is compared with the eight images of (a, b):
// reversed when the nearest is a mirror image, within 10 degrees, and that
// image lies at least 20 degrees from every rotation of (a, b) (at beta =
// 30 deg all four do, by 30 deg; at offset angles near a multiple of 45 deg
// a mirror image coincides with a rotation and the check cannot see that
// wiring). Not reversed when the nearest is (a, b) itself or a rotation;
// otherwise the verdict stands. A verdict, or 64 points without one, starts
// the next estimate. Measured: 8 s to a verdict on the paper gyro, about
// 30 s with the paper-noisy intrinsic noise.
//
// The same regression also checks that the calibration in force fits the
// gyro at all (calibration health), over windows of a fixed 32 points (a
// window judged at the first point whose standard error looks small enough
// would pick those that underestimate it: on paper-noisy a right calibration
// then read 5 sigma off once in 15 min): an estimate further from the
// (a, b) in force than 10 % of its length and than 5 of its own standard
// errors raises calibration_mismatch, and one within them clears it. A calibration of the
// wrong size (scaled by 0.5 or 2: 100 % and 50 % off), turned (30 deg: 52 %
// off) or of a rotated wiring (90 deg) is flagged; on the paper, paper-noisy
// and 12-bit gyros the right one never is (tests/firmware/test_orientation_check.cpp).
// The compensation in force is the one judged: the configured (a, b), or the
// on-device estimator's once it solved.
//
// Per record (the output stage's hand-over, like the estimator): exact
// int64 sums (X centred on the estimate's first point, Q.16 counts; Y, Z
// Q.8 sample units); the solve once per point (second) in IEEE double only
// (and sqrt, exact in IEEE), identically on host and target.
#pragma once

#include <cstdint>

#include "rlg/fw/calibration_estimator.hpp"
#include "rlg/fw/compensation.hpp"
#include "rlg/fw/output_record.hpp"
#include "rlg/fw/status.hpp"

namespace rlg::fw {

/// A set of points for the regression: the exact sums (X less the set's
/// first X) and the sum of (X - x0)^2.
struct OrientationPoints {
  CovSums sums;
  std::int64_t x0 = 0, xx = 0;
};

struct OrientationCheckState {
  static constexpr std::uint32_t kMinPoints = 8;    ///< points before the first solve
  static constexpr std::uint32_t kMaxPoints = 64;   ///< points without a verdict before starting again
  static constexpr double kMaxRelError = 0.07;      ///< standard error of (a^, b^) over |(a, b)| for a verdict
  static constexpr double kCosMatch = 0.98480775301220806;  ///< cos 10 deg: the estimate matches an image
  static constexpr double kCosApart = 0.93969262078590838;  ///< cos 20 deg: a mirror image apart from the rotations
  bool active = false;             ///< a calibration is configured: the reference
  coef_q40 a_q40 = 0, b_q40 = 0;   ///< the reference (a, b)
  std::uint32_t group_records = 1; ///< records per point (1 s of them)
  std::uint32_t group_n = 0;       ///< records in the current point
  bool group_clean = true;         ///< no flagged record in it
  std::int64_t gx = 0, gy = 0, gz = 0;  ///< its sums (X Q.24, Y, Z Q.16)
  OrientationPoints points;        ///< the orientation's points since its last verdict
  bool reversed = false;           ///< the latest verdict
  std::uint32_t verdicts = 0;      ///< verdicts given
  double a_est = 0, b_est = 0;     ///< the latest solve's (a^, b^), counts per sample unit
  double rel_error = 0;            ///< and its standard error over |(a, b)|
  static constexpr std::uint32_t kFitPoints = 32;   ///< points per calibration-health verdict (a fixed window)
  static constexpr double kMaxMismatch = 0.10;      ///< the estimate this far from the (a, b) in force (of its length): a mismatch
  /// ...and this many of its standard errors (of the vector, from the
  /// window's own residual: 29 degrees of freedom): a right calibration's
  /// estimate passes it with a probability under 1e-6 per verdict.
  static constexpr double kMismatchSigmas = 5.0;
  OrientationPoints fit;           ///< the calibration-health window's points
  bool mismatch = false;           ///< the latest fit verdict: the calibration in force does not fit
  std::uint32_t fit_verdicts = 0;  ///< fit verdicts given
  coef_q40 force_a_q40 = 0, force_b_q40 = 0;  ///< the (a, b) in force at the last record
  bool force_on = false;           ///< a compensation is in force
};

/// `reference`: the calibration configured (inactive when not enabled);
/// `output_rate_millihz` sets the records per point (1 s of them, at least 1).
void orientation_init(OrientationCheckState& st, const CompensationConfig& reference, std::uint32_t output_rate_millihz);

/// One record (its status as the output stage made it, before the
/// estimator's and this check's own bits) and the compensation in force for
/// it: its X, Y, Z go into the current point; a complete point (a second
/// without a flagged record) enters the regression, which may give verdicts.
void orientation_take_record(OrientationCheckState& st, const OutputRecord& r, const CompensationConfig& in_force);

/// status_bits::kOrientationReversed and kCalibrationMismatch while the
/// latest verdicts say so.
inline std::uint32_t orientation_status_bits(const OrientationCheckState& st) {
  return (st.reversed ? status_bits::kOrientationReversed : 0U) | (st.mismatch ? status_bits::kCalibrationMismatch : 0U);
}

}  // namespace rlg::fw
