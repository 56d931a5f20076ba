// Stage 3 of Fig. 1: the per-crossing error terms.
//
// Around each turnaround the corrected phase psi_H1 of every s-th sample of a
// window of +-T samples is fitted by least squares with the known-frequency
// harmonic model
//     phi(n) = c0 + c1 n + B cos(w n) + D sin(w n),   w = pi / H,
// H the measured dither half period (studies/turnaround/DESIGN.md: four
// unknowns instead of a polynomial's seven, on a window as long as the dither
// stays harmonic: the +-45 deg of dither phase around the turnaround where
// noise injection leaves the amplitude alone, less 8 us; +-340 us at 359 Hz).
// The window is centred on the trigger's extreme-count run refined on every
// sample, and folded about its centre: the even part is projected on u^0,
// u^2, u^4, u^6, u^8 and the odd part on u, u^3 (u = n / T), seven integer dot
// products with weights that do not depend on w (start-up tables). Per
// crossing a 2x2 solve in int64 fixed point (cos(w n) - 1 by its Taylor series to
// u^8, the Gram sums from the integer weights' own moments, so the fit is the
// exact least squares of the basis they represent) gives:
//   - the dither-free phase at the centre sample: c0, the model's linear part
//     (no psi''/w^2 product; the sync sample is (centre, c0));
//   - B, and psi'' at the vertex, S = sqrt(2 pi / |psi''|) in samples;
//   - the vertex n0 (the model's derivative zero), t0 = centre + n0;
//   - psi_H1 at t0, the photodiode values sin psi_H1 and sin psi_H2 = cos psi_H1
//     there, and the eq. 5 P1/P2 terms with the sign convention the
//     simulator's stationary-phase test proved: a phase maximum (psi'' < 0)
//     is the paper's "+" crossing. With a = W_L sin(beta + pi/4),
//     b = W_L cos(beta + pi/4), the crossing errors of a cycle are a P1 + b P2.
// The crossing's own lock-in step is odd about t0 to first order, so with the
// window centred on t0 it stays out of the even part (B and c0); c0 holds
// half of the step, as the sampled accumulators hold half the crossing's P
// terms (sync_lowpass.hpp).
//
// Near the dither bias the zero-rate instant moves off the dither extreme by
// delta (the turnarounds' spacing alternates by 2 delta), and the window
// shrinks to stay within the +-45 deg: +-(H/4 - delta - 8 us), in steps of 8
// points per side (each step has its Gram sums precomputed). Below 16 points
// per side the crossing is rejected.
//
// The unit's parts (the CMSIS-DSP triple):
//   crossing_error_init()   the start-up tables;
//   crossing_analyse()      the kernel the pipeline runs: the code correction
//                           in 32-bit products when no value can saturate, the
//                           fold and the projections in three register passes;
//   crossing_analyse_ref()  the plain form: the saturating correction on every
//                           point and the dot products over the whole window.
// The same result, bit for bit (tests/firmware/test_crossing_error.cpp).
#pragma once

#include <cstdint>

#include "rlg/fw/fixed.hpp"
#include "rlg/fw/frontend_filter.hpp"
#include "rlg/fw/sample_ring.hpp"

