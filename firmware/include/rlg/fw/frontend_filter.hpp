// Stage 1 of Fig. 1: the front-end filter. Estimates each photodiode
// channel's DC offset and gain and the quadrature phase error continuously
// from the signals themselves (a least-squares fit of the Lissajous ellipse,
// Heydemann's method), and applies the correction to the samples the
// crossing analysis needs.
//
// Model: ch1 = o1 + A1 sin(psi), ch2 = o2 + A2 cos(psi + eps). Corrected:
//   s = (ch1 - o1)/A1 = sin psi,  c = ((ch2 - o2)/A2 + s sin eps)/cos eps = cos psi.
//
// The pipeline feeds it 65 points from the middle of every crossing window
// (where the beat is slow, so photodiode bandwidth does not distort the
// ellipse): frontend_accumulate_window(), the block kernel, or its reference
// form frontend_accumulate_window_ref() (frontend_accumulate() on each
// point), proven equal bit for bit. Moments are summed in int64 over sub-blocks of 1024 points
// (|x|^4 <= 2^52 for 14-bit codes: sums < 2^62), folded into double and
// solved every 16384 points (0.35 s at 718 crossings/s). The solve is not on
// the per-sample path; it uses only IEEE double arithmetic (sqrt is IEEE
// exact), so host and target agree bit for bit.
//
// Each solve also judges its points: are they a Lissajous ellipse at all?
// The fit minimises sum (g(X, Y) - 1)^2 over the conic g = A X^2 + B XY +
// C Y^2 + D X + E Y; at its solution that sum is n - c.r (c the conic, r the
// right-hand side, both at hand), and divided by the ellipse's own level k
// (g - 1 = k (rho^2 - 1), rho the radius in units of the fitted ellipse) it
// gives rms(rho^2 - 1), twice the rms relative radial spread of the points
// about the ellipse: ~1e-3 for a beat (the ADC noise), 0.7 for a cloud of
// Gaussian noise, 0.53 for uniform noise. Above kMaxFitResidual (or when no
// ellipse fits: the conic is not one, or its quadrature error passes 30 deg,
// as when both inputs carry the same photodiode) the points are no
// interferometer signal: `not_ellipse` is set and the correction is withdrawn
// (corr.valid false), so no crossing is analysed until a fit passes again.
// The verdict is made on every solve, whatever the amplitudes (small noise
// is noise too); a correction is only made when neither channel is lost.
#pragma once

#include <cstdint>

#include "rlg/fw/sample_ring.hpp"
#include "rlg/fw/status.hpp"

