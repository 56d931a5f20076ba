#include "rlg/fw/frontend_filter.hpp"

#include <cmath>

namespace rlg::fw {

void frontend_init(FrontEndState& st, int adc_bits) {
  st = FrontEndState{};
  for (auto& v : st.m) v = 0;
  for (auto& v : st.acc) v = 0;
  st.shift = adc_bits > 14 ? adc_bits - 14 : 0;
  // 5 % of full scale (full scale = 2^(bits-1) codes).
  st.loss_threshold_codes = (1 << (adc_bits - 1)) / 20;
  st.corr = FrontEndCorrection{};
}

namespace {

/// Solve the 5x5 system N a = r by Gaussian elimination with partial
/// pivoting; false if singular.
bool solve5(double N[5][5], double r[5], double a[5]) {
  for (int col = 0; col < 5; ++col) {
    int piv = col;
    for (int i = col + 1; i < 5; ++i) {
      if (std::fabs(N[i][col]) > std::fabs(N[piv][col])) piv = i;
    }
    if (!(std::fabs(N[piv][col]) > 1e-300)) return false;
    if (piv != col) {
      for (int k = 0; k < 5; ++k) {
        const double t = N[col][k];
        N[col][k] = N[piv][k];
        N[piv][k] = t;
      }
      const double t = r[col];
      r[col] = r[piv];
      r[piv] = t;
    }
    for (int i = col + 1; i < 5; ++i) {
      const double f = N[i][col] / N[col][col];
      for (int k = col; k < 5; ++k) N[i][k] -= f * N[col][k];
      r[i] -= f * r[col];
    }
  }
  for (int i = 4; i >= 0; --i) {
    double s = r[i];
    for (int k = i + 1; k < 5; ++k) s -= N[i][k] * a[k];
    a[i] = s / N[i][i];
  }
  return true;
}

std::int32_t clamp32(double v) {
  if (!(v == v)) return 0;
  if (v > 2147483647.0) return INT32_MAX;
  if (v < -2147483648.0) return INT32_MIN;
  return static_cast<std::int32_t>(v);
}

/// Round half away from zero without libm (deterministic everywhere).
double round_away(double v) {
  const auto t = static_cast<double>(static_cast<std::int64_t>(v));
  const double f = v - t;
  if (f >= 0.5) return t + 1.0;
  if (f <= -0.5) return t - 1.0;
  return t;
}

}  // namespace

void frontend_accumulate_window(FrontEndState& fe, const RingEntry* ring, std::uint64_t first, std::uint64_t last,
                                std::uint64_t step) {
  const std::int32_t cx = fe.cx, cy = fe.cy;
  const int sh = fe.shift;
  const auto in_range = [](std::int32_t v) { return static_cast<std::uint32_t>(v + 16384) <= 32768U; };
  std::uint64_t q0 = 0, q1 = 0, q2 = 0, q3 = 0, q4 = 0;  // wrapping sums (frontend_moment_add)
  std::uint32_t points = 0;
  for (std::uint64_t j = first; j <= last; j += step) {
    const RingEntry& e = ring[j & kRingMask];
    const std::int32_t X = (static_cast<std::int32_t>(e.ch1) - cx) >> sh;
    const std::int32_t Y = (static_cast<std::int32_t>(e.ch2) - cy) >> sh;
    if (!in_range(X) || !in_range(Y)) continue;
    const std::int32_t X2 = X * X, Y2 = Y * Y, XY = X * Y;
    q0 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X2) * X2);
    q1 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X2) * XY);
    q2 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X2) * Y2);
    q3 += static_cast<std::uint64_t>(static_cast<std::int64_t>(XY) * Y2);
    q4 += static_cast<std::uint64_t>(static_cast<std::int64_t>(Y2) * Y2);
    ++points;
  }
  std::uint64_t c0 = 0, c1 = 0, c2 = 0, c3 = 0, s0 = 0, s1 = 0, s2 = 0, l0 = 0, l1 = 0;
  for (std::uint64_t j = first; j <= last; j += step) {
    const RingEntry& e = ring[j & kRingMask];
    const std::int32_t X = (static_cast<std::int32_t>(e.ch1) - cx) >> sh;
    const std::int32_t Y = (static_cast<std::int32_t>(e.ch2) - cy) >> sh;
    if (!in_range(X) || !in_range(Y)) {
      frontend_accumulate(fe, e.ch1, e.ch2);
      continue;
    }
    const std::int32_t X2 = X * X, Y2 = Y * Y, XY = X * Y;
    c0 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X2) * X);
    c1 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X2) * Y);
    c2 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X) * Y2);
    c3 += static_cast<std::uint64_t>(static_cast<std::int64_t>(Y2) * Y);
    s0 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X2));
    s1 += static_cast<std::uint64_t>(static_cast<std::int64_t>(XY));
    s2 += static_cast<std::uint64_t>(static_cast<std::int64_t>(Y2));
    l0 += static_cast<std::uint64_t>(static_cast<std::int64_t>(X));
    l1 += static_cast<std::uint64_t>(static_cast<std::int64_t>(Y));
  }
  const std::uint64_t sums[FrontEndState::kMoments] = {q0, q1, q2, q3, q4, c0, c1, c2, c3, s0, s1, s2, l0, l1};
  for (int k = 0; k < FrontEndState::kMoments; ++k) frontend_moment_add(fe.m[k], sums[k]);
  fe.n_sub += points;
}