namespace rlg::fw {

/// Start-up tables of the harmonic fit.
struct CrossingTables {
  static constexpr std::uint32_t kMaxJ = 256;       ///< folded points per side
  static constexpr std::uint32_t kLevelStep = 8;    ///< the window shrinks in steps of 8 points per side
  static constexpr std::uint32_t kMinJ = 16;        ///< the smallest window analysed, points per side
  static constexpr std::uint32_t kMaxLevels = kMaxJ / kLevelStep + 1;
  /// One window size: its Gram sums over n = -J s .. J s as polynomials in
  /// k2 = (w T)^2, from the integer weights' own moments (the full table's u).
  struct Level {
    std::uint32_t J;      ///< points per side
    std::uint32_t n;      ///< points, 2 J + 1
    std::int64_t sg[4];   ///< sum_n g = sum_k sg[k-1] k2^k (k = 1..4), g = cos(w n) - 1; Q.40
    std::int64_t sgg[7];  ///< sum_n g^2 = sum_m sgg[m-2] k2^m (m = 2..8); Q.40
    std::int64_t oinv[3]; ///< inverse Gram of the odd basis {u, u^3}: (0,0), (0,1), (1,1); Q.oinv_shift
    int oinv_shift;       ///< the largest entry below 2^62 (a small window's odd Gram is ill-conditioned in u)
  };
  std::uint32_t half_width;   ///< T, samples: the widest window (a multiple of the stride)
  std::uint32_t stride;       ///< s: every s-th sample
  std::uint32_t J;            ///< T / s
  std::uint32_t margin;       ///< samples kept between a window and the noise-injection zone (8 us)
  std::uint32_t levels;       ///< window sizes in `level` (the last is J)
  std::int32_t code_limit;    ///< 2^(bits - 1): the largest code magnitude
  std::int32_t uv[kMaxJ][6];  ///< per j = 1..J: u^2, u^4, u^6, u^8, u, u^3 in Q.24 (u = j / J)
  Level level[kMaxLevels];
};

/// The tables for half width `half_width` T and stride s (T % s == 0,
/// 1 <= T / s <= kMaxJ), `margin` samples (8 us) and ADC bits [8, 16]; false
/// when the sizes are out of range. Start-up only (double arithmetic).
bool crossing_error_init(CrossingTables& tb, std::uint32_t half_width, std::uint32_t stride, std::uint32_t margin,
                         int adc_bits);

/// What one analysis needs besides the ring.
struct CrossingWindow {
  std::uint64_t centre;          ///< the trigger's centre: the middle of the extreme count's run (every 4th sample)
  int direction;                 ///< expected: +1 phase minimum, -1 phase maximum, 0 either
  samples_q16 half_period_q16;   ///< measured dither half period H
  samples_q16 turn_offset_q16;   ///< the turnarounds' offset from the dither extreme (half their alternation), samples
  std::int64_t dd_prev_q48;      ///< |phi''| of the previous turnaround, fringes / sample^2 Q.48 (0: none yet)
};

struct CrossingResult {
  samples_q16 t0_q16;             ///< zero-rate instant (the model's vertex), sample index Q.16
  std::uint64_t centre;           ///< the window's centre sample: the instant of the dither-free phase
  std::uint32_t half_width;       ///< the window analysed, samples either side of the centre
  int direction;                  ///< +1 phase minimum (psi'' > 0), -1 phase maximum
  std::int64_t dd_q48;            ///< phi'' = psi'' / (2 pi) at t0, fringes / sample^2, Q.48
  samples_q16 s_q16;              ///< sqrt(2 pi / |psi''|) in samples, Q.16
  q30_t sin_h1_q30;               ///< sin psi_H1 at t0
  q30_t sin_h2_q30;               ///< sin psi_H2 = cos psi_H1 at t0
  fringes_q32 phase_q32;          ///< psi_H1(t0) in fringes, Q.32 (absolute, counter-anchored)
  fringes_q32 dither_free_q32;    ///< c0: the dither-free phase at the centre sample, fringes Q.32
  samples_q16 p1_q16;             ///< this crossing's contribution to acc1 (samples, Q.16)
  samples_q16 p2_q16;             ///< and to acc2
  bool valid;
};

/// Scaling and overflow (T <= 1024, J <= 256):
/// - the code correction in Q.28 (frontend_apply's arithmetic with two bits
///   of headroom; the atan2 needs only the ratio): x = ((code 256 - off) gain)
///   >> 18, c = (y sec + x tan) >> 30, saturated to int32 in the plain form;
///   the kernel's 32-bit form is taken when no code of the ADC can saturate
///   (|code - offset| < 4 amplitudes, sec + |tan| < 2: checked per window).
/// - phases: binary angles, unwrapped in an int64 Q.32 sum against the step
///   the previous turnaround's |psi''| predicts (stride 4 at 1 MHz moves the
///   phase 2.9 rad between points at the window's ends), stored as int32 Q.24
///   fringes from the first point; every |phi - phi(centre)| must stay below
///   2^30 (64 fringes; a window spans ~20), else the crossing is rejected.
/// - fold: e_j = phi(+j) + phi(-j) - 2 phi(0), d_j = phi(+j) - phi(-j): int32.
/// - weights int32 Q.24 (<= 2^24): products < 2^55, J terms: sums < 2^63.
/// - the solve in int64 Q formats (no floating point per crossing): k2 and
///   the Gram sums Q.40, the right-hand sides, B, alpha, the odd terms Q.32
///   fringes, the vertex u = n0 / T Q.32; products wider than 64 bits through
///   a 128-bit emulation (mul_shr), quotients by chunked long division
///   (div_shl); host and target execute the same integer operations.
/// - t0 Q.16 samples (int64); c0 and psi_H1(t0) as Q.32 fringes on the centre
///   sample's counter-anchored phase.
///
/// Analyse the turnaround of window `w` (the ring must hold its centre +-
/// (T + 8) samples: the refined centre stays within 8 samples of the
/// trigger's). `count_now` (the x4 count of the newest sample) restores the
/// full counts from the ring's low 32 bits. `interpolation` false: psi_H1(t0)
/// from the counter only (the middle of the counted quadrant), the fit's
/// dither angle added to it for the dither-free phase. `scratch` holds
/// 2 kMaxJ + 1 int32.
CrossingResult crossing_analyse(const CrossingTables& tb, const RingEntry* ring, std::uint32_t ring_mask,
                                const CrossingWindow& w, std::int64_t count_now, const FrontEndCorrection& corr,
                                bool interpolation, std::int32_t* scratch);

/// Reference form of crossing_analyse(): the saturating correction on every
/// point and the seven dot products over the whole (unfolded) window. The
/// same result, bit for bit (tests/firmware/test_crossing_error.cpp).
CrossingResult crossing_analyse_ref(const CrossingTables& tb, const RingEntry* ring, std::uint32_t ring_mask,
                                    const CrossingWindow& w, std::int64_t count_now, const FrontEndCorrection& corr,
                                    bool interpolation, std::int32_t* scratch);

/// The refined centre: the middle of the run of samples (every sample, the
/// ring's counts) at the extreme count within +-R of the trigger's centre,
/// R from the previous |psi''| (the run is at most +-sqrt(pi / |psi''|) long),
/// clamped to +-8 samples of it. One form: both analyses call it.
std::uint64_t crossing_refine_centre(const RingEntry* ring, std::uint32_t ring_mask, const CrossingWindow& w,
                                     std::uint32_t half_width);

/// The code correction of one sample in Q.28 (the plain, saturating form the
/// analyses use; sin psi, cos psi in Q.28).
void crossing_correct_q28(const FrontEndCorrection& c, std::int16_t ch1, std::int16_t ch2, std::int32_t& s_q28,
                          std::int32_t& c_q28);

/// The counter's phase at ring sample `n` in counts Q.24: the whole count,
/// or with `interpolation` and a valid correction the fine phase anchored on
/// it (the sync stage's fallback and midway instants). `count_now` restores
/// the entry's full count.
counts_q24 sample_phase_q24(const RingEntry* ring, std::uint64_t n, std::int64_t count_now,
                            const FrontEndCorrection& corr, bool interpolation);

/// Absolute phase of one sample in fringes Q.32, anchored on its x4 count:
/// the turn that puts the fine phase in its own quadrant nearest the
/// counted one (a count two quadrants off, after a counter skip or a
/// restart, anchors two quadrants up).
std::int64_t anchored_phase_q32(std::int64_t count_x4, std::uint32_t bam);

}  // namespace rlg::fw
