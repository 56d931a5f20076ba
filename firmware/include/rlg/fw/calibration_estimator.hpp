// On-device estimation of a and b (paper eqs. 7-8, beyond the paper): the
// firmware keeps the covariance sums of X, Y and Z exactly in 64-bit
// integers over a sliding window of records, solves the 2x2 system when the
// window is full, and switches compensation on; as the window slides the
// estimate follows a slowly drifting lock-in.
//
// Window = sub_windows sub-windows of sub_records records each (for example
// 8 x 75 records = 10 min at 1 Hz); a solve follows every completed
// sub-window once the window is full. Inputs are quantised for the sums: X
// to Q.16 counts, Y and Z to Q.8 sample units, so a sum of products stays
// below 2^62 for 2^22 records of |X| < 2^8 counts and |Y|, |Z| < 2^15 units.
// The sums are exact; the solve (once per sub-window, not on the per-sample
// or per-crossing path) uses IEEE double arithmetic only, identically on
// host and target.
#pragma once

#include <cstdint>

#include "rlg/fw/compensation.hpp"
#include "rlg/fw/output_record.hpp"

namespace rlg::fw {

struct EstimatorConfig {
  bool enabled = false;
  std::uint32_t sub_records = 75;  ///< records per sub-window
  std::uint32_t sub_windows = 8;   ///< sub-windows per window, [1, 16]
};

struct CovSums {
  std::int64_t n = 0, x = 0, y = 0, z = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
};

/// One point (x, y, z) into the sums.
inline void cov_add(CovSums& c, std::int64_t x, std::int64_t y, std::int64_t z) {
  ++c.n;
  c.x += x;
  c.y += y;
  c.z += z;
  c.xy += x * y;
  c.xz += x * z;
  c.yy += y * y;
  c.yz += y * z;
  c.zz += z * z;
}

struct CalibrationEstimatorState {
  static constexpr std::uint32_t kMaxSub = 16;
  EstimatorConfig cfg;
  CovSums sub[kMaxSub];          ///< ring of completed sub-windows
  CovSums current;               ///< the sub-window being filled
  std::uint32_t head = 0, filled = 0;
  std::uint32_t solves = 0;
  double a = 0, b = 0;           ///< latest estimate, counts per sample unit
  bool valid = false;
};

void estimator_init(CalibrationEstimatorState& st, const EstimatorConfig& cfg);

/// Add one record (flagged records must not be passed). Returns true when a
/// solve produced an estimate; `comp` then holds it, enabled.
bool estimator_add(CalibrationEstimatorState& st, std::int64_t x_q24, std::int64_t y_q16, std::int64_t z_q16,
                   CompensationConfig& comp);

/// The output stage's hand-over: a record enters the estimator only when no
/// status bit is set; a solve puts its a, b in `comp` (as estimator_add()).
/// Returns true when it did.
bool estimator_take_record(CalibrationEstimatorState& st, const OutputRecord& r, CompensationConfig& comp);

/// status_bits::kEstimating while estimation is on and its first window is
/// not yet full, else 0.
std::uint32_t estimator_status_bits(const CalibrationEstimatorState& st);

/// Solve eqs. 7-8 from covariance sums; false if singular.
/// The regression of eqs. 7-8 on the sums, in the sums' own units (X
/// against Y and Z): the covariances it needs, det and the scale cyy + czz,
/// and a, b. False when there are fewer than 3 points or Y and Z are
/// (nearly) collinear. estimator_solve() and the orientation check use it.
struct CovRegression {
  double mx = 0, cxy = 0, cxz = 0, det = 0, scale = 0, a = 0, b = 0;
};
bool cov_regress(const CovSums& s, CovRegression& r);

bool estimator_solve(const CovSums& s, double& a, double& b);

}  // namespace rlg::fw
