#include "rlg/fw/orientation_check.hpp"

#include <cmath>

#include "rlg/fw/status.hpp"

namespace rlg::fw {

namespace {

void clear_points(OrientationCheckState& st) {
  st.points = CovSums{};
  st.x0 = st.xx = 0;
}

/// |v| < 2^26: up to kMaxPoints (2^6) products stay below 2^58.
bool small(std::int64_t v) { return v < (std::int64_t{1} << 26) && v > -(std::int64_t{1} << 26); }

/// The angle between e and h is at most the one whose cosine is `cos_tol`.
bool within(double ea, double eb, double ha, double hb, double cos_tol) {
  const double dot = ea * ha + eb * hb;
  return dot > 0 && dot * dot >= cos_tol * cos_tol * (ea * ea + eb * eb) * (ha * ha + hb * hb);
}

/// Solve the regression on the points so far; a verdict when it is sure
/// enough. Returns true when it gave one.
bool judge(OrientationCheckState& st) {
  CovRegression g;
  if (!cov_regress(st.points, g)) return false;
  const double n = static_cast<double>(st.points.n);
  const double cxx = static_cast<double>(st.xx) / n - g.mx * g.mx;
  const double cxy = g.cxy, cxz = g.cxz, det = g.det, scale = g.scale;
  const double a = g.a;  // Q.16 counts per Q.8 sample unit
  const double b = g.b;
  // Residual variance per point (3 parameters) and the estimate's variance,
  // s^2 / n trace(C^-1) = s^2 / n (cyy + czz) / det.
  const double res = cxx - a * cxy - b * cxz;
  const double s2 = (res > 0 ? res : 0.0) * n / (n - 3.0);
  const double var_ab = s2 / n * scale / det;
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

/// A complete point (X Q.16 counts, Y, Z Q.8 sample units).
void add_point(OrientationCheckState& st, std::int64_t x, std::int64_t y, std::int64_t z) {
  CovSums& p = st.points;
  if (p.n == 0) st.x0 = x;
  const std::int64_t xc = x - st.x0;
  if (!small(xc) || !small(y) || !small(z)) {  // beyond the sums' range (the input changed a lot): start again
    clear_points(st);
    return;
  }
  cov_add(p, xc, y, z);
  st.xx += xc * xc;
  if (p.n < OrientationCheckState::kMinPoints) return;
  if (judge(st) || p.n >= OrientationCheckState::kMaxPoints) clear_points(st);
}

}  // namespace

void orientation_init(OrientationCheckState& st, const CompensationConfig& reference, std::uint32_t output_rate_millihz) {
  st = OrientationCheckState{};
  st.active = reference.enabled && (reference.a_q40 != 0 || reference.b_q40 != 0);
  st.a_q40 = reference.a_q40;
  st.b_q40 = reference.b_q40;
  st.group_records = output_rate_millihz >= 2000 ? output_rate_millihz / 1000 : 1;
}

void orientation_take_record(OrientationCheckState& st, const OutputRecord& r) {
  if (!st.active) return;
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
