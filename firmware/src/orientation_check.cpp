#include "rlg/fw/orientation_check.hpp"

#include <cmath>

#include "rlg/fw/status.hpp"

namespace rlg::fw {

namespace {

void clear(OrientationPoints& p) { p = OrientationPoints{}; }

/// One point into a set (X less the set's first X). False when it is beyond
/// the sums' range (the input changed a lot: the set starts again).
bool add(OrientationPoints& p, std::int64_t x, std::int64_t y, std::int64_t z);

/// |v| < 2^26: up to kMaxPoints (2^6) products stay below 2^58.
bool small(std::int64_t v) { return v < (std::int64_t{1} << 26) && v > -(std::int64_t{1} << 26); }

/// The angle between e and h is at most the one whose cosine is `cos_tol`.
bool within(double ea, double eb, double ha, double hb, double cos_tol) {
  const double dot = ea * ha + eb * hb;
  return dot > 0 && dot * dot >= cos_tol * cos_tol * (ea * ea + eb * eb) * (ha * ha + hb * hb);
}

/// The regression of X on Y and Z over a point set: (a^, b^) in Q.16 counts
/// per Q.8 sample unit and the estimate's variance (of the vector: the sum
/// of a^'s and b^'s). False when it cannot be solved.
bool estimate(const OrientationPoints& p, double& a, double& b, double& var_ab) {
  CovRegression g;
  if (!cov_regress(p.sums, g)) return false;
  const double n = static_cast<double>(p.sums.n);
  const double cxx = static_cast<double>(p.xx) / n - g.mx * g.mx;
  a = g.a;
  b = g.b;
  // Residual variance per point (3 parameters) and the estimate's variance,
  // s^2 / n trace(C^-1) = s^2 / n (cyy + czz) / det.
  const double res = cxx - a * g.cxy - b * g.cxz;
  const double s2 = (res > 0 ? res : 0.0) * n / (n - 3.0);
  var_ab = s2 / n * g.scale / g.det;
  return true;
}

/// Calibration health on a full fit window (kFitPoints points, a fixed
/// number: judging at the first point set whose standard error happens to
/// look small would pick the sets that underestimate it).
void judge_fit(OrientationCheckState& st) {
  double a = 0, b = 0, var_ab = 0;
  if (!estimate(st.fit, a, b, var_ab)) return;
  const double fa = static_cast<double>(st.force_a_q40) / 4294967296.0;  // 2^40 / 2^8: the units of a, b here
  const double fb = static_cast<double>(st.force_b_q40) / 4294967296.0;
  const double d2 = (a - fa) * (a - fa) + (b - fb) * (b - fb);
  const double tol = OrientationCheckState::kMaxMismatch * OrientationCheckState::kMaxMismatch * (fa * fa + fb * fb);
  const double sigmas2 = OrientationCheckState::kMismatchSigmas * OrientationCheckState::kMismatchSigmas;
  st.mismatch = d2 > tol && d2 > sigmas2 * var_ab;
  ++st.fit_verdicts;
}

/// Solve the regression on the points so far; an orientation verdict when
/// it is sure enough. Returns true when it gave one.
bool judge(OrientationCheckState& st) {
  double a = 0, b = 0, var_ab = 0;  // Q.16 counts per Q.8 sample unit
  if (!estimate(st.points, a, b, var_ab)) return false;
  const double ra = static_cast<double>(st.a_q40) / 4294967296.0;  // 2^40 / 2^8: the same units as a, b here
  const double rb = static_cast<double>(st.b_q40) / 4294967296.0;
  const double r2 = ra * ra + rb * rb;
  st.a_est = a / 256.0;
  st.b_est = b / 256.0;
  st.rel_error = r2 > 0 ? std::sqrt(var_ab / r2) : 0;  // sqrt is IEEE exact
  const bool sure = var_ab <= OrientationCheckState::kMaxRelError * OrientationCheckState::kMaxRelError * r2;
  const double e2 = a * a + b * b;
  if (!sure || !(e2 >= 0.25 * r2 && e2 <= 4.0 * r2)) return false;
  // The images of (a, b): rotations by 0, 90, 180, 270 deg, then the mirror
  // images (ch2 inverted, swapped, ch1 inverted, swapped and both inverted).
  const double img[8][2] = {{ra, rb}, {rb, -ra}, {-ra, -rb}, {-rb, ra}, {rb, ra}, {-ra, rb}, {-rb, -ra}, {ra, -rb}};
  int best = 0;
  double best_dot = -1e300;
  for (int k = 0; k < 8; ++k) {
    const double d = a * img[k][0] + b * img[k][1];
    if (d > best_dot) {
      best_dot = d;
      best = k;
    }
  }
  if (best < 4) {  // (a, b) itself or a rotation of it: not mirrored
    st.reversed = false;
    ++st.verdicts;
    return true;
  }
  if (!within(a, b, img[best][0], img[best][1], OrientationCheckState::kCosMatch)) return false;
  for (int k = 0; k < 4; ++k) {
    if (within(img[best][0], img[best][1], img[k][0], img[k][1], OrientationCheckState::kCosApart)) return false;
  }
  st.reversed = true;
  ++st.verdicts;
  return true;
}

bool add(OrientationPoints& p, std::int64_t x, std::int64_t y, std::int64_t z) {
  if (p.sums.n == 0) p.x0 = x;
  const std::int64_t xc = x - p.x0;
  if (!small(xc) || !small(y) || !small(z)) {
    clear(p);
    return false;
  }
  cov_add(p.sums, xc, y, z);
  p.xx += xc * xc;
  return true;
}

/// A complete point (X Q.16 counts, Y, Z Q.8 sample units).
void add_point(OrientationCheckState& st, std::int64_t x, std::int64_t y, std::int64_t z) {
  if (st.force_on && add(st.fit, x, y, z) && st.fit.sums.n >= OrientationCheckState::kFitPoints) {
    judge_fit(st);
    clear(st.fit);
  }
  if (!add(st.points, x, y, z) || st.points.sums.n < OrientationCheckState::kMinPoints) return;
  if (judge(st) || st.points.sums.n >= OrientationCheckState::kMaxPoints) clear(st.points);
}

}  // namespace

void orientation_init(OrientationCheckState& st, const CompensationConfig& reference, std::uint32_t output_rate_millihz) {
  st = OrientationCheckState{};
  st.active = reference.enabled && (reference.a_q40 != 0 || reference.b_q40 != 0);
  st.a_q40 = reference.a_q40;
  st.b_q40 = reference.b_q40;
  st.group_records = output_rate_millihz >= 2000 ? output_rate_millihz / 1000 : 1;
}

void orientation_take_record(OrientationCheckState& st, const OutputRecord& r, const CompensationConfig& in_force) {
  if (!st.active) return;
  st.force_on = in_force.enabled;
  st.force_a_q40 = in_force.a_q40;
  st.force_b_q40 = in_force.b_q40;
  st.group_clean = st.group_clean && r.status == 0;
  st.gx += r.x_q24;
  st.gy += r.y_q16;
  st.gz += r.z_q16;
  if (++st.group_n < st.group_records) return;
  if (st.group_clean) add_point(st, st.gx >> 8, st.gy >> 8, st.gz >> 8);
  st.group_n = 0;
  st.group_clean = true;
  st.gx = st.gy = st.gz = 0;
}

}  // namespace rlg::fw
