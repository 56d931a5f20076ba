#include "rlg/fw/calibration_estimator.hpp"

#include "rlg/fw/status.hpp"

namespace rlg::fw {

void estimator_init(CalibrationEstimatorState& st, const EstimatorConfig& cfg) {
  st = CalibrationEstimatorState{};
  st.cfg = cfg;
  if (st.cfg.sub_windows < 1) st.cfg.sub_windows = 1;
  if (st.cfg.sub_windows > CalibrationEstimatorState::kMaxSub) st.cfg.sub_windows = CalibrationEstimatorState::kMaxSub;
  if (st.cfg.sub_records < 2) st.cfg.sub_records = 2;
}

bool cov_regress(const CovSums& s, CovRegression& r) {
  if (s.n < 3) return false;
  const double n = static_cast<double>(s.n);
  // Sums are below 2^53, so these conversions are exact.
  const double mx = static_cast<double>(s.x) / n, my = static_cast<double>(s.y) / n, mz = static_cast<double>(s.z) / n;
  const double cyy = static_cast<double>(s.yy) / n - my * my;
  const double cyz = static_cast<double>(s.yz) / n - my * mz;
  const double czz = static_cast<double>(s.zz) / n - mz * mz;
  const double cxy = static_cast<double>(s.xy) / n - mx * my;
  const double cxz = static_cast<double>(s.xz) / n - mx * mz;
  const double det = cyy * czz - cyz * cyz;
  const double scale = cyy + czz;
  if (!(scale > 0) || !(det > 1e-12 * scale * scale)) return false;
  r.mx = mx;
  r.cxy = cxy;
  r.cxz = cxz;
  r.det = det;
  r.scale = scale;
  r.a = (czz * cxy - cyz * cxz) / det;
  r.b = (cyy * cxz - cyz * cxy) / det;
  return true;
}

bool estimator_solve(const CovSums& s, double& a, double& b) {
  CovRegression r;
  if (!cov_regress(s, r)) return false;
  a = r.a;
  b = r.b;
  // Back to the inputs' units: X in Q.16 counts, Y, Z in Q.8 sample units.
  a *= 1.0 / 256.0;
  b *= 1.0 / 256.0;
  return true;
}

bool estimator_add(CalibrationEstimatorState& st, std::int64_t x_q24, std::int64_t y_q16, std::int64_t z_q16,
                   CompensationConfig& comp) {
  if (!st.cfg.enabled) return false;
  const std::int64_t x = x_q24 >> 8;  // Q.16 counts
  const std::int64_t y = y_q16 >> 8;  // Q.8 sample units
  const std::int64_t z = z_q16 >> 8;
  CovSums& c = st.current;
  cov_add(c, x, y, z);
  if (static_cast<std::uint64_t>(c.n) < st.cfg.sub_records) return false;
  st.sub[st.head] = c;
  st.head = (st.head + 1) % st.cfg.sub_windows;
  if (st.filled < st.cfg.sub_windows) ++st.filled;
  st.current = CovSums{};
  if (st.filled < st.cfg.sub_windows) return false;
  CovSums w;
  for (std::uint32_t i = 0; i < st.cfg.sub_windows; ++i) {
    const CovSums& s = st.sub[i];
    w.n += s.n; w.x += s.x; w.y += s.y; w.z += s.z;
    w.xy += s.xy; w.xz += s.xz; w.yy += s.yy; w.yz += s.yz; w.zz += s.zz;
  }
  double a = 0, b = 0;
  if (!estimator_solve(w, a, b)) return false;
  st.a = a;
  st.b = b;
  st.valid = true;
  ++st.solves;
  const double qa = a * 1099511627776.0, qb = b * 1099511627776.0;
  comp.a_q40 = static_cast<std::int64_t>(qa < 0 ? qa - 0.5 : qa + 0.5);
  comp.b_q40 = static_cast<std::int64_t>(qb < 0 ? qb - 0.5 : qb + 0.5);
  comp.enabled = true;
  return true;
}

bool estimator_take_record(CalibrationEstimatorState& st, const OutputRecord& r, CompensationConfig& comp) {
  if (r.status != 0) return false;
  return estimator_add(st, r.x_q24, r.y_q16, r.z_q16, comp);
}

std::uint32_t estimator_status_bits(const CalibrationEstimatorState& st) {
  return st.cfg.enabled && !st.valid ? status_bits::kEstimating : 0U;
}

}  // namespace rlg::fw
