#include "rlg/fw/crossing_error.hpp"

#include "rlg/fw/fixed.hpp"

namespace rlg::fw {

void crossing_fit_init(CrossingFitWeights& fw, std::uint32_t half_width) {
  const int W = static_cast<int>(half_width);
  const int step = half_width >= 128 && half_width % 2 == 0 ? 2 : 1;
  fw.half_width = half_width;
  fw.stride = static_cast<std::uint32_t>(step);
  fw.points = static_cast<std::uint32_t>(2 * W / step + 1);
  constexpr int T = CrossingFitWeights::kTerms;
  // Normal matrix of the basis u^k, k = 0..T-1.
  double M[T][T] = {};
  for (int i = -W; i <= W; i += step) {
    const double u = static_cast<double>(i) / W;
    double p[2 * T - 1];
    p[0] = 1;
    for (int k = 1; k < 2 * T - 1; ++k) p[k] = p[k - 1] * u;
    for (int r = 0; r < T; ++r)
      for (int c = 0; c < T; ++c) M[r][c] += p[r + c];
  }
  // Invert by Gauss-Jordan.
  double inv[T][T] = {};
  for (int r = 0; r < T; ++r) inv[r][r] = 1;
  for (int c = 0; c < T; ++c) {
    int piv = c;
    for (int r = c + 1; r < T; ++r)
      if ((M[r][c] < 0 ? -M[r][c] : M[r][c]) > (M[piv][c] < 0 ? -M[piv][c] : M[piv][c])) piv = r;
    for (int k = 0; k < T; ++k) {
      double t = M[c][k]; M[c][k] = M[piv][k]; M[piv][k] = t;
      t = inv[c][k]; inv[c][k] = inv[piv][k]; inv[piv][k] = t;
    }
    const double d = M[c][c];
    for (int k = 0; k < T; ++k) { M[c][k] /= d; inv[c][k] /= d; }
    for (int r = 0; r < T; ++r) {
      if (r == c) continue;
      const double f = M[r][c];
      for (int k = 0; k < T; ++k) { M[r][k] -= f * M[c][k]; inv[r][k] -= f * inv[c][k]; }
    }
  }
  for (int k = 0; k < T; ++k) {
    // Largest weight, then the shift that puts it just under 2^22.
    double mx = 0;
    for (int i = -W; i <= W; i += step) {
      const double u = static_cast<double>(i) / W;
      double p = 1, w = 0;
      for (int j = 0; j < T; ++j) { w += inv[k][j] * p; p *= u; }
      mx = (w < 0 ? -w : w) > mx ? (w < 0 ? -w : w) : mx;
    }
    int shift = 0;
    while (mx * static_cast<double>(1LL << (shift + 1)) < 4194304.0 && shift < 60) ++shift;
    fw.shift[k] = shift;
    const double scale = static_cast<double>(1LL << shift);
    for (int i = -W; i <= W; i += step) {
      const double u = static_cast<double>(i) / W;
      double p = 1, w = 0;
      for (int j = 0; j < T; ++j) { w += inv[k][j] * p; p *= u; }
      const double v = w * scale;
      fw.w[k][(i + W) / step] = static_cast<std::int32_t>(v < 0 ? v - 0.5 : v + 0.5);
    }
    // The weights of u^k are even (k even) or odd (k odd) in u; make them so
    // exactly (the double arithmetic may differ by an LSB between u and -u),
    // so the fit can fold the window about its centre.
    const int c = W / step;
    for (int j = 1; j <= c; ++j) fw.w[k][c - j] = k % 2 == 0 ? fw.w[k][c + j] : -fw.w[k][c + j];
    if (k % 2 == 1) fw.w[k][c] = 0;
  }
}

std::int64_t anchored_phase_q32(std::int64_t count_x4, std::uint32_t bam) {
  // Middle of the counted quadrant: (count + 1/2) / 4 fringes = (2 count + 1) 2^29 in Q.32.
  const std::int64_t target = (2 * count_x4 + 1) * (std::int64_t{1} << 29);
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

namespace {

constexpr std::int64_t kPiQ29 = 1686629713LL;  // pi * 2^29

constexpr int kT = CrossingFitWeights::kTerms;

/// p(u) = sum a_k u^k and its first two derivatives, u in Q.30, a in Q.24.
void poly_eval(const std::int64_t* a, std::int64_t u, std::int64_t& v, std::int64_t& d1, std::int64_t& d2) {
  v = a[kT - 1];
  d1 = (kT - 1) * a[kT - 1];
  d2 = (kT - 1) * (kT - 2) * a[kT - 1];
  for (int k = kT - 2; k >= 0; --k) {
    v = a[k] + ((v * u) >> 30);
    if (k >= 1) d1 = k * a[k] + ((d1 * u) >> 30);
    if (k >= 2) d2 = k * (k - 1) * a[k] + ((d2 * u) >> 30);
  }
}

struct Fit {
  std::int64_t a[kT];  // fringes, Q.24, in u = (i - centre) / W
  std::int64_t u_q30; // vertex
  std::int64_t value_q24, curvature_q24;
};

/// frontend_apply() for offsets within +-2^30 (the caller checks): the same
/// results, with 32x32-bit products while the intermediate values fit in
/// 32 bits (always, short of a corrupt correction).
inline void apply_fast(const FrontEndCorrection& c, std::int16_t ch1, std::int16_t ch2, std::int32_t& s_q30,
                       std::int32_t& c_q30) {
  const std::int32_t a1 = static_cast<std::int32_t>(ch1) * 256 - c.off1_q8;
  const std::int32_t a2 = static_cast<std::int32_t>(ch2) * 256 - c.off2_q8;
  const std::int64_t s = (static_cast<std::int64_t>(a1) * c.gain1) >> 16;
  const std::int64_t y = (static_cast<std::int64_t>(a2) * c.gain2) >> 16;
  const auto s32 = static_cast<std::int32_t>(s);
  const auto y32 = static_cast<std::int32_t>(y);
  if (s32 != s || y32 != y) {
    frontend_apply(c, ch1, ch2, s_q30, c_q30);
    return;
  }
  const std::int64_t cc = (static_cast<std::int64_t>(y32) * c.sec_q30 + static_cast<std::int64_t>(s32) * c.tan_q30) >> 30;
  s_q30 = s32;
  c_q30 = static_cast<std::int32_t>(cc > INT32_MAX ? INT32_MAX : (cc < INT32_MIN ? INT32_MIN : cc));
}

/// sum_j w[j] d[j*dstep] for j < n, and the same with w2 (two terms per pass
/// over the data: one load of each value, two 32x32->64 multiply-accumulates).
inline void dot2(const std::int32_t* w1, const std::int32_t* w2, const std::int32_t* d, int dstep, int n,
                 std::int64_t& acc1, std::int64_t& acc2) {
  std::int64_t a1 = 0, a2 = 0;
  for (int j = 0; j < n; ++j) {
    const std::int32_t v = d[j * dstep];
    a1 += static_cast<std::int64_t>(w1[j]) * v;
    a2 += static_cast<std::int64_t>(w2[j]) * v;
  }
  acc1 = a1;
  acc2 = a2;
}

/// Fit the window centred on `centre`; phase relative to the centre sample.
/// `Reference`: the plain form (frontend_apply() on every point, the direct
/// dot products) instead of the kernel's fast paths.
template <bool Reference>
bool fit_window(const CrossingFitWeights& fw, const RingEntry* ring, std::uint32_t mask, std::uint64_t centre,
                const FrontEndCorrection& corr, Fit& f, std::uint32_t& centre_bam, std::int32_t* phase) {
  const int W = static_cast<int>(fw.half_width);
  const int step = static_cast<int>(fw.stride);
  const int points = static_cast<int>(fw.points);
  const bool fast = !Reference && corr.off1_q8 < (1 << 30) && corr.off1_q8 > -(1 << 30) && corr.off2_q8 < (1 << 30) &&
                    corr.off2_q8 > -(1 << 30);
  // Fine phase of every stride-th window sample (binary angle), then
  // unwrapped along the window (Q.24 fringes; the sum is kept in Q.32 so no
  // rounding accumulates). The correction is copied so the stores to `phase`
  // cannot alias it.
  const FrontEndCorrection cr = corr;
  const auto first = static_cast<std::uint32_t>(centre - static_cast<std::uint64_t>(W));
  auto* const bam = reinterpret_cast<std::uint32_t*>(phase);
  for (int p = 0; p < points; ++p) {
    const RingEntry& e = ring[(first + static_cast<std::uint32_t>(p * step)) & mask];
    std::int32_t s = 0, c = 0;
    if (fast) {
      apply_fast(cr, e.ch1, e.ch2, s, c);
    } else {
      frontend_apply(cr, e.ch1, e.ch2, s, c);
    }
    bam[p] = atan2_bam(s, c);
  }
  centre_bam = bam[W / step];
  std::uint32_t bam_prev = bam[0];
  std::int64_t unwrapped_q32 = 0;
  phase[0] = 0;
  for (int p = 1; p < points; ++p) {
    const std::uint32_t b = bam[p];
    unwrapped_q32 += static_cast<std::int32_t>(b - bam_prev);
    bam_prev = b;
    phase[p] = static_cast<std::int32_t>(unwrapped_q32 >> 8);
  }
  const int mid = W / step;  // the centre point; points = 2 mid + 1
  const std::int32_t ref = phase[mid];
  // Fold about the centre: the even terms' weights are even, the odd terms'
  // odd (crossing_fit_init), so sum_i w_i (phase_i - ref) is
  // sum_j w_(mid+j) (p_(mid+j) +- p_(mid-j)) over half the points, with
  // p = phase - ref (zero at the centre). In place: the sums go to
  // phase[mid + j], the differences to phase[mid - j]. Needs |p| < 2^30
  // (64 fringes, far beyond a turnaround window's few); else the direct form.
  int j = 1;
  for (; !Reference && j <= mid; ++j) {
    const std::int32_t a = phase[mid + j] - ref;
    const std::int32_t b = phase[mid - j] - ref;
    if ((static_cast<std::uint32_t>(a ^ (a >> 31)) | static_cast<std::uint32_t>(b ^ (b >> 31))) >= (1U << 30)) break;
    phase[mid + j] = a + b;
    phase[mid - j] = a - b;
  }
  if (!Reference && j > mid) {
    std::int64_t acc[kT];
    const std::int32_t* sym = phase + mid + 1;
    const std::int32_t* anti = phase + mid - 1;  // descending
    dot2(fw.w[0] + mid + 1, fw.w[2] + mid + 1, sym, 1, mid, acc[0], acc[2]);
    dot2(fw.w[4] + mid + 1, fw.w[6] + mid + 1, sym, 1, mid, acc[4], acc[6]);
    dot2(fw.w[1] + mid + 1, fw.w[3] + mid + 1, anti, -1, mid, acc[1], acc[3]);
    std::int64_t unused = 0;
    dot2(fw.w[5] + mid + 1, fw.w[5] + mid + 1, anti, -1, mid, acc[5], unused);
    for (int k = 0; k < kT; ++k) f.a[k] = acc[k] >> fw.shift[k];
  } else {
    // Undo the fold (exact: the folded pairs were in range), then the direct sums.
    for (int jj = 1; jj < j; ++jj) {
      const std::int32_t sum = phase[mid + jj];
      const std::int32_t diff = phase[mid - jj];
      phase[mid + jj] = (sum + diff) / 2 + ref;
      phase[mid - jj] = (sum - diff) / 2 + ref;
    }
    for (int k = 0; k < kT; ++k) {
      std::int64_t acc = 0;
      for (int i = 0; i < points; ++i) acc += static_cast<std::int64_t>(fw.w[k][i]) * (phase[i] - ref);
      f.a[k] = acc >> fw.shift[k];
    }
  }
  // Vertex: p'(u) = 0, Newton from -a1/(2 a2).
  if (f.a[2] == 0) return false;
  std::int64_t u = -(f.a[1] << 30) / (2 * f.a[2]);
  std::int64_t v = 0, d1 = 0, d2 = 0;
  for (int it = 0; it < 3; ++it) {
    if (u > (1LL << 30) || u < -(1LL << 30)) return false;
    poly_eval(f.a, u, v, d1, d2);
    if (d2 == 0) return false;
    u -= (d1 << 30) / d2;
  }
  if (u > (1LL << 29) || u < -(1LL << 29)) return false;  // vertex must lie in the inner half
  poly_eval(f.a, u, v, d1, d2);
  f.u_q30 = u;
  f.value_q24 = v;
  f.curvature_q24 = d2;
  return true;
}

template <bool Reference>
CrossingResult analyse_window(const CrossingFitWeights& fw, const RingEntry* ring, std::uint32_t mask,
                              std::uint64_t centre, std::int64_t count_now, const FrontEndCorrection& corr,
                              samples_q16 half_period_q16, int expected_direction, bool interpolation,
                              std::int32_t* scratch) {
  // A valid result has every field set below; a refused one is all zero.
  // Neither r nor f is cleared first: that was two memsets per crossing on
  // the target (~130 instructions), which the plausibility checks spend.
  CrossingResult r;
  const auto refused = [] {
    CrossingResult z{};
    z.valid = false;
    return z;
  };
  const std::int64_t W = fw.half_width;
  Fit f;  // fit_window() sets every field it returns true with
  std::uint32_t cbam = 0;
  if (!fit_window<Reference>(fw, ring, mask, centre, corr, f, cbam, scratch)) return refused();
  // Re-centre once on the vertex if the trigger's extreme was off by more
  // than 1/32 of the window (the lock-in step must sit near the middle for
  // its odd symmetry to keep out of the curvature).
  const std::int64_t off = (f.u_q30 * W + (1LL << 29)) >> 30;
  if (off > W / 32 || off < -W / 32) {
    centre = static_cast<std::uint64_t>(static_cast<std::int64_t>(centre) + off);
    if (!fit_window<Reference>(fw, ring, mask, centre, corr, f, cbam, scratch)) return refused();
  }
  r.direction = f.curvature_q24 > 0 ? +1 : -1;
  if (expected_direction != 0 && r.direction != expected_direction) return refused();
  const std::int64_t cabs = f.curvature_q24 < 0 ? -f.curvature_q24 : f.curvature_q24;
  if (cabs < (1 << 20)) return refused();  // under 1/16 fringe of curvature over the window: no real turnaround
  r.curvature_q24 = f.curvature_q24;
  r.t0_q16 = static_cast<std::int64_t>(centre << 16) + ((f.u_q30 * W) >> 14);

  // Absolute phase: the centre sample anchored on the counter, plus the fit.
  const RingEntry& ce = ring[centre & mask];
  // The centre's full count from its low 32 bits and the count now.
  const auto full_count = [count_now](std::int32_t lo) {
    return count_now + static_cast<std::int32_t>(static_cast<std::uint32_t>(lo) - static_cast<std::uint32_t>(count_now));
  };
  const std::int64_t count_c = full_count(ce.count_lo);
  const std::int64_t centre_q32 = anchored_phase_q32(count_c, cbam);
  if (interpolation) {
    r.phase_q32 = centre_q32 + (f.value_q24 << 8);
  } else {
    // Counter only: the middle of the counted quadrant at the sample nearest t0.
    const std::int64_t n0 = (r.t0_q16 + (1 << 15)) >> 16;
    const std::int64_t c0 = full_count(ring[static_cast<std::uint64_t>(n0) & mask].count_lo);
    r.phase_q32 = (2 * c0 + 1) * (std::int64_t{1} << 29);
  }
  // S = W / sqrt(curvature) samples: sqrt(c_q24 << 32) = sqrt(c) 2^28.
  const std::uint32_t sq = isqrt64(static_cast<std::uint64_t>(cabs) << 32);
  if (sq == 0) return refused();
  r.s_q16 = (W << 44) / sq;
  // Photodiode values at t0 from the fitted phase.
  const auto frac = static_cast<std::uint32_t>(static_cast<std::uint64_t>(r.phase_q32));
  q30_t sn = 0, cs = 0;
  sincos_bam(frac, sn, cs);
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
  // Dither-free phase: + curvature * (H / (pi W))^2, H the half period in samples.
  // r = H/(pi W): (H_q16 << 20) / W is Q.36; * 2^17 / pi_q29 gives Q.24.
  const std::int64_t hw_q36 = (half_period_q16 << 20) / W;
  const std::int64_t ratio_q24 = (hw_q36 << 17) / kPiQ29;
  const std::int64_t f_q24 = (ratio_q24 * ratio_q24) >> 24;
  r.dither_free_q32 = r.phase_q32 + ((r.curvature_q24 * f_q24) >> 16);
  r.valid = true;
  return r;
}

}  // namespace

CrossingResult crossing_analyse(const CrossingFitWeights& fw, const RingEntry* ring, std::uint32_t mask,
                                std::uint64_t centre, std::int64_t count_now, const FrontEndCorrection& corr,
                                samples_q16 half_period_q16, int expected_direction, bool interpolation,
                                std::int32_t* scratch) {
  return analyse_window<false>(fw, ring, mask, centre, count_now, corr, half_period_q16, expected_direction,
                               interpolation, scratch);
}

CrossingResult crossing_analyse_ref(const CrossingFitWeights& fw, const RingEntry* ring, std::uint32_t mask,
                                    std::uint64_t centre, std::int64_t count_now, const FrontEndCorrection& corr,
                                    samples_q16 half_period_q16, int expected_direction, bool interpolation,
                                    std::int32_t* scratch) {
  return analyse_window<true>(fw, ring, mask, centre, count_now, corr, half_period_q16, expected_direction,
                              interpolation, scratch);
}

}  // namespace rlg::fw
