#include "kernels.hpp"

#include <algorithm>

#include "rlg/sim/units.hpp"

namespace rlg::sim::kernels {

namespace {

template <NoiseInjectionModel Model>
[[gnu::always_inline]] inline void grid_body(const GridParams& params, int j0, int j1, const GridOut& out) {
  const GridParams p = params;  // local copies: no aliasing with the outputs
  double* __restrict theta = out.theta;
  double* __restrict dangle = out.dangle;
  double* __restrict W = out.W;
  double* __restrict Wd = out.Wd;
  double* __restrict er = out.er;
  double* __restrict ei = out.ei;
  double* __restrict qr = out.qr;
  double* __restrict qi = out.qi;
  for (int j = j0; j < j1; ++j) {
    const double jd = static_cast<double>(j);
    const double y = p.y0 + p.dy * jd;
    const double x = kPi * (y - p.kr);
    const auto scx = fastmath::sincos_half_range(x);
    const DitherState ds = dither_shape(Model, p.w_d, p.a_prev, p.a_next, p.sign, x, scx.sin, scx.cos);
    const double th = (p.in_rem + p.w_in_dt * jd) + p.twopiK * ds.angle_rad;
    theta[j] = th;
    dangle[j] = ds.angle_rad;
    W[j] = p.w_in + p.twopiK * ds.rate_rad_per_s;
    Wd[j] = p.rd_in + p.twopiK * ds.accel_rad_per_s2;
  }
  // Second loop (GCC 12 vectorises the two halves separately, not fused).
  for (int j = j0; j < j1; ++j) {
    const auto e = fastmath::sincos(theta[j]);
    er[j] = e.cos;
    ei[j] = e.sin;
    qr[j] = p.c_re * e.cos - p.c_im * e.sin;
    qi[j] = p.c_re * e.sin + p.c_im * e.cos;
  }
}

}  // namespace

RLG_SIM_CLONES void grid_angle_envelope(const GridParams& p, int j0, int j1, const GridOut& o) {
  grid_body<NoiseInjectionModel::AngleEnvelope>(p, j0, j1, o);
}
RLG_SIM_CLONES void grid_rate_envelope(const GridParams& p, int j0, int j1, const GridOut& o) {
  grid_body<NoiseInjectionModel::RateEnvelope>(p, j0, j1, o);
}

RLG_SIM_CLONES void magnus(int n, double h, const double* __restrict qr, const double* __restrict qi,
                           const double* __restrict W, double* __restrict ur, double* __restrict ui,
                           double* __restrict vr, double* __restrict vi) {
  const double h2_12 = h * h / 12.0;
  for (int j = 0; j < n; ++j) {
    // beta = i conj(q)/2, beta' = W conj(q)/2 (see simulator.cpp)
    const double b0r = 0.5 * qi[j], b0i = 0.5 * qr[j];
    const double b1r = 0.5 * qi[j + 1], b1i = 0.5 * qr[j + 1];
    const double d0r = 0.5 * W[j] * qr[j], d0i = -0.5 * W[j] * qi[j];
    const double d1r = 0.5 * W[j + 1] * qr[j + 1], d1i = -0.5 * W[j + 1] * qi[j + 1];
    const double Br = 0.5 * h * (b0r + b1r) + h2_12 * (d0r - d1r);
    const double Bi = 0.5 * h * (b0i + b1i) + h2_12 * (d0i - d1i);
    const double alpha = 2.0 * h2_12 * (b1i * b0r - b1r * b0i);
    const double s2 = Br * Br + Bi * Bi - alpha * alpha;
    const double C = 1.0 + s2 * (0.5 + s2 / 24.0);
    const double S = 1.0 + s2 * (1.0 / 6.0 + s2 / 120.0);
    ur[j] = C;
    ui[j] = S * alpha;
    vr[j] = S * Br;
    vi[j] = S * Bi;
  }
}

RLG_SIM_CLONES void pair_products(int n_pairs, const double* __restrict ur, const double* __restrict ui,
                                  const double* __restrict vr, const double* __restrict vi, double* __restrict u2r,
                                  double* __restrict u2i, double* __restrict v2r, double* __restrict v2i) {
  for (int k = 0; k < n_pairs; ++k) {
    const int a = 2 * k;      // U0 = U_{2k}
    const int b = 2 * k + 1;  // U1 = U_{2k+1}
    // u = u1 u0 + v1 conj(v0);  v = u1 v0 + v1 conj(u0)
    u2r[k] = (ur[b] * ur[a] - ui[b] * ui[a]) + (vr[b] * vr[a] + vi[b] * vi[a]);
    u2i[k] = (ur[b] * ui[a] + ui[b] * ur[a]) + (vi[b] * vr[a] - vr[b] * vi[a]);
    v2r[k] = (ur[b] * vr[a] - ui[b] * vi[a]) + (vr[b] * ur[a] + vi[b] * ui[a]);
    v2i[k] = (ur[b] * vi[a] + ui[b] * vr[a]) + (vi[b] * ur[a] - vr[b] * ui[a]);
  }
}

RLG_SIM_CLONES void odd_points(int n_pairs, const double* __restrict ur, const double* __restrict ui,
                               const double* __restrict vr, const double* __restrict vi, double* __restrict pr,
                               double* __restrict pi, double* __restrict rr, double* __restrict ri) {
  for (int k = 0; k < n_pairs; ++k) {
    const int a = 2 * k;
    const double p0r = pr[a], p0i = pi[a], r0r = rr[a], r0i = ri[a];
    // p' = u p + v r ; r' = conj(v) p + conj(u) r
    pr[a + 1] = (ur[a] * p0r - ui[a] * p0i) + (vr[a] * r0r - vi[a] * r0i);
    pi[a + 1] = (ur[a] * p0i + ui[a] * p0r) + (vr[a] * r0i + vi[a] * r0r);
    rr[a + 1] = (vr[a] * p0r + vi[a] * p0i) + (ur[a] * r0r + ui[a] * r0i);
    ri[a + 1] = (vr[a] * p0i - vi[a] * p0r) + (ur[a] * r0i - ui[a] * r0r);
  }
}

/// First-order low-pass (time constant T) on a sinusoid of slowly varying
/// frequency w = psi': response u e^{i psi}, u = 1/(1 + i w T) + i w' T^2/(1 + i w T)^3
/// (error O((w' T^2)^2)). T = 0 gives u = 1 exactly.
[[gnu::always_inline]] inline void lowpass_response(double om, double omd, double T, double& ur, double& ui) {
  const double a = om * T;
  const double den = 1.0 / (1.0 + a * a);
  const double wr = den, wi = -a * den;
  const double w2r = wr * wr - wi * wi, w2i = 2.0 * wr * wi;
  const double w3r = w2r * wr - w2i * wi, w3i = w2r * wi + w2i * wr;
  const double k = omd * T * T;
  ur = wr - k * w3i;
  ui = wi + k * w3r;
}

template <int Stride>
[[gnu::always_inline]] inline void sample_phase_impl(int n, int stride, const PhaseArrays& arrays,
                                                     const SamplePhase& o) {
  // Local restrict pointers: the compiler may then vectorise.
  const double* __restrict er = arrays.er;
  const double* __restrict ei = arrays.ei;
  const double* __restrict qr = arrays.qr;
  const double* __restrict qi = arrays.qi;
  const double* __restrict W = arrays.W;
  const double* __restrict Wd = arrays.Wd;
  const double* __restrict pr = arrays.pr;
  const double* __restrict pi = arrays.pi;
  const double* __restrict rr = arrays.rr;
  const double* __restrict ri = arrays.ri;
  double* __restrict oer = o.er;
  double* __restrict oei = o.ei;
  double* __restrict oom = o.om;
  double* __restrict oomd = o.omd;
  for (int s = 0; s < n; ++s) {
    const int j = Stride > 0 ? s * Stride : s * stride;
    // z = p / r
    const double nr = 1.0 / (rr[j] * rr[j] + ri[j] * ri[j]);
    const double zr = (pr[j] * rr[j] + pi[j] * ri[j]) * nr;
    const double zi = (pi[j] * rr[j] - pr[j] * ri[j]) * nr;
    oer[s] = er[j] * zr - ei[j] * zi;  // e^{i psi}
    oei[s] = er[j] * zi + ei[j] * zr;
    const double qzr = qr[j] * zr - qi[j] * zi;  // q z: lock-in term
    const double qzi = qr[j] * zi + qi[j] * zr;
    const double om = W[j] + qzr;  // psi'
    oom[s] = om;
    oomd[s] = Wd[j] - qzi * om;    // psi''
  }
}

RLG_SIM_CLONES void sample_phase(int n, int stride, const PhaseArrays& a, const SamplePhase& out) {
  if (stride == 1) {
    sample_phase_impl<1>(n, 1, a, out);
  } else {
    sample_phase_impl<0>(n, stride, a, out);
  }
}

template <bool SameT>
[[gnu::always_inline]] inline void readout_impl(int n, const ReadoutParams& params, const ReadoutArrays& arrays,
                                                std::int16_t* __restrict out) {
  const double* __restrict er = arrays.er;
  const double* __restrict ei = arrays.ei;
  const double* __restrict psi1 = arrays.om;   // psi'
  const double* __restrict psi2 = arrays.omd;  // psi''
  const double* __restrict noise1 = arrays.noise1;
  const double* __restrict noise2 = arrays.noise2;
  const ReadoutParams p = params;
  for (int s = 0; s < n; ++s) {
    // (Without fused multiply-adds, -ffp-contract=off, the phase formed
    // apart in sample_phase gives these numbers bit for bit as one loop did.)
    const double er_ = er[s];
    const double ei_ = ei[s];
    const double om = psi1[s];
    const double omd = psi2[s];
    const double h1r = er_ * p.rho_re - ei_ * p.rho_im;  // e^{i psi_H1}
    const double h1i = er_ * p.rho_im + ei_ * p.rho_re;
    const double h2r = h1r * p.quad_re - h1i * p.quad_im;
    const double h2i = h1r * p.quad_im + h1i * p.quad_re;
    double u1r = 0.0;
    double u1i = 0.0;
    lowpass_response(om, omd, p.T1, u1r, u1i);
    double u2r = u1r;
    double u2i = u1i;
    if constexpr (!SameT) lowpass_response(om, omd, p.T2, u2r, u2i);
    const double y1 = h1r * u1i + h1i * u1r;  // Im(h1 u1) = sin(psi_H1), filtered
    const double y2 = h2r * u2r - h2i * u2i;  // Re(h2 u2) = sin(psi_H2), filtered
    const double v1 = p.o1 + p.a1 * y1 + noise1[s];
    const double v2 = p.o2 + p.a2 * y2 + noise2[s];
    double c1 = fastmath::round_nearest(v1 * p.scale);
    double c2 = fastmath::round_nearest(v2 * p.scale);
    c1 = std::min(std::max(c1, p.code_min), p.code_max);
    c2 = std::min(std::max(c2, p.code_min), p.code_max);
    out[2 * s] = static_cast<std::int16_t>(static_cast<int>(c1));
    out[2 * s + 1] = static_cast<std::int16_t>(static_cast<int>(c2));
  }
}

RLG_SIM_CLONES void readout(int n, const ReadoutParams& params, const ReadoutArrays& arrays,
                            std::int16_t* __restrict out) {
  // Specialised for the common case of equal bandwidths.
  if (params.T1 == params.T2) {
    readout_impl<true>(n, params, arrays, out);
  } else {
    readout_impl<false>(n, params, arrays, out);
  }
}

}  // namespace rlg::sim::kernels