void frontend_accumulate_window_ref(FrontEndState& fe, const RingEntry* ring, std::uint64_t first, std::uint64_t last,
                                    std::uint64_t step) {
  for (std::uint64_t j = first; j <= last; j += step) {
    const RingEntry& e = ring[j & kRingMask];
    frontend_accumulate(fe, e.ch1, e.ch2);
  }
}

bool frontend_fold(FrontEndState& st) {
  if (st.n_sub >= FrontEndState::kSubBlock) {
    for (int k = 0; k < FrontEndState::kMoments; ++k) {
      st.acc[k] += static_cast<double>(st.m[k]);
      st.m[k] = 0;
    }
    st.n_acc += st.n_sub;
    st.n_sub = 0;
  }
  return st.n_acc >= FrontEndState::kSolveEvery;
}

bool frontend_take_window(FrontEndState& st, const RingEntry* ring, std::uint64_t first, std::uint64_t last,
                          std::uint64_t step) {
  if (frontend_full(st)) return true;
  if (st.n_acc + st.n_sub == 0) st.points_from = first;
  frontend_accumulate_window(st, ring, first, last, step);
  st.points_until = last + 1;
  return frontend_fold(st);
}

bool frontend_step(FrontEndState& st) {
  if (st.n_sub < FrontEndState::kSubBlock) return false;
  frontend_fold(st);
  return frontend_solve(st);
}

