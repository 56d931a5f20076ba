// Vectorisable inner loops of the simulator. Each kernel works on plain
// arrays with no calls and no data-dependent branches, so the compiler turns
// it into SIMD code; RLG_SIM_CLONES adds AVX2 and AVX-512 clones chosen at
// run time. Every clone executes the same IEEE operations in the same order
// (no FMA: -ffp-contract=off, and these targets do not enable FMA), so the
// output bits do not depend on the machine.
#pragma once

#include <cstdint>

#include "rlg/sim/fastmath.hpp"
#include "rlg/sim/physics.hpp"

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(RLG_SIM_NO_CLONES)
#define RLG_SIM_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define RLG_SIM_CLONES
#endif

namespace rlg::sim::kernels {

struct GridOut {
  double* __restrict theta;
  double* __restrict dangle;
  double* __restrict W;
  double* __restrict Wd;
  double* __restrict er;
  double* __restrict ei;
  double* __restrict qr;
  double* __restrict qi;
};

/// Unperturbed motion on grid points [j0, j1) of one half cycle (amplitudes
/// a_prev, a_next fixed), constant input rate: Theta, dither angle, W, W',
/// e^{i Theta} and q = c e^{i Theta}.
struct GridParams {
  double y0, dy;          // y = y0 + dy j; x = pi (y - kr)
  double kr;              // round(y) on this range
  double a_prev, a_next;  // amplitudes of half cycles k-1, k
  double sign;            // (-1)^k
  double w_d;             // dither angular frequency
  double twopiK;
  double in_rem, w_in_dt, w_in, rd_in;  // input: Theta_in = in_rem + w_in_dt * j
  double c_re, c_im;      // lock-in W_L e^{i phi_L}
};

void grid_angle_envelope(const GridParams& p, int j0, int j1, const GridOut& o);
void grid_rate_envelope(const GridParams& p, int j0, int j1, const GridOut& o);

/// Magnus propagators for intervals [j, j+1), j in [0, n).
void magnus(int n, double h, const double* __restrict qr, const double* __restrict qi,
            const double* __restrict W, double* __restrict ur, double* __restrict ui,
            double* __restrict vr, double* __restrict vi);

/// Products of consecutive propagators, U2_k = U_{2k+1} U_{2k}, k in [0, n_pairs).
/// Each U is [[u, v], [conj(v), conj(u)]] (SU(1,1)); so is the product.
void pair_products(int n_pairs, const double* __restrict ur, const double* __restrict ui,
                   const double* __restrict vr, const double* __restrict vi, double* __restrict u2r,
                   double* __restrict u2i, double* __restrict v2r, double* __restrict v2i);

/// The odd grid points from the even ones: state_{2k+1} = U_{2k} state_{2k}.
void odd_points(int n_pairs, const double* __restrict ur, const double* __restrict ui,
                const double* __restrict vr, const double* __restrict vi, double* __restrict pr,
                double* __restrict pi, double* __restrict rr, double* __restrict ri);

struct ReadoutParams {
  double rho_re, rho_im;    // e^{i(phi_L0 + beta)}
  double quad_re, quad_im;  // e^{i eps}
  double T1, T2;
  double a1, a2, o1, o2;    // amplitude and offset, V
  double scale;             // codes per volt
  double code_min, code_max;
};

/// The grid arrays the beat phase is formed from (see simulator.cpp for each).
struct PhaseArrays {
  const double* er;
  const double* ei;
  const double* qr;
  const double* qi;
  const double* W;
  const double* Wd;
  const double* pr;
  const double* pi;
  const double* rr;
  const double* ri;
};

/// The beat phase at the samples, all the readout needs of the integration:
/// e^{i psi} (re, im), psi' and psi'' at grid points 0, stride, 2 stride, ...
/// of n samples. The integration's side of the readout, so that a pipelined
/// simulator hands over 4 numbers a sample, not the 10 grid arrays.
struct SamplePhase {
  double* __restrict er;
  double* __restrict ei;
  double* __restrict om;
  double* __restrict omd;
};
void sample_phase(int n, int stride, const PhaseArrays& a, const SamplePhase& out);

/// ADC codes (interleaved) for n samples from their beat phase and their
/// additive noise voltages.
struct ReadoutArrays {
  const double* er;   ///< e^{i psi} of the samples
  const double* ei;
  const double* om;   ///< psi'
  const double* omd;  ///< psi''
  const double* noise1;
  const double* noise2;
};
void readout(int n, const ReadoutParams& p, const ReadoutArrays& a, std::int16_t* __restrict out);

}  // namespace rlg::sim::kernels