namespace rlg::fw {

/// The correction in fixed point.
struct FrontEndCorrection {
  std::int32_t off1_q8 = 0;      ///< channel offsets, ADC codes, Q.8
  std::int32_t off2_q8 = 0;
  std::int32_t gain1 = 0;        ///< 2^38 / A1 (A in codes): s_q30 = ((x*256 - off) * gain) >> 16
  std::int32_t gain2 = 0;
  std::int32_t sec_q30 = 1 << 30;  ///< 1 / cos(eps), q30
  std::int32_t tan_q30 = 0;        ///< tan(eps), q30
  std::int16_t thr1 = 0;         ///< counter thresholds: offsets rounded to codes
  std::int16_t thr2 = 0;
  double amp1_codes = 0;         ///< for status and tools
  double amp2_codes = 0;
  double quad_error_rad = 0;
  bool valid = false;
};

struct FrontEndState {
  /// Largest rms(rho^2 - 1) of a fit that is taken for a beat (see above).
  /// Measured (tests/firmware/test_plausibility.cpp): the genuine variants
  /// 0.00076 to 0.0081 (photodiode bandwidths mismatched), photodiode 1
  /// clipped at 1.15 V of a +-1 V range 0.064, at 2 V 0.18; noise 0.48
  /// (Gaussian clipped at the rails) to 0.71, a channel replaced by noise
  /// 0.48. 0.25 sits 3.9x above the clipped ADC and 1.9x under the least
  /// noise.
  static constexpr double kMaxFitResidual = 0.25;
  static constexpr int kMoments = 14;
  static constexpr std::uint32_t kSubBlock = 1024;  ///< points per int64 sub-block
  static constexpr std::uint32_t kSolveEvery = 16384;  ///< points per solve
  std::int64_t m[kMoments];      ///< current sub-block: X^4, X^3Y, X^2Y^2, XY^3, Y^4, X^3, X^2Y, XY^2, Y^3, X^2, XY, Y^2, X, Y
  double acc[kMoments];          ///< folded sub-blocks since the last solve
  std::uint32_t n_sub;           ///< points in the current sub-block
  std::uint32_t n_acc;           ///< points since the last solve
  std::int32_t cx, cy;           ///< centre the moments are taken about (codes)
  int shift;                     ///< X = (x - cx) >> shift (shift = max(0, bits - 14))
  std::int32_t loss_threshold_codes;  ///< amplitude below this is a lost signal
  bool loss1, loss2;             ///< latest verdicts
  std::uint32_t solves;          ///< number of successful solves
  FrontEndCorrection corr;
  bool not_ellipse;              ///< latest verdict: the points lie on no ellipse (noise); correction withdrawn
  double fit_residual;           ///< latest fit's rms(rho^2 - 1); -1 when the conic was no ellipse (for status and tools)
  std::uint32_t attempts;        ///< number of solves attempted (each gives the verdicts above)
  std::uint32_t verdict_bits;    ///< the verdicts as status bits: kSignalLossCh1/Ch2 (loss1/loss2), kNoValidSignal (not_ellipse)
  // Disturbances (frontend_note_disturbance()): a fit on points near a
  // clip, a lost channel, a gap, ... does not replace a correction fitted
  // on clean points (its verdicts stand), unless the disturbance lasts
  // kMaxDiscards solves.
  static constexpr std::uint32_t kMaxDiscards = 2;
  std::uint64_t points_from;     ///< stream sample of the first point since the last solve
  std::uint64_t points_until;    ///< one past the last point's sample
  bool points_disturbed;         ///< a disturbance met the points since the last solve
  bool corr_clean;               ///< the correction in force was fitted on undisturbed points
  std::uint32_t discards_in_row; ///< fits in a row whose correction was discarded (disturbed points)
  std::uint32_t discards;        ///< fits discarded so far (for tools)
};

/// The front end's verdicts as status bits (frontend_solve() sets them).
inline std::uint32_t frontend_status_bits(const FrontEndState& st) { return st.verdict_bits; }

void frontend_init(FrontEndState& st, int adc_bits);

/// Moment sums wrap modulo 2^64 (defined behaviour, the same bits as the
/// signed sums wherever those do not overflow): codes beyond the ADC's bits
/// or a centre at the far rail (|X| up to 2^16) make fourth powers past
/// 2^63, which a signed sum would make undefined. Such points carry no
/// beat; the solve's residual test rejects what they give.
inline void frontend_moment_add(std::int64_t& m, std::uint64_t v) {
  m = static_cast<std::int64_t>(static_cast<std::uint64_t>(m) + v);
}

/// Add one (sub)sample to the moments.
inline void frontend_accumulate(FrontEndState& st, std::int16_t ch1, std::int16_t ch2) {
  const auto X = static_cast<std::uint64_t>(static_cast<std::int64_t>((static_cast<std::int32_t>(ch1) - st.cx) >> st.shift));
  const auto Y = static_cast<std::uint64_t>(static_cast<std::int64_t>((static_cast<std::int32_t>(ch2) - st.cy) >> st.shift));
  const std::uint64_t X2 = X * X, Y2 = Y * Y, XY = X * Y;
  frontend_moment_add(st.m[0], X2 * X2);
  frontend_moment_add(st.m[1], X2 * XY);
  frontend_moment_add(st.m[2], X2 * Y2);
  frontend_moment_add(st.m[3], XY * Y2);
  frontend_moment_add(st.m[4], Y2 * Y2);
  frontend_moment_add(st.m[5], X2 * X);
  frontend_moment_add(st.m[6], X2 * Y);
  frontend_moment_add(st.m[7], X * Y2);
  frontend_moment_add(st.m[8], Y2 * Y);
  frontend_moment_add(st.m[9], X2);
  frontend_moment_add(st.m[10], XY);
  frontend_moment_add(st.m[11], Y2);
  frontend_moment_add(st.m[12], X);
  frontend_moment_add(st.m[13], Y);
  ++st.n_sub;
}

/// Block kernel: frontend_accumulate() on the ring entries of stream samples
/// first, first + step, ... <= last, with the same sums. While |X|, |Y| <=
/// 2^14 (always, for codes in range and a centre in range) the squares and
/// XY fit in 32 bits and each moment is one 32x32->64 multiply-accumulate,
/// in two passes so the sums stay in registers; any other point goes through
/// frontend_accumulate() itself. |v| <= 2^14 keeps the fourth powers under
/// 2^56; the sums wrap modulo 2^64 (frontend_moment_add), here as there.
void frontend_accumulate_window(FrontEndState& st, const RingEntry* ring, std::uint64_t first, std::uint64_t last,
                                std::uint64_t step);

/// Reference form of frontend_accumulate_window(): frontend_accumulate() on
/// each point in turn.
void frontend_accumulate_window_ref(FrontEndState& st, const RingEntry* ring, std::uint64_t first, std::uint64_t last,
                                    std::uint64_t step);

/// Fold the sub-block when full, and solve when enough points are in.
/// Returns true when a solve was attempted (its result valid or not).
/// frontend_fold() + frontend_solve().
bool frontend_step(FrontEndState& st);

/// Fold the sub-block into the double sums when full. Returns true when
/// enough points are in for a solve (frontend_solve() would attempt one).
bool frontend_fold(FrontEndState& st);

/// Enough points are in for a solve: the front end takes no more until it
/// has solved (or discarded) them.
inline bool frontend_full(const FrontEndState& st) { return st.n_acc >= FrontEndState::kSolveEvery; }

/// The pipeline's step for one turnaround window: the points of stream
/// samples first, first + step, ... <= last through
/// frontend_accumulate_window() (the kernel), their span remembered for
/// the disturbances that may yet be found on them, and the sub-block
/// folded. Returns frontend_fold()'s answer. Nothing is taken while full.
bool frontend_take_window(FrontEndState& st, const RingEntry* ring, std::uint64_t first, std::uint64_t last,
                          std::uint64_t step);

/// A disturbance (clip, lost channel, gap, ...) on stream samples before
/// `until`: the points since the last solve are disturbed when any lies
/// before it.
inline void frontend_note_disturbance(FrontEndState& st, std::uint64_t until) {
  if (st.n_acc + st.n_sub > 0 && until > st.points_from) st.points_disturbed = true;
}

/// Solve when enough points are in (the double part, IEEE arithmetic; the
/// pipeline runs it in a frame with no crossing analysis, so the two costs
/// do not add up in one frame, once the verdicts on the points are final).
/// Disturbed points (frontend_note_disturbance()) give their verdicts
/// (a lost channel, no ellipse: the correction withdrawn) but no new
/// correction while one fitted on clean points is in force, for at most
/// kMaxDiscards solves in a row (a lasting change is then what there is).
/// Returns true when a solve was attempted.
bool frontend_solve(FrontEndState& st);

/// Corrected sin psi and cos psi of one sample, q30. Scaling: (x * 256 - off)
/// is Q.8 codes (< 2^24 for 16-bit codes), times gain (< 2^31) < 2^55, >> 16
/// gives q30 (|s| <= ~1.1 * 2^30 with noise); the quadrature term
/// (y * sec + s * tan) < 2^62 before >> 30. Results saturate to int32.
inline void frontend_apply(const FrontEndCorrection& c, std::int16_t ch1, std::int16_t ch2, std::int32_t& s_q30,
                           std::int32_t& c_q30) {
  const std::int64_t s = ((static_cast<std::int64_t>(ch1) * 256 - c.off1_q8) * c.gain1) >> 16;
  const std::int64_t y = ((static_cast<std::int64_t>(ch2) * 256 - c.off2_q8) * c.gain2) >> 16;
  const std::int64_t cc = (y * c.sec_q30 + s * c.tan_q30) >> 30;
  s_q30 = static_cast<std::int32_t>(s > INT32_MAX ? INT32_MAX : (s < INT32_MIN ? INT32_MIN : s));
  c_q30 = static_cast<std::int32_t>(cc > INT32_MAX ? INT32_MAX : (cc < INT32_MIN ? INT32_MIN : cc));
}

}  // namespace rlg::fw