bool frontend_solve(FrontEndState& st) {
  if (st.n_acc < FrontEndState::kSolveEvery) return false;
  ++st.attempts;
  // Points near a disturbance give verdicts, but no new correction while
  // one fitted on clean points is in force.
  const bool keep = st.points_disturbed && st.corr.valid && st.corr_clean &&
                    st.discards_in_row < FrontEndState::kMaxDiscards;

  const double n = static_cast<double>(st.n_acc);
  const double* M = st.acc;
  const double scale = static_cast<double>(1 << st.shift);
  // Channel spread first: a channel whose rms is tiny has lost its signal.
  const double var_x = M[9] / n - (M[12] / n) * (M[12] / n);
  const double var_y = M[11] / n - (M[13] / n) * (M[13] / n);
  const double amp_x = std::sqrt(var_x > 0 ? 2.0 * var_x : 0.0) * scale;
  const double amp_y = std::sqrt(var_y > 0 ? 2.0 * var_y : 0.0) * scale;
  st.loss1 = amp_x < st.loss_threshold_codes;
  st.loss2 = amp_y < st.loss_threshold_codes;

  // The ellipse is fitted whatever the amplitudes say: points that come
  // from turnaround windows (the counter moved) but lie on no ellipse are
  // noise, however small. A correction is only made from a fit with both
  // channels above the loss threshold.
  bool ok = true;
  double p = 0, q = 0, A1 = 0, A2 = 0, sin_e = 0;
  st.fit_residual = -1;
  {
    // Rows [X^2, XY, Y^2, X, Y] . [A B C D E] = 1
    // Moments index: X^4 0, X^3Y 1, X^2Y^2 2, XY^3 3, Y^4 4, X^3 5, X^2Y 6, XY^2 7, Y^3 8, X^2 9, XY 10, Y^2 11, X 12, Y 13
    double N[5][5] = {{M[0], M[1], M[2], M[5], M[6]},
                      {M[1], M[2], M[3], M[6], M[7]},
                      {M[2], M[3], M[4], M[7], M[8]},
                      {M[5], M[6], M[7], M[9], M[10]},
                      {M[6], M[7], M[8], M[10], M[11]}};
    double r[5] = {M[9], M[10], M[11], M[12], M[13]};
    double c[5] = {0, 0, 0, 0, 0};
    double N0[5][5];  // solve5() eliminates in place
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) N0[i][j] = N[i][j];
    ok = solve5(N, r, c);
    if (ok) {
      const double A = c[0], B = c[1], C = c[2], D = c[3], E = c[4];
      const double det = 4.0 * A * C - B * B;
      ok = det > 0 && A > 0 && C > 0;
      if (ok) {
        p = (B * E - 2.0 * C * D) / det;
        q = (B * D - 2.0 * A * E) / det;
        const double g0 = A * p * p + B * p * q + C * q * q + D * p + E * q;
        const double k = 1.0 - g0;
        ok = k > 0;
        if (ok) {
          // Residual sum of squares sum (c.phi - 1)^2 = c'N c - 2 c'r + n,
          // from the moments as accumulated (r = M[9..13]); the same as
          // n - c'r at the exact solution, and honest for a poor one.
          double cnc = 0, cr = 0;
          for (int i = 0; i < 5; ++i) {
            double row = 0;
            for (int j = 0; j < 5; ++j) row += N0[i][j] * c[j];
            cnc += c[i] * row;
            cr += c[i] * M[9 + i];
          }
          const double rss = cnc - 2.0 * cr + n;
          st.fit_residual = std::sqrt(rss > 0 ? rss / n : 0.0) / k;
          ok = st.fit_residual <= FrontEndState::kMaxFitResidual;
        }
        if (ok) {
          const double a = A / k, b = B / k, cc = C / k;
          sin_e = b / (2.0 * std::sqrt(a * cc));
          ok = sin_e > -0.5 && sin_e < 0.5;  // |eps| < 30 deg
          if (ok) {
            const double cos_e = std::sqrt(1.0 - sin_e * sin_e);
            A1 = 1.0 / (std::sqrt(a) * cos_e) * scale;
            A2 = 1.0 / (std::sqrt(cc) * cos_e) * scale;
          }
        }
      }
    }
  }
  st.not_ellipse = !ok;
  if (st.not_ellipse) st.corr.valid = false;
  st.verdict_bits = (st.loss1 ? status_bits::kSignalLossCh1 : 0U) | (st.loss2 ? status_bits::kSignalLossCh2 : 0U) |
                    (st.not_ellipse ? status_bits::kNoValidSignal : 0U);
  if (keep && !st.not_ellipse) {
    ++st.discards_in_row;
    ++st.discards;
  } else if (ok && !st.loss1 && !st.loss2) {
    const double o1 = st.cx + p * scale;
    const double o2 = st.cy + q * scale;
    const double cos_e = std::sqrt(1.0 - sin_e * sin_e);
    FrontEndCorrection& corr = st.corr;
    corr.off1_q8 = clamp32(round_away(o1 * 256.0));
    corr.off2_q8 = clamp32(round_away(o2 * 256.0));
    corr.gain1 = clamp32(round_away(274877906944.0 / A1));  // 2^38 / A1
    corr.gain2 = clamp32(round_away(274877906944.0 / A2));
    corr.sec_q30 = clamp32(round_away(1073741824.0 / cos_e));
    corr.tan_q30 = clamp32(round_away(1073741824.0 * sin_e / cos_e));
    corr.thr1 = static_cast<std::int16_t>(round_away(o1));
    corr.thr2 = static_cast<std::int16_t>(round_away(o2));
    corr.amp1_codes = A1;
    corr.amp2_codes = A2;
    corr.quad_error_rad = std::asin(sin_e);
    corr.valid = true;
    st.corr_clean = !st.points_disturbed;
    ++st.solves;
    // Next moments about the updated offsets (better conditioning).
    st.cx = corr.thr1;
    st.cy = corr.thr2;
  }
  if (!keep || st.not_ellipse) st.discards_in_row = 0;
  for (auto& v : st.acc) v = 0;
  st.n_acc = 0;
  st.points_disturbed = false;
  return true;
}

}  // namespace rlg::fw
