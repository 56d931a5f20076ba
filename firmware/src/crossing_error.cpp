#include "rlg/fw/crossing_error.hpp"

#include "rlg/fw/fixed.hpp"

namespace rlg::fw {

namespace {

constexpr double kQ24 = 16777216.0;
constexpr double kInvQ24 = 1.0 / kQ24;
constexpr double kQ40 = 1099511627776.0;

/// Round half away from zero without libm (start-up only).
std::int64_t round_to_int64(double v) { return static_cast<std::int64_t>(v < 0 ? v - 0.5 : v + 0.5); }

}  // namespace

bool crossing_error_init(CrossingTables& tb, std::uint32_t half_width, std::uint32_t stride, std::uint32_t margin,
                         int adc_bits) {
  if (stride == 0 || half_width % stride != 0 || half_width / stride == 0 ||
      half_width / stride > CrossingTables::kMaxJ || adc_bits < 8 || adc_bits > 16) {
    return false;
  }
  tb.half_width = half_width;
  tb.stride = stride;
  tb.J = half_width / stride;
  tb.margin = margin;
  tb.code_limit = std::int32_t{1} << (adc_bits - 1);
  // The window sizes: 16, 24, ... points per side below J, then J.
  std::uint32_t sizes[CrossingTables::kMaxLevels];
  std::uint32_t n_sizes = 0;
  for (std::uint32_t j = CrossingTables::kMinJ; j < tb.J; j += CrossingTables::kLevelStep) sizes[n_sizes++] = j;
  sizes[n_sizes++] = tb.J;
  tb.levels = n_sizes;
  // cos x - 1 = sum_k c_k x^(2k).
  constexpr double c[5] = {0, -1.0 / 2, 1.0 / 24, -1.0 / 720, 1.0 / 40320};
  // Prefix moments of the integer weights: m0[k] = sum_j U_k / 2^24, m[k][l] = sum_j U_k U_l / 2^48
  // (k, l = 1..4), and the odd Gram of {u, u^3} over both sides.
  double m0[5] = {};
  double m[5][5] = {};
  double g11 = 0, g13 = 0, g33 = 0;
  const double J = static_cast<double>(tb.J);
  std::uint32_t next = 0;
  for (std::uint32_t j = 1; j <= tb.J; ++j) {
    const double u = static_cast<double>(j) / J;
    const double u2 = u * u;
    const double pw[5] = {1, u2, u2 * u2, u2 * u2 * u2, u2 * u2 * u2 * u2};
    std::int32_t* w = tb.uv[j - 1];
    double p[5] = {1, 0, 0, 0, 0};
    for (int k = 1; k <= 4; ++k) {
      w[k - 1] = static_cast<std::int32_t>(round_to_int64(pw[k] * kQ24));
      p[k] = w[k - 1] * kInvQ24;  // the fit uses the weights as they are
    }
    w[4] = static_cast<std::int32_t>(round_to_int64(u * kQ24));
    w[5] = static_cast<std::int32_t>(round_to_int64(u * u2 * kQ24));
    for (int k = 1; k <= 4; ++k) {
      m0[k] += p[k];
      for (int l = 1; l <= 4; ++l) m[k][l] += p[k] * p[l];
    }
    const double v1 = w[4] * kInvQ24, v3 = w[5] * kInvQ24;
    g11 += 2 * v1 * v1;
    g13 += 2 * v1 * v3;
    g33 += 2 * v3 * v3;
    if (j == sizes[next]) {
      CrossingTables::Level& lv = tb.level[next++];
      lv.J = j;
      lv.n = 2 * j + 1;
      for (int k = 1; k <= 4; ++k) lv.sg[k - 1] = round_to_int64(2 * c[k] * m0[k] * kQ40);
      double sgg[7] = {};
      for (int k = 1; k <= 4; ++k)
        for (int l = 1; l <= 4; ++l) sgg[k + l - 2] += 2 * c[k] * c[l] * m[k][l];
      for (int i = 0; i < 7; ++i) lv.sgg[i] = round_to_int64(sgg[i] * kQ40);
      const double det = g11 * g33 - g13 * g13;
      const double oinv[3] = {g33 / det, -g13 / det, g11 / det};
      double big = 0;
      for (const double v : oinv) big = v > big ? v : (-v > big ? -v : big);
      int sh = 61;  // the largest entry in [2^60, 2^61): no libm
      double scale = 2305843009213693952.0;  // 2^61
      while (big * scale >= 2305843009213693952.0 && sh > 0) {
        scale *= 0.5;
        --sh;
      }
      while (big * scale < 1152921504606846976.0 && sh < 120) {
        scale *= 2;
        ++sh;
      }
      lv.oinv_shift = sh;
      for (int i = 0; i < 3; ++i) lv.oinv[i] = round_to_int64(oinv[i] * scale);
    }
  }
  return true;
}

std::int64_t anchored_phase_q32(std::int64_t count_x4, std::uint32_t bam) {
  // The count of the fine phase's own quadrant nearest the counted one (-1
  // to +2 from it). Threshold jitter puts them a quadrant apart near a
  // boundary, which the rounding below absorbs either way; but after a
  // two-quadrant jump (which the counter counts as nothing) or a restart the
  // count is two quadrants off its samples' phase, and anchoring on the
  // middle of the counted quadrant, half a fringe from the fine phase, would
  // leave the fringe to the noise. Anchored on +2, the phase keeps a fixed
  // offset from the count (flagged where it arose: counter_skip,
  // sample_gap), and the increments after it are right.
  const std::uint32_t d = ((bam >> 30) - static_cast<std::uint32_t>(count_x4)) & 3U;
  const std::int64_t count = count_x4 + (d == 3 ? -1 : static_cast<std::int64_t>(d));
  // Middle of that quadrant: (count + 1/2) / 4 fringes = (2 count + 1) 2^29 in Q.32.
  const std::int64_t target = (2 * count + 1) * (std::int64_t{1} << 29);
  const std::int64_t diff = target - static_cast<std::int64_t>(bam);
  const std::int64_t turns = (diff + (std::int64_t{1} << 31)) >> 32;
  return static_cast<std::int64_t>(bam) + turns * (std::int64_t{1} << 32);
}

counts_q24 sample_phase_q24(const RingEntry* ring, std::uint64_t n, std::int64_t count_now,
                            const FrontEndCorrection& corr, bool interpolation) {
  const RingEntry& e = ring[n & kRingMask];
  const std::int64_t count = ring_full_count(e.count_lo, count_now);
  if (!interpolation || !corr.valid) return count << 24;
  std::int32_t s = 0, c = 0;
  frontend_apply(corr, e.ch1, e.ch2, s, c);
  return anchored_phase_q32(count, atan2_bam(s, c)) >> 6;  // fringes Q.32 -> counts Q.24
}

void crossing_correct_q28(const FrontEndCorrection& c, std::int16_t ch1, std::int16_t ch2, std::int32_t& s_q28,
                          std::int32_t& c_q28) {
  const std::int64_t s = ((static_cast<std::int64_t>(ch1) * 256 - c.off1_q8) * c.gain1) >> 18;
  const std::int64_t y = ((static_cast<std::int64_t>(ch2) * 256 - c.off2_q8) * c.gain2) >> 18;
  const std::int32_t s32 = sat32(s), y32 = sat32(y);
  // |y32 sec| + |s32 tan| < 2^63: both factors are int32.
  s_q28 = s32;
  c_q28 = sat32((static_cast<std::int64_t>(y32) * c.sec_q30 + static_cast<std::int64_t>(s32) * c.tan_q30) >> 30);
}

std::uint64_t crossing_refine_centre(const RingEntry* ring, std::uint32_t mask, const CrossingWindow& w,
                                     std::uint32_t half_width) {
  if (w.direction == 0) return w.centre;
  // The extreme count's run is at most +-sqrt(pi / |psi''|) long (the phase
  // within a quarter fringe of its vertex); twice that and 8 samples.
  std::uint32_t reach = half_width;
  if (w.dd_prev_q48 > 0) {
    // run^2 = pi / |psi''| = 1 / (2 |phi''|) samples^2.
    const std::uint32_t run = isqrt64(static_cast<std::uint64_t>((std::int64_t{1} << 47) / w.dd_prev_q48));
    if (run < half_width / 2) reach = 2 * run + 8U;
    if (reach > half_width) reach = half_width;
  }
  if (w.centre < reach) return w.centre;
  // A phase maximum (direction -1) is a maximum of the count.
  const std::int32_t sign = w.direction < 0 ? 1 : -1;
  const auto ref = static_cast<std::uint32_t>(ring[w.centre & mask].count_lo);
  std::int32_t best = INT32_MIN;
  std::uint64_t first = w.centre, last = w.centre;
  for (std::uint64_t n = w.centre - reach; n <= w.centre + reach; ++n) {
    const std::int32_t v = sign * static_cast<std::int32_t>(static_cast<std::uint32_t>(ring[n & mask].count_lo) - ref);
    if (v > best) {
      best = v;
      first = last = n;
    } else if (v == best) {
      last = n;
    }
  }
  std::uint64_t c = first + (last - first) / 2;
  constexpr std::uint64_t kClamp = 8;
  if (c > w.centre + kClamp) c = w.centre + kClamp;
  if (c + kClamp < w.centre) c = w.centre - kClamp;
  return c;
}

namespace {

/// |v| < 2^30 (v >= -2^30 for negative v): the fold's range.
inline bool in_fold_range(std::int32_t v) { return static_cast<std::uint32_t>(v ^ (v >> 31)) < (1U << 30); }

/// Phases of `points` ring samples from `first` in steps of `s`, unwrapped
/// from the first one: int32 Q.24 fringes (Q.32 sums) in `ph`; returns the
/// centre point's binary angle. `Fast`: the correction in 32-bit products
/// (the caller has checked that nothing saturates); else the saturating
/// crossing_correct_q28(). The unwrap takes each step against the step a
/// turnaround of curvature `dd_bam` (binary angle per sample^2) predicts
/// between points p-1 and p, dd s (n_p - s/2) with n_p = (p - J) s: with
/// stride 4 at 1 MHz the phase moves 2.9 rad between the points at the
/// window's ends, too close to pi for a plain unwrap.
template <bool Fast>
std::uint32_t window_phases(const FrontEndCorrection& corr, const RingEntry* ring, std::uint32_t mask,
                            std::uint32_t first, int s, int J, std::int32_t dd_bam, std::int32_t* ph) {
  const FrontEndCorrection cr = corr;  // a copy: the stores to `ph` cannot alias it
  const std::int32_t off1 = cr.off1_q8, off2 = cr.off2_q8, g1 = cr.gain1, g2 = cr.gain2;
  const std::int32_t sec = cr.sec_q30, tan = cr.tan_q30;
  const int points = 2 * J + 1;
  const std::int64_t inc = static_cast<std::int64_t>(dd_bam) * s * s;
  std::int64_t pred = inc * (1 - 2 * J) / 2;
  std::uint32_t idx = first;
  std::uint32_t prev = 0, centre_bam = 0;
  std::int64_t acc = 0;
  for (int p = 0; p < points; ++p, idx += static_cast<std::uint32_t>(s)) {
    const RingEntry& e = ring[idx & mask];
    std::int32_t x = 0, c = 0;
    if (Fast) {
      x = static_cast<std::int32_t>((static_cast<std::int64_t>(e.ch1 * 256 - off1) * g1) >> 18);
      const auto y = static_cast<std::int32_t>((static_cast<std::int64_t>(e.ch2 * 256 - off2) * g2) >> 18);
      c = static_cast<std::int32_t>((static_cast<std::int64_t>(y) * sec + static_cast<std::int64_t>(x) * tan) >> 30);
    } else {
      crossing_correct_q28(cr, e.ch1, e.ch2, x, c);
    }
    const std::uint32_t b = atan2_bam(x, c);
    if (p > 0) {
      acc += static_cast<std::int32_t>(b - prev - static_cast<std::uint32_t>(pred)) + pred;
      pred += inc;
    }
    if (p == J) centre_bam = b;
    prev = b;
    ph[p] = static_cast<std::int32_t>(acc >> 8);
  }
  return centre_bam;
}

struct Sums {
  std::int64_t p[5];  ///< sum_j e_j u_j^(2k), k = 0..4 (Q.24 fringes; k >= 1 times Q.24 weights)
  std::int64_t o1, o3;
};

/// The kernel: fold about the centre point J in place (e_j to the upper
/// half, d_j to the lower), then the projections in three passes so the sums
/// stay in registers. False when a phase is beyond the fold's range.
bool fold_project(std::int32_t* ph, const std::int32_t (*uv)[6], int J, Sums& out) {
  std::int32_t* plus = ph + J + 1;
  std::int32_t* minus = ph + J - 1;
  const std::int32_t ref = ph[J];
  std::int64_t p0 = 0, p1 = 0, p2 = 0;
  for (int j = 0; j < J; ++j) {
    const auto a = static_cast<std::int32_t>(static_cast<std::uint32_t>(plus[j]) - static_cast<std::uint32_t>(ref));
    const auto b = static_cast<std::int32_t>(static_cast<std::uint32_t>(minus[-j]) - static_cast<std::uint32_t>(ref));
    if ((static_cast<std::uint32_t>(a ^ (a >> 31)) | static_cast<std::uint32_t>(b ^ (b >> 31))) >= (1U << 30)) return false;
    const std::int32_t e = a + b;
    plus[j] = e;
    minus[-j] = a - b;
    const std::int32_t* w = uv[j];
    p0 += e;
    p1 += static_cast<std::int64_t>(e) * w[0];
    p2 += static_cast<std::int64_t>(e) * w[1];
  }
  std::int64_t p3 = 0, p4 = 0;
  for (int j = 0; j < J; ++j) {
    const std::int32_t e = plus[j];
    const std::int32_t* w = uv[j];
    p3 += static_cast<std::int64_t>(e) * w[2];
    p4 += static_cast<std::int64_t>(e) * w[3];
  }
  std::int64_t o1 = 0, o3 = 0;
  for (int j = 0; j < J; ++j) {
    const std::int32_t d = minus[-j];
    const std::int32_t* w = uv[j];
    o1 += static_cast<std::int64_t>(d) * w[4];
    o3 += static_cast<std::int64_t>(d) * w[5];
  }
  out = Sums{{p0, p1, p2, p3, p4}, o1, o3};
  return true;
}

/// The plain form: every point of the window against the centre, the even
/// weights at |n| and the odd ones with the sign of n.
bool sums_ref(const std::int32_t* ph, const std::int32_t (*uv)[6], int J, Sums& out) {
  Sums s{{0, 0, 0, 0, 0}, 0, 0};
  bool ok = true;
  const std::int32_t ref = ph[J];
  for (int n = -J; n <= J; ++n) {
    const auto v = static_cast<std::int32_t>(static_cast<std::uint32_t>(ph[J + n]) - static_cast<std::uint32_t>(ref));
    ok = ok && in_fold_range(v);
    if (n == 0) continue;
    const std::int32_t* w = uv[(n < 0 ? -n : n) - 1];
    s.p[0] += v;
    for (int k = 1; k <= 4; ++k) s.p[k] += static_cast<std::int64_t>(v) * w[k - 1];
    const std::int64_t sv = n < 0 ? -static_cast<std::int64_t>(v) : v;
    s.o1 += sv * w[4];
    s.o3 += sv * w[5];
  }
  out = s;
  return ok;
}

/// The window size for this turnaround: the widest level within the +-45 deg
/// of dither phase the turnaround's offset leaves (an offset under half the
/// margin keeps the full window); at most half the widest before the first
/// analysis (no unwrap prediction yet). Null when no level fits.
const CrossingTables::Level* choose_level(const CrossingTables& tb, const CrossingWindow& w) {
  std::uint32_t j_allowed = tb.J;
  const std::int64_t off = w.turn_offset_q16 > (static_cast<std::int64_t>(tb.margin) << 15) ? w.turn_offset_q16 : 0;
  if (off > 0) {
    const std::int64_t allowed_q16 = w.half_period_q16 / 4 - (static_cast<std::int64_t>(tb.margin) << 16) - off;
    const std::int64_t j = allowed_q16 <= 0 ? 0 : (allowed_q16 >> 16) / tb.stride;
    j_allowed = j < tb.J ? static_cast<std::uint32_t>(j) : tb.J;
  }
  if (w.dd_prev_q48 <= 0 && j_allowed > tb.J / 2) j_allowed = tb.J / 2;
  for (std::uint32_t l = tb.levels; l-- > 0;) {
    if (tb.level[l].J <= j_allowed) return &tb.level[l];
  }
  return nullptr;
}

/// (a b) >> sh (0 < sh < 128), truncated toward zero, through the full
/// 128-bit product (four 32 x 32 -> 64 products: UMULL on the M4); the
/// shifted product must fit int64.
std::int64_t mul_shr(std::int64_t a, std::int64_t b, int sh) {
  const bool neg = (a < 0) != (b < 0);
  const std::uint64_t ua = a < 0 ? 0 - static_cast<std::uint64_t>(a) : static_cast<std::uint64_t>(a);
  const std::uint64_t ub = b < 0 ? 0 - static_cast<std::uint64_t>(b) : static_cast<std::uint64_t>(b);
  const std::uint64_t a0 = ua & 0xFFFFFFFFU, a1 = ua >> 32, b0 = ub & 0xFFFFFFFFU, b1 = ub >> 32;
  const std::uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
  const std::uint64_t mid = (p00 >> 32) + (p01 & 0xFFFFFFFFU) + (p10 & 0xFFFFFFFFU);
  const std::uint64_t lo = (p00 & 0xFFFFFFFFU) | (mid << 32);
  const std::uint64_t hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
  const std::uint64_t r = sh >= 64 ? hi >> (sh - 64) : (lo >> sh) | (hi << (64 - sh));
  return neg ? -static_cast<std::int64_t>(r) : static_cast<std::int64_t>(r);
}

/// num 2^sh / den, truncated toward zero (den != 0; the quotient must fit
/// int64): long division in chunks of as many bits as den leaves free.
std::int64_t div_shl(std::int64_t num, std::int64_t den, int sh) {
  const bool neg = (num < 0) != (den < 0);
  const std::uint64_t n = num < 0 ? 0 - static_cast<std::uint64_t>(num) : static_cast<std::uint64_t>(num);
  const std::uint64_t d = den < 0 ? 0 - static_cast<std::uint64_t>(den) : static_cast<std::uint64_t>(den);
  if (d == 0 || (d >> 63) != 0) return 0;
  const int room = __builtin_clzll(d);
  std::uint64_t q = n / d, rem = n % d;
  for (int left = sh; left > 0;) {
    const int step = left < room ? left : room;
    const std::uint64_t t = rem << step;
    q = (q << step) + t / d;
    rem = t % d;
    left -= step;
  }
  return neg ? -static_cast<std::int64_t>(q) : static_cast<std::int64_t>(q);
}

constexpr std::int64_t kPiQ48 = 884279719003555LL;  // round(pi 2^48)
constexpr std::int64_t kOneQ40 = std::int64_t{1} << 40;
// cos x - 1 = sum_k c_k x^(2k): c_1 .. c_4 in Q.62.
constexpr std::int64_t kC1Q62 = -(std::int64_t{1} << 61);
constexpr std::int64_t kC2Q62 = (std::int64_t{1} << 62) / 24;
constexpr std::int64_t kC3Q62 = -((std::int64_t{1} << 62) / 720);
constexpr std::int64_t kC4Q62 = (std::int64_t{1} << 62) / 40320;

/// The solve and the results from the window's sums (both forms). Integers
/// only: wT, k2 and the Gram sums Q.40; phases, B, alpha, g1, g3 in fringes
/// Q.32; the vertex u = n0 / T Q.32.
CrossingResult finish(const CrossingTables& tb, const CrossingTables::Level& lv, const Sums& sm, const CrossingWindow& w,
                      std::uint64_t centre, std::uint32_t centre_bam, const RingEntry* ring, std::uint32_t mask,
                      std::int64_t count_now, bool interpolation) {
  CrossingResult r{};
  r.valid = false;
  const auto T = static_cast<std::int64_t>(tb.half_width);
  // w T = pi T / H: (pi 2^48 T) / H_q16 is w T in Q.32, 8 more bits of the quotient make Q.40.
  const std::int64_t wt = div_shl(kPiQ48 * T, w.half_period_q16, 8);
  const std::int64_t k2 = mul_shr(wt, wt, 40);
  // Even part: the 2x2 normal equations of {1, g = cos(w n) - 1} on the
  // phases relative to the centre point (y = alpha + B g, c0 = alpha - B).
  std::int64_t acc = lv.sg[3];
  for (int k = 2; k >= 0; --k) acc = mul_shr(acc, k2, 40) + lv.sg[k];
  const std::int64_t sg = mul_shr(acc, k2, 40);
  acc = lv.sgg[6];
  for (int m = 5; m >= 0; --m) acc = mul_shr(acc, k2, 40) + lv.sgg[m];
  const std::int64_t sgg = mul_shr(mul_shr(acc, k2, 40), k2, 40);
  const auto N = static_cast<std::int64_t>(lv.n);
  const std::int64_t det = N * sgg - mul_shr(sg, sg, 40);  // Q.40
  if (det <= 0) return r;
  const std::int64_t R0 = sm.p[0] * 256;  // Q.24 -> Q.32 fringes
  // R1 = sum_k c_k k2^k P_k (P_k Q.48 -> Q.32 through the Q.62 coefficients).
  acc = mul_shr(sm.p[4], kC4Q62, 78);
  acc = mul_shr(acc, k2, 40) + mul_shr(sm.p[3], kC3Q62, 78);
  acc = mul_shr(acc, k2, 40) + mul_shr(sm.p[2], kC2Q62, 78);
  acc = mul_shr(acc, k2, 40) + mul_shr(sm.p[1], kC1Q62, 78);
  const std::int64_t R1 = mul_shr(acc, k2, 40);
  const std::int64_t B = div_shl(N * R1 - mul_shr(sg, R0, 40), det, 40);  // fringes Q.32
  const std::int64_t alpha = (R0 - mul_shr(sg, B, 40)) / N;
  // Odd part: (g1, g3) = Oinv (O1, O3), phi_odd = g1 u + g3 u^3 (Q.48 sums, Q.32 results).
  const int osh = lv.oinv_shift + 16;
  const std::int64_t g1 = mul_shr(sm.o1, lv.oinv[0], osh) + mul_shr(sm.o3, lv.oinv[1], osh);
  const std::int64_t g3 = mul_shr(sm.o1, lv.oinv[1], osh) + mul_shr(sm.o3, lv.oinv[2], osh);
  // The vertex: dphi/du = g1 + 3 g3 u^2 - B wT sin(wT u) = 0, Newton from u = g1 / (B k2).
  const std::int64_t bk2 = mul_shr(B, k2, 40);
  const std::int64_t bwt = mul_shr(B, wt, 40);
  if (bk2 == 0) return r;
  constexpr std::int64_t kHalfQ32 = std::int64_t{1} << 31;
  std::int64_t u = div_shl(g1, bk2, 32);
  std::int64_t x = 0, x2 = 0;
  for (int it = 0; it < 2; ++it) {
    if (u > kHalfQ32 || u < -kHalfQ32) return r;
    x = mul_shr(wt, u, 32);  // Q.40
    x2 = mul_shr(x, x, 40);
    const std::int64_t sinx = x - mul_shr(x, x2, 40) / 6;
    const std::int64_t f = g1 + 3 * mul_shr(g3, mul_shr(u, u, 32), 32) - mul_shr(bwt, sinx, 40);
    const std::int64_t fp = 6 * mul_shr(g3, u, 32) - mul_shr(bk2, kOneQ40 - x2 / 2, 40);
    if (fp == 0) return r;
    u -= div_shl(f, fp, 32);
  }
  if (u > kHalfQ32 || u < -kHalfQ32) return r;
  const std::int64_t n0_q16 = mul_shr(u, T, 16);
  const auto tl = static_cast<std::int64_t>(lv.J * tb.stride);  // this window's half width
  const std::int64_t lim_q16 = tl << 14;                        // a quarter of it
  if (n0_q16 > lim_q16 || n0_q16 < -lim_q16) return r;
  x = mul_shr(wt, u, 32);
  x2 = mul_shr(x, x, 40);
  const std::int64_t cosm1 = -(x2 / 2) + mul_shr(x2, x2, 40) / 24;  // cos x - 1, Q.40
  const std::int64_t u2 = mul_shr(u, u, 32);
  const std::int64_t phi_uu = 6 * mul_shr(g3, u, 32) - mul_shr(bk2, kOneQ40 + cosm1, 40);  // d2phi/du2, Q.32
  const std::int64_t dd = div_shl(phi_uu, T * T, 16);  // fringes / sample^2, Q.48
  r.direction = dd > 0 ? +1 : -1;
  if (w.direction != 0 && r.direction != w.direction) return r;
  // Under 1/16 fringe of curvature over the window: no real turnaround.
  const std::int64_t abs_dd = dd < 0 ? -dd : dd;
  if (abs_dd < (std::int64_t{1} << 44) / (tl * tl) || abs_dd == 0) return r;
  r.dd_q48 = dd;
  r.centre = centre;
  r.half_width = static_cast<std::uint32_t>(tl);
  r.t0_q16 = static_cast<std::int64_t>(centre << 16) + n0_q16;
  // Absolute phases: the centre sample anchored on the counter.
  const std::int64_t count_c = ring_full_count(ring[centre & mask].count_lo, count_now);
  const std::int64_t centre_q32 = anchored_phase_q32(count_c, centre_bam);
  const std::int64_t ph_t0 =
      alpha + mul_shr(B, cosm1, 40) + mul_shr(g1, u, 32) + mul_shr(g3, mul_shr(u2, u, 32), 32);  // from the centre
  const std::int64_t c0 = alpha - B;
  if (interpolation) {
    r.phase_q32 = centre_q32 + ph_t0;
    r.dither_free_q32 = centre_q32 + c0;
  } else {
    // Counter only: the middle of the counted quadrant at the sample nearest t0.
    const std::int64_t nt = (r.t0_q16 + (1 << 15)) >> 16;
    const std::int64_t cnt = ring_full_count(ring[static_cast<std::uint64_t>(nt) & mask].count_lo, count_now);
    r.phase_q32 = (2 * cnt + 1) * (std::int64_t{1} << 29);
    r.dither_free_q32 = r.phase_q32 + (c0 - ph_t0);
  }
  // S in samples and the eq. 5 terms.
  // S^2 = 2 pi / |psi''| = 1 / |phi''| samples^2, Q.32: 2^80 / dd_q48.
  r.s_q16 = isqrt64(static_cast<std::uint64_t>(div_shl(std::int64_t{1} << 40, abs_dd, 40)));
  q30_t sn = 0, cs = 0;
  sincos_bam(static_cast<std::uint32_t>(static_cast<std::uint64_t>(r.phase_q32)), sn, cs);
  r.sin_h1_q30 = sn;
  r.sin_h2_q30 = cs;
  // Eq. 5: maximum (paper's +): P1 += S sin H1, P2 += S sin H2;
  //        minimum (paper's -): P1 += S sin H2, P2 -= S sin H1.
  const std::int64_t t1 = (r.s_q16 * sn) >> 30;
  const std::int64_t t2 = (r.s_q16 * cs) >> 30;
  if (r.direction < 0) {
    r.p1_q16 = t1;
    r.p2_q16 = t2;
  } else {
    r.p1_q16 = t2;
    r.p2_q16 = -t1;
  }
  r.valid = true;
  return r;
}

/// No code the ADC can give saturates the Q.28 correction: |code - offset|
/// below 4 amplitudes on both channels (the amplitude is 2^38 / gain codes:
/// span_q8 gain 2^-46 < 4) and sec + |tan| < 2, so |x|, |y| < 2^30 and
/// |y sec + x tan| >> 30 < 2^31.
bool correction_fits(const CrossingTables& tb, const FrontEndCorrection& c) {
  const auto fits = [&tb](std::int32_t gain, std::int32_t off_q8) {
    if (gain <= 0 || off_q8 >= (1 << 30) || off_q8 <= -(1 << 30)) return false;
    const std::int64_t span_q8 = (static_cast<std::int64_t>(tb.code_limit) << 8) + (off_q8 < 0 ? -off_q8 : off_q8);
    return span_q8 * gain < (std::int64_t{1} << 48);
  };
  const std::int64_t sec = c.sec_q30 < 0 ? -static_cast<std::int64_t>(c.sec_q30) : c.sec_q30;
  const std::int64_t tan = c.tan_q30 < 0 ? -static_cast<std::int64_t>(c.tan_q30) : c.tan_q30;
  return fits(c.gain1, c.off1_q8) && fits(c.gain2, c.off2_q8) && sec + tan < (std::int64_t{1} << 31);
}

template <bool Reference>
CrossingResult analyse(const CrossingTables& tb, const RingEntry* ring, std::uint32_t mask, const CrossingWindow& w,
                       std::int64_t count_now, const FrontEndCorrection& corr, bool interpolation, std::int32_t* scratch) {
  CrossingResult r{};
  r.valid = false;
  if (w.half_period_q16 <= 0) return r;
  const CrossingTables::Level* lv = choose_level(tb, w);
  if (lv == nullptr) return r;
  const int J = static_cast<int>(lv->J);
  const int s = static_cast<int>(tb.stride);
  const std::uint64_t centre = crossing_refine_centre(ring, mask, w, tb.half_width);
  const std::uint64_t reach = static_cast<std::uint64_t>(J) * tb.stride;
  if (centre < reach) return r;
  // The unwrap's prediction: the previous turnaround's |psi''| with this one's expected sign.
  const std::int64_t dd_abs_bam = w.dd_prev_q48 >> 16;  // binary angle per sample^2
  const auto dd_bam = static_cast<std::int32_t>(w.direction == 0 || dd_abs_bam >= (std::int64_t{1} << 30) ? 0
                                                : w.direction * dd_abs_bam);
  const auto first = static_cast<std::uint32_t>(centre - reach);
  const std::uint32_t centre_bam = !Reference && correction_fits(tb, corr)
                                       ? window_phases<true>(corr, ring, mask, first, s, J, dd_bam, scratch)
                                       : window_phases<false>(corr, ring, mask, first, s, J, dd_bam, scratch);
  Sums sm{};
  if (!(Reference ? sums_ref(scratch, tb.uv, J, sm) : fold_project(scratch, tb.uv, J, sm))) return r;
  return finish(tb, *lv, sm, w, centre, centre_bam, ring, mask, count_now, interpolation);
}

}  // namespace

CrossingResult crossing_analyse(const CrossingTables& tb, const RingEntry* ring, std::uint32_t mask,
                                const CrossingWindow& w, std::int64_t count_now, const FrontEndCorrection& corr,
                                bool interpolation, std::int32_t* scratch) {
  return analyse<false>(tb, ring, mask, w, count_now, corr, interpolation, scratch);
}

CrossingResult crossing_analyse_ref(const CrossingTables& tb, const RingEntry* ring, std::uint32_t mask,
                                    const CrossingWindow& w, std::int64_t count_now, const FrontEndCorrection& corr,
                                    bool interpolation, std::int32_t* scratch) {
  return analyse<true>(tb, ring, mask, w, count_now, corr, interpolation, scratch);
}

}  // namespace rlg::fw
