// Integration of the beat equation.
//
// Write psi = Theta + d, where Theta(t) = int W dt is the beat phase the gyro
// would have without lock-in (closed form: input angle plus dither angle,
// times 2 pi K). Then
//     d' = W_L cos(Theta + phi_L + d) = Re(q(t) z),   q = W_L e^{i(Theta + phi_L)},
// with z = e^{i d}. Because |z| = 1,
//     z' = i z d' = (i/2)(q z^2 + conj(q)),
// a Riccati equation. With z = p / r it becomes the *linear* system
//     (p, r)' = M(t) (p, r),   M = [[0, beta], [conj(beta), 0]],  beta = i conj(q)/2,
// whose propagator lies in SU(1,1) and keeps z on the unit circle. The
// nonlinear phase equation is thus advanced exactly by 2x2 matrix products;
// the only approximation is the Magnus step over each grid interval h:
//     Omega = h/2 (M0 + M1) + h^2/12 (M0' - M1') + h^2/12 [M1, M0],
// fourth order (Hermite quadrature of M plus the exact commutator term of a
// linear M), using q and q' = i W q at the grid points, all known exactly.
// exp(Omega) of a traceless 2x2 matrix is cosh(s) I + sinh(s)/s Omega with
// s^2 = -det(Omega) ~ (W_L h)^2 < 1e-7, so short series are exact to 1e-18.
//
// Intrinsic white rate noise enters as an exact rotation of z by a Gaussian
// increment after each pair of grid intervals (additive noise: Euler-Maruyama is exact
// for it).
//
// The grid has `substeps` points per ADC sample; the readout is evaluated at
// the sample points from the state there.
#include "rlg/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#ifdef __linux__
#include <pthread.h>
#endif

#include "kernels.hpp"
#include "rlg/sim/fastmath.hpp"
#include "rlg/sim/units.hpp"

namespace rlg::sim {

namespace {

constexpr int kSamplesPerChunk = 2048;
constexpr std::uint64_t kStreamAdc = 2;
constexpr std::uint64_t kStreamIntrinsic = 3;
constexpr std::uint64_t kStreamInitial = 4;

double wrap_pi(double a) {
  a = std::fmod(a + kPi, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - kPi;
}

struct Cplx {
  double re;
  double im;
};
inline Cplx mul(Cplx a, Cplx b) { return {a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re}; }
inline Cplx conj(Cplx a) { return {a.re, -a.im}; }

/// One fourth-order Magnus step of (p, r)' = M (p, r) over h, from the values
/// q0, q1 and the unperturbed beat rates W0, W1 at the two ends.
/// Returns the propagator [[u, v], [conj(v), conj(u)]].
inline void magnus_step(double h, Cplx q0, Cplx q1, double W0, double W1, Cplx& u, Cplx& v) {
  // beta = i conj(q) / 2 ; beta' = i conj(q') / 2 = W conj(q) / 2
  const Cplx b0{0.5 * q0.im, 0.5 * q0.re};
  const Cplx b1{0.5 * q1.im, 0.5 * q1.re};
  const Cplx d0{0.5 * W0 * q0.re, -0.5 * W0 * q0.im};
  const Cplx d1{0.5 * W1 * q1.re, -0.5 * W1 * q1.im};
  const double h2_12 = h * h / 12.0;
  const Cplx B{0.5 * h * (b0.re + b1.re) + h2_12 * (d0.re - d1.re),
               0.5 * h * (b0.im + b1.im) + h2_12 * (d0.im - d1.im)};
  // [M1, M0] = diag(2i Im(b1 conj(b0)), -2i Im(b1 conj(b0)))
  const double alpha = 2.0 * h2_12 * (b1.im * b0.re - b1.re * b0.im);
  const double s2 = B.re * B.re + B.im * B.im - alpha * alpha;
  const double C = 1.0 + s2 * (0.5 + s2 / 24.0);
  const double S = 1.0 + s2 * (1.0 / 6.0 + s2 / 120.0);
  u = {C, S * alpha};
  v = {S * B.re, S * B.im};
}

/// e^{i eta} for |eta| < 1e-2 (error < 1e-17).
inline Cplx small_rotation(double eta) {
  const double e2 = eta * eta;
  return {1.0 - e2 * (0.5 - e2 / 24.0), eta * (1.0 - e2 / 6.0)};
}

}  // namespace

/// What the readout of one chunk needs from its integration: the samples'
/// beat phase (e^{i psi}, psi', psi'': 32 bytes a sample, where the grid
/// arrays it is formed from are 80 and more, and would go from one core's
/// cache to the other's and back), and (with a phase probe) the probe's
/// phases. A pipelined simulator integrates the next chunks while the caller
/// reads this one out.
struct ReadoutInput {
  std::vector<double> er, ei, om, omd;  ///< the samples' e^{i psi}, psi', psi'' (kernels::sample_phase)
  std::vector<double> out_phase;
  /// The intrinsic noise's standard normal draws for the chunk integrated
  /// into this slot (one per pair of grid intervals), drawn in chunk order
  /// ahead of the integration: pipelined, by the reading thread as it frees
  /// the slot, which takes that work off the integration's thread.
  std::vector<double> intrinsic_draws;
  std::int64_t crossings = 0;  ///< the simulator's crossing count once this chunk was integrated
  // The truth events of this chunk, pipelined: the integration runs ahead of
  // the samples, so its events wait here and go to the sink in the caller's
  // thread when the chunk is read out (in sample order, never ahead of the
  // samples a caller has: an interrupted run's truth ends with its samples).
  struct TruthEvent {
    bool is_period = false;
    CrossingTruth crossing{};
    PeriodTruth period{};
  };
  std::vector<TruthEvent> truth;
};

struct Simulator::Impl {
  Scenario sc;
  Derived d;
  DitherModel dither;
  InputModel input;

  double fs;
  int m;         // grid points per sample
  double dt;     // grid spacing, s
  int G;         // grid intervals per chunk
  std::int64_t total_samples;
  double twopiK;

  // Readout constants.
  Cplx rho{};        // e^{i(phi_L0 + beta)}: readout phase relative to psi
  Cplx quad{};       // e^{i eps}: quadrature error of channel 2
  double T1, T2;     // photodiode/amplifier time constants, s
  double adc_scale;  // codes per volt
  int code_min, code_max;

  // Integration state at the chunk start (grid index g0).
  std::int64_t g0 = 0;
  Cplx z_ref{1.0, 0.0};
  double delta_ref = 0.0;
  double psi_initial = 0.0;
  long double turns_initial = 0.0L;

  // Per-chunk arrays (G + 1 grid points).
  std::vector<double> theta;   // Theta (rad), reduced by 2 pi turns_in
  std::vector<double> dangle;  // dither angle theta_d (rad)
  std::vector<double> W, Wd;   // unperturbed beat rate and its derivative
  std::vector<double> er, ei;  // e^{i Theta}
  std::vector<double> qr, qi;  // q = W_L e^{i(Theta + phi_L)}
  std::vector<double> pr, pi, rr, ri;  // linear state (p, r)
  std::vector<double> ur, ui, vr, vi;  // propagators per interval
  std::vector<double> u2r, u2i, v2r, v2i;  // propagators per pair of intervals
  std::vector<double> noise1, noise2;  // ADC input noise of the chunk's samples, V
  std::int64_t k_base = 0;             // dither half-cycle index offset of the chunk
  double y0 = 0.0;                     // 2u - k_base at the chunk start
  double dy = 0.0;                     // increment of y per grid interval
  struct Event {
    int j;
    int kind;  // 0 crossing, 1 rate peak, 2 period end
  };
  std::vector<Event> events;
  std::vector<double> cp_delta;  // unwrapped d at every kCheck-th grid point
  std::vector<Cplx> cp_z;        // e^{i d} there
  long double turns_in = 0.0L;         // input phase turns removed in this chunk

  // Output buffer of one chunk.
  std::vector<std::int16_t> out;
  std::vector<double> out_phase;
  std::size_t out_pos = 0;
  std::size_t out_len = 0;
  std::int64_t samples_emitted = 0;   // handed to the caller
  std::int64_t samples_made = 0;      // produced into `out`
  std::span<double> probe;
  std::size_t probe_pos = 0;

  Xoshiro256pp rng_adc;
  Xoshiro256pp rng_intrinsic;
  NormalZiggurat normal;      ///< the integration's (intrinsic noise)
  NormalZiggurat normal_adc;  ///< the readout's (stateless but for its tables: the two give the same numbers)
  double sigma_pair;  // intrinsic noise, rad of beat phase per pair of grid intervals
  std::vector<double> noise_cum;     // intrinsic noise phase since the chunk's start at each grid point, rad
  long double noise_chunk = 0.0L;    // intrinsic noise phase at the chunk's start, rad
  long double period_noise_prev = 0.0L;

  // Truth bookkeeping (the integration's side).
  TruthSink* sink = nullptr;
  std::int64_t integrated_crossings = 0;
  SimulatorStats stats;
  std::optional<CrossingTruth> pending;
  bool corr_valid = false;
  double delta_corr_prev = 0.0;
  std::int64_t period_samples;
  long double period_psi_prev = 0.0L;
  double period_dither_prev = 0.0;
  long double period_input_prev = 0.0L;
  std::int64_t period_index = 0;

  // Pipelining (SimulatorOptions::pipelined): a worker integrates the chunks
  // ahead while the caller reads them out, through a ring of kSlots slots (a
  // deep ring, so that neither side waits, and pays a wake-up, per chunk).
  static constexpr std::size_t kSlots = 8;
  bool pipelined = false;
  ReadoutInput slots[kSlots];

  std::uint64_t chunks_integrated = 0, chunks_read = 0, chunks_requested = 0;
  bool stop_worker = false;
  std::mutex mu;
  std::condition_variable cv;
  std::thread worker;
  ReadoutInput single;  ///< the one slot of the sequential mode

  explicit Impl(const Scenario& s)
      : sc(s),
        d(derive(s)),
        dither(s, d.dither_amplitude_rad),
        input(s, d),
        fs(s.sample_rate_hz),
        m(s.integrator_substeps),
        dt(1.0 / (s.sample_rate_hz * s.integrator_substeps)),
        G(kSamplesPerChunk * s.integrator_substeps),
        total_samples(std::llround(s.duration_s * s.sample_rate_hz)),
        twopiK(kTwoPi * d.scale_factor_fringes_per_rad),
        rng_adc(s.seed, kStreamAdc),
        rng_intrinsic(s.seed, kStreamIntrinsic),
        period_samples(std::llround(s.truth_period_s * s.sample_rate_hz)) {
    const auto n = static_cast<std::size_t>(G + 1);
    for (auto* v : {&theta, &dangle, &W, &Wd, &er, &ei, &qr, &qi, &pr, &pi, &rr, &ri, &noise_cum}) v->resize(n);
    for (ReadoutInput* in : {&single}) {
      for (auto* v : {&in->er, &in->ei, &in->om, &in->omd}) v->resize(kSamplesPerChunk);
      in->out_phase.resize(kSamplesPerChunk);
    }
    for (auto* v : {&ur, &ui, &vr, &vi}) v->resize(n - 1);
    for (auto* v : {&u2r, &u2i, &v2r, &v2i}) v->resize(n / 2);
    noise1.resize(kSamplesPerChunk);
    noise2.resize(kSamplesPerChunk);
    events.reserve(64);
    out.resize(2 * kSamplesPerChunk);
    out_phase.resize(kSamplesPerChunk);

    const double beta_readout = (s.lockin_phase_deg + s.offset_angle_deg) * kRadPerDeg;
    rho = {std::cos(beta_readout), std::sin(beta_readout)};
    const double eps = s.quadrature_error_deg * kRadPerDeg;
    quad = {std::cos(eps), std::sin(eps)};
    T1 = s.ch1.bandwidth_hz > 0 ? 1.0 / (kTwoPi * s.ch1.bandwidth_hz) : 0.0;
    T2 = s.ch2.bandwidth_hz > 0 ? 1.0 / (kTwoPi * s.ch2.bandwidth_hz) : 0.0;
    adc_scale = std::ldexp(1.0, s.adc_bits - 1) / s.adc_full_scale_v;
    code_max = (1 << (s.adc_bits - 1)) - 1;
    code_min = -(1 << (s.adc_bits - 1));
    sigma_pair = d.intrinsic_beat_rad_per_rt_s * std::sqrt(2.0 * dt);

    if (s.initial_phase_deg) {
      psi_initial = *s.initial_phase_deg * kRadPerDeg;
    } else {
      Xoshiro256pp r(s.seed, kStreamInitial);
      psi_initial = (2.0 * r.uniform() - 1.0) * kPi;
    }
    // d(0) = psi(0) - Theta(0); Theta(0) = 2 pi K theta_d(0) (input angle is 0 at t = 0).
    const DitherState d0 = dither.at_time(0.0);
    delta_ref = psi_initial - twopiK * d0.angle_rad;
    const auto sc0 = fastmath::sincos(delta_ref);
    z_ref = {sc0.cos, sc0.sin};
    period_psi_prev = psi_initial;
    period_dither_prev = d0.angle_rad;
    period_input_prev = 0.0L;
  }

  double lockin_at(double t) const {
    return d.lockin_beat_rad_per_s * (1.0 + sc.lockin_drift_percent / 100.0 * t / sc.duration_s);
  }
  double lockin_phase_at(double t) const {
    return (sc.lockin_phase_deg + sc.lockin_phase_drift_deg * t / sc.duration_s) * kRadPerDeg;
  }

  /// Unperturbed beat phase (reduced by 2 pi turns_in), rate and acceleration
  /// at an arbitrary time t, and the dither angle; for single instants.
  void unperturbed_at(double t, double& th, double& w, double& wd, double& ang) {
    const DitherState ds = dither.at_time(t);
    const long double in_phase = static_cast<long double>(twopiK) * input.angle_rad(t);
    th = static_cast<double>(in_phase - static_cast<long double>(kTwoPi) * turns_in) + twopiK * ds.angle_rad;
    w = twopiK * (input.rate_rad_per_s(t) + ds.rate_rad_per_s);
    wd = twopiK * (input.rate_slope_rad_per_s2(t) + ds.accel_rad_per_s2);
    ang = ds.angle_rad;
  }

  void evaluate_grid() {
    const double t0 = static_cast<double>(g0) * dt;
    // Input phase: remove whole turns so Theta stays small for sincos.
    const long double in0 = static_cast<long double>(twopiK) * input.angle_rad(static_cast<long double>(g0) * dt);
    turns_in = std::floor(in0 / static_cast<long double>(kTwoPi));
    const double in_rem = static_cast<double>(in0 - static_cast<long double>(kTwoPi) * turns_in);
    const bool const_input = input.is_constant();
    const double w_in = twopiK * input.constant_rate_rad_per_s();

    // Dither phase: y = 2u - k_base (u in cycles), x = pi (y - round(y)).
    const long double u0 = dither.cycles_at(g0, dt);
    const long double kb = std::floor(2.0L * u0);
    k_base = static_cast<std::int64_t>(kb);
    y0 = static_cast<double>(2.0L * u0 - kb);
    dy = 2.0 * dither.frequency_hz() * dt;

    const double tmid = t0 + 0.5 * G * dt;
    const double wl = lockin_at(tmid);
    const double pl = lockin_phase_at(tmid);

    kernels::GridParams gp{};
    gp.y0 = y0;
    gp.dy = dy;
    gp.w_d = dither.omega_rad_per_s();
    gp.twopiK = twopiK;
    gp.in_rem = const_input ? in_rem : 0.0;
    gp.w_in_dt = const_input ? w_in * dt : 0.0;
    gp.w_in = const_input ? w_in : 0.0;
    gp.rd_in = 0.0;
    gp.c_re = wl * std::cos(pl);
    gp.c_im = wl * std::sin(pl);
    const kernels::GridOut go{theta.data(), dangle.data(), W.data(), Wd.data(),
                              er.data(), ei.data(), qr.data(), qi.data()};
    // One kernel call per half cycle (between turnarounds the amplitudes are fixed).
    int j = 0;
    while (j <= G) {
      const double kr = fastmath::round_nearest(y0 + dy * j);
      int j_end = static_cast<int>(std::ceil((kr + 0.5 - y0) / dy));
      j_end = std::clamp(j_end, j + 1, G + 1);
      while (j_end <= G && fastmath::round_nearest(y0 + dy * j_end) == kr) ++j_end;
      while (j_end - 1 > j && fastmath::round_nearest(y0 + dy * (j_end - 1)) != kr) --j_end;
      const auto k = k_base + static_cast<std::int64_t>(kr);
      gp.kr = kr;
      gp.a_prev = dither.amplitude(k - 1);
      gp.a_next = dither.amplitude(k);
      gp.sign = (k & 1) ? -1.0 : 1.0;
      if (sc.noise_model == NoiseInjectionModel::AngleEnvelope) {
        kernels::grid_angle_envelope(gp, j, j_end, go);
      } else {
        kernels::grid_rate_envelope(gp, j, j_end, go);
      }
      j = j_end;
    }
    if (!const_input) add_profile_input(gp.c_re, gp.c_im);
  }

  /// Rate-profile input: add the input phase and rate point by point.
  void add_profile_input(double c_re, double c_im) {
    for (int j = 0; j <= G; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      const long double t = static_cast<long double>(g0 + j) * dt;
      const double th_in = static_cast<double>(static_cast<long double>(twopiK) * input.angle_rad(t) -
                                               static_cast<long double>(kTwoPi) * turns_in);
      theta[uj] += th_in;
      W[uj] += twopiK * input.rate_rad_per_s(static_cast<double>(t));
      Wd[uj] += twopiK * input.rate_slope_rad_per_s2(static_cast<double>(t));
      const auto e = fastmath::sincos(theta[uj]);
      er[uj] = e.cos;
      ei[uj] = e.sin;
      qr[uj] = c_re * e.cos - c_im * e.sin;
      qi[uj] = c_re * e.sin + c_im * e.cos;
    }
  }

  /// The next chunk's intrinsic noise draws, in chunk order (none without intrinsic noise).
  void draw_intrinsic(std::vector<double>& draws) {
    if (!(sigma_pair > 0.0)) return;
    draws.resize(static_cast<std::size_t>(G / 2));
    for (double& v : draws) v = normal(rng_intrinsic);
  }

  void integrate_grid(const std::vector<double>& draws) {
    // Propagators of every interval (vectorised), then products of pairs, so
    // the one sequential recurrence takes a step of two grid intervals; the
    // odd points follow from the even ones (vectorised again).
    kernels::magnus(G, dt, qr.data(), qi.data(), W.data(), ur.data(), ui.data(), vr.data(), vi.data());
    const int pairs = G / 2;
    kernels::pair_products(pairs, ur.data(), ui.data(), vr.data(), vi.data(), u2r.data(), u2i.data(), v2r.data(),
                           v2i.data());
    Cplx p = z_ref;
    Cplx r{1.0, 0.0};
    pr[0] = p.re;
    pi[0] = p.im;
    rr[0] = r.re;
    ri[0] = r.im;
    const bool noisy = sigma_pair > 0.0;
    double noise = 0.0;  // the rotations so far in this chunk (the truth's intrinsic_fringes)
    noise_cum[0] = 0.0;
    for (int k = 0; k < pairs; ++k) {
      const auto a = static_cast<std::size_t>(k);
      const Cplx u{u2r[a], u2i[a]};
      const Cplx v{v2r[a], v2i[a]};
      const Cplx pn = {(u.re * p.re - u.im * p.im) + (v.re * r.re - v.im * r.im),
                       (u.re * p.im + u.im * p.re) + (v.re * r.im + v.im * r.re)};
      const Cplx rn = {(v.re * p.re + v.im * p.im) + (u.re * r.re + u.im * r.im),
                       (v.re * p.im - v.im * p.re) + (u.re * r.im - u.im * r.re)};
      p = pn;
      r = rn;
      // White rate noise: an exact rotation of z by the increment of the
      // two intervals (variance 2 sigma^2 per pair).
      const auto e = 2 * a + 2;
      if (noisy) {
        const double step = sigma_pair * draws[a];
        p = mul(p, small_rotation(step));
        noise += step;
      }
      noise_cum[e - 1] = noise_cum[e - 2];  // the odd point follows from the even one before it
      noise_cum[e] = noise;
      pr[e] = p.re;
      pi[e] = p.im;
      rr[e] = r.re;
      ri[e] = r.im;
    }
    kernels::odd_points(pairs, ur.data(), ui.data(), vr.data(), vi.data(), pr.data(), pi.data(), rr.data(),
                        ri.data());
  }

  Cplx z_at(std::size_t j) const {
    const double n = rr[j] * rr[j] + ri[j] * ri[j];
    return {(pr[j] * rr[j] + pi[j] * ri[j]) / n, (pi[j] * rr[j] - pr[j] * ri[j]) / n};
  }
  /// Unwrap d along the chunk: checkpoints every kCheck grid points, between
  /// which d moves by less than kCheck * W_L dt <= 0.64 rad (the scenario
  /// check bounds W_L dt by 0.02), so each step is unambiguous.
  static constexpr int kCheck = 32;
  void unwrap_checkpoints() {
    const int n = G / kCheck;
    cp_delta.resize(static_cast<std::size_t>(n + 1));
    cp_z.resize(static_cast<std::size_t>(n + 1));
    cp_delta[0] = delta_ref;
    cp_z[0] = z_ref;
    for (int c = 1; c <= n; ++c) {
      const auto uc = static_cast<std::size_t>(c);
      Cplx z = z_at(uc * kCheck);
      const double nz = std::sqrt(z.re * z.re + z.im * z.im);
      z = {z.re / nz, z.im / nz};
      const Cplx w = mul(z, conj(cp_z[uc - 1]));
      cp_delta[uc] = cp_delta[uc - 1] + std::atan2(w.im, w.re);
      cp_z[uc] = z;
    }
  }
  /// Unwrapped d at grid point j of this chunk.
  double delta_at(std::size_t j) const {
    const std::size_t c = j / kCheck;
    const Cplx w = mul(z_at(j), conj(cp_z[c]));
    return cp_delta[c] + std::atan2(w.im, w.re);
  }

  ReadoutInput* truth_slot = nullptr;  ///< pipelined: where the chunk being integrated keeps its truth events

  void emit_crossing(CrossingTruth c) {
    ++integrated_crossings;
    if (truth_slot != nullptr) truth_slot->truth.push_back({.is_period = false, .crossing = c, .period = {}});
    else if (sink) sink->on_crossing(c);
  }

  void on_crossing(std::size_t j1) {
    // Zero of W in (t_{j1-1}, t_{j1}]: Newton on the closed form from the secant.
    const std::size_t j0 = j1 - 1;
    const double ta = static_cast<double>(g0 + static_cast<std::int64_t>(j0)) * dt;
    double tc = ta + dt * W[j0] / (W[j0] - W[j1]);
    double th = 0.0;
    double w = 0.0;
    double wd = 0.0;
    double ang = 0.0;
    for (int it = 0; it < 4; ++it) {
      unperturbed_at(tc, th, w, wd, ang);
      if (wd == 0.0) break;
      tc = std::clamp(tc - w / wd, ta, ta + dt);
    }
    unperturbed_at(tc, th, w, wd, ang);
    // Propagate the state from grid j0 to tc with one partial Magnus step.
    const double pl = lockin_phase_at(tc);
    const double wl = lockin_at(tc);
    const auto e = fastmath::sincos(th);
    const Cplx ec{e.cos, e.sin};
    const Cplx c{wl * std::cos(pl), wl * std::sin(pl)};
    const Cplx qc = mul(c, ec);
    Cplx u{};
    Cplx v{};
    magnus_step(tc - ta, {qr[j0], qi[j0]}, qc, W[j0], w, u, v);
    const Cplx p0{pr[j0], pi[j0]};
    const Cplx r0{rr[j0], ri[j0]};
    const Cplx p1 = {mul(u, p0).re + mul(v, r0).re, mul(u, p0).im + mul(v, r0).im};
    const Cplx r1 = {mul(conj(v), p0).re + mul(conj(u), r0).re, mul(conj(v), p0).im + mul(conj(u), r0).im};
    const double n = r1.re * r1.re + r1.im * r1.im;
    const Cplx z{(p1.re * r1.re + p1.im * r1.im) / n, (p1.im * r1.re - p1.re * r1.im) / n};
    const Cplx lock = mul(mul(ec, z), Cplx{std::cos(pl), std::sin(pl)});
    const Cplx h1 = mul(mul(ec, z), rho);
    const Cplx h2 = mul(h1, quad);
    CrossingTruth ct{};
    ct.time_s = tc;
    ct.direction = wd > 0 ? +1 : -1;
    ct.psi_lock_rad = std::atan2(lock.im, lock.re);
    ct.psi_dd_rad_per_s2 = wd;
    ct.psi_h1_rad = std::atan2(h1.im, h1.re);
    ct.psi_h2_rad = wrap_pi(std::atan2(h2.im, h2.re) + 0.5 * kPi);
    ct.lockin_rad_per_s = wl;
    ct.error_rad = std::numeric_limits<double>::quiet_NaN();
    if (pending) {
      // Two crossings with no rate peak between them (dither too small):
      // the first one's error cannot be separated.
      pending->index = integrated_crossings;
      emit_crossing(*pending);
      corr_valid = false;
    }
    pending = ct;
  }

  void on_rate_peak(std::size_t j) {
    if (std::fabs(W[j]) < 100.0 * d.lockin_beat_rad_per_s + 1.0) {
      corr_valid = false;  // no dither to speak of: the ripple formula does not hold
      return;
    }
    const Cplx z = z_at(j);
    const Cplx qz = mul({qr[j], qi[j]}, z);
    // d = const + W_L sin(psi + phi_L) / W away from the crossings: remove that ripple.
    const double corr = delta_at(j) - qz.im / W[j];
    if (pending) {
      if (corr_valid) pending->error_rad = corr - delta_corr_prev;
      pending->index = integrated_crossings;
      emit_crossing(*pending);
      pending.reset();
    }
    delta_corr_prev = corr;
    corr_valid = true;
  }

  void on_period_end(std::size_t j) {
    const long double psi = static_cast<long double>(kTwoPi) * turns_in + theta[j] + delta_at(j);
    const long double tin = static_cast<long double>(g0 + static_cast<std::int64_t>(j)) * dt;
    const long double in_angle = input.angle_rad(tin);
    const double K = d.scale_factor_fringes_per_rad;
    PeriodTruth pt{};
    pt.index = period_index++;
    pt.t_end_s = static_cast<double>(tin);
    pt.raw_fringes = static_cast<double>((psi - period_psi_prev) / static_cast<long double>(kTwoPi));
    pt.dither_free_fringes = pt.raw_fringes - K * (dangle[j] - period_dither_prev);
    pt.input_fringes = static_cast<double>(static_cast<long double>(K) * (in_angle - period_input_prev));
    pt.dither_angle_end_arcsec = dangle[j] / kRadPerArcsec;
    const long double noise = noise_chunk + static_cast<long double>(noise_cum[j]);
    pt.intrinsic_fringes = static_cast<double>((noise - period_noise_prev) / static_cast<long double>(kTwoPi));
    period_noise_prev = noise;
    period_psi_prev = psi;
    period_dither_prev = dangle[j];
    period_input_prev = in_angle;
    if (truth_slot != nullptr) truth_slot->truth.push_back({.is_period = true, .crossing = {}, .period = pt});
    else if (sink) sink->on_period(pt);
  }

  void scan_events() {
    const std::int64_t s0 = g0 / m;  // sample index at chunk start
    // Events in grid order; within one interval (j-1, j]: crossing, rate peak, period end.
    events.clear();
    // Sign changes of W: count per block (a loop that vectorises), scan only
    // the blocks that have one.
    constexpr int kScan = 256;
    for (int b = 1; b <= G; b += kScan) {
      const int e = std::min(G + 1, b + kScan);
      int changes = 0;
      for (int jj = b; jj < e; ++jj) {
        changes += static_cast<int>(W[static_cast<std::size_t>(jj - 1)] < 0.0) ^
                   static_cast<int>(W[static_cast<std::size_t>(jj)] < 0.0);
      }
      if (changes == 0) continue;
      for (int jj = b; jj < e; ++jj) {
        const auto j = static_cast<std::size_t>(jj);
        if ((W[j - 1] < 0.0) != (W[j] < 0.0)) events.push_back({jj, 0});
      }
    }
    // Rate peaks: y crosses an integer n (x changes sign from - to +).
    const double y_first = y0 + dy * 0.0;
    const double y_last = y0 + dy * G;
    for (double n = std::floor(y_first) + 1.0; n <= y_last; n += 1.0) {
      int jj = static_cast<int>(std::ceil((n - y0) / dy));
      while (jj > 1 && y0 + dy * (jj - 1) >= n) --jj;
      while (jj <= G && y0 + dy * jj < n) ++jj;
      if (jj >= 1 && jj <= G) events.push_back({jj, 1});
    }
    // Period ends at sample multiples of period_samples.
    for (std::int64_t sample = (s0 / period_samples + 1) * period_samples; sample <= s0 + kSamplesPerChunk;
         sample += period_samples) {
      if (sample <= total_samples) events.push_back({static_cast<int>((sample - s0) * m), 2});
    }
    std::sort(events.begin(), events.end(),
              [](const Event& a, const Event& b) { return a.j != b.j ? a.j < b.j : a.kind < b.kind; });
    for (const auto& e : events) {
      const auto j = static_cast<std::size_t>(e.j);
      if (e.kind == 0) on_crossing(j);
      else if (e.kind == 1) on_rate_peak(j);
      else on_period_end(j);
    }
  }

  /// The probe's phases of this chunk's samples (integration data: theta,
  /// the unwrapped d), into the slot handed to the readout.
  void probe_phases(std::vector<double>& phase) const {
    for (int s = 0; s < kSamplesPerChunk; ++s) {
      const auto j = static_cast<std::size_t>(s * m);
      phase[static_cast<std::size_t>(s)] = static_cast<double>(
          static_cast<long double>(kTwoPi) * (turns_in - turns_initial) + theta[j] + delta_at(j) - psi_initial);
    }
  }

  /// The photodiodes and the ADC for one integrated chunk (the readout's own
  /// random stream: the same numbers in the same order however the chunks
  /// were integrated).
  void readout(const ReadoutInput& in) {
    for (int s = 0; s < kSamplesPerChunk; ++s) {
      noise1[static_cast<std::size_t>(s)] = sc.ch1.noise_v_rms * normal_adc(rng_adc);
      noise2[static_cast<std::size_t>(s)] = sc.ch2.noise_v_rms * normal_adc(rng_adc);
    }
    kernels::ReadoutParams rp{};
    rp.rho_re = rho.re;
    rp.rho_im = rho.im;
    rp.quad_re = quad.re;
    rp.quad_im = quad.im;
    rp.T1 = T1;
    rp.T2 = T2;
    rp.a1 = sc.ch1.amplitude_v;
    rp.a2 = sc.ch2.amplitude_v;
    rp.o1 = sc.ch1.offset_v;
    rp.o2 = sc.ch2.offset_v;
    rp.scale = adc_scale;
    rp.code_min = code_min;
    rp.code_max = code_max;
    const kernels::ReadoutArrays arrays{in.er.data(), in.ei.data(), in.om.data(), in.omd.data(), noise1.data(),
                                        noise2.data()};
    kernels::readout(kSamplesPerChunk, rp, arrays, out.data());
    if (!probe.empty()) std::copy(in.out_phase.begin(), in.out_phase.end(), out_phase.begin());
    stats.crossings = in.crossings;
  }

  /// Integrate the next chunk and hand its readout input over to `in`.
  void integrate_chunk(ReadoutInput& in) {
    truth_slot = pipelined ? &in : nullptr;
    in.truth.clear();
    if (!pipelined) draw_intrinsic(in.intrinsic_draws);
    evaluate_grid();
    integrate_grid(in.intrinsic_draws);
    unwrap_checkpoints();
    // A run that starts exactly on a rate peak counts it, so the first
    // crossing's error is known.
    if (g0 == 0 && y0 == 0.0) on_rate_peak(0);
    scan_events();
    if (!probe.empty()) probe_phases(in.out_phase);
    // The readout's input: the samples' beat phase, formed here from the
    // grid arrays (which stay with the integration, in its cache).
    kernels::sample_phase(kSamplesPerChunk, m,
                          kernels::PhaseArrays{er.data(), ei.data(), qr.data(), qi.data(), W.data(), Wd.data(),
                                               pr.data(), pi.data(), rr.data(), ri.data()},
                          kernels::SamplePhase{in.er.data(), in.ei.data(), in.om.data(), in.omd.data()});
    in.crossings = integrated_crossings;
    // Advance: the state at grid G becomes the next reference, renormalised.
    delta_ref = cp_delta.back();
    z_ref = cp_z.back();
    noise_chunk += static_cast<long double>(noise_cum[static_cast<std::size_t>(G)]);
    g0 += G;
  }

  // The ring's hand-over, with hysteresis: a side that has to wait sleeps
  // until half the ring is there for it (or the other side cannot give more),
  // and is woken only then, so the two threads do not take turns chunk by
  // chunk.
  std::uint64_t ready_chunks() const { return chunks_integrated - chunks_read; }
  bool worker_waits_for_request = false;  ///< integrated everything within the duration; the next chunk on request
  bool worker_sleeping = false, caller_sleeping = false;
  static constexpr std::uint64_t kHalf = kSlots / 2;

  void worker_loop() {
    for (std::uint64_t k = 0;; ++k) {
      // Ahead of the caller only within the run's duration: a chunk that
      // starts after the last sample is integrated when the caller asks for
      // it, as the plain simulator does, so the truth events (emitted while
      // integrating) are the same whatever the timing of the two threads.
      const bool within = static_cast<std::int64_t>(k) * kSamplesPerChunk < total_samples;
      {
        std::unique_lock<std::mutex> lock(mu);
        const auto may_go = [&] { return stop_worker || (ready_chunks() < kSlots && (within || chunks_requested > k)); };
        if (!may_go()) {
          worker_waits_for_request = !within;
          worker_sleeping = true;
          if (caller_sleeping) cv.notify_all();  // the caller waits for half a ring that will not come
          cv.wait(lock, [&] {
            return stop_worker || (within ? ready_chunks() <= kHalf : chunks_requested > k && ready_chunks() < kSlots);
          });
          worker_sleeping = false;
          worker_waits_for_request = false;
        }
        if (stop_worker) return;
      }
      ReadoutInput& in = slots[k % kSlots];
      if (in.er.empty()) {  // first use of the slot
        for (auto* v : {&in.er, &in.ei, &in.om, &in.omd}) v->resize(kSamplesPerChunk);
      }
      integrate_chunk(in);
      bool wake = false;
      {
        std::lock_guard<std::mutex> lock(mu);
        ++chunks_integrated;
        wake = caller_sleeping && (ready_chunks() >= kHalf || !within);
      }
      if (wake) cv.notify_all();
    }
  }

  void make_chunk() {
    if (!pipelined) {
      integrate_chunk(single);
      readout(single);
    } else {
      if (!worker.joinable()) {
        // The first ring's intrinsic noise, drawn before the worker starts;
        // each later chunk's by this thread as it frees the chunk's slot.
        for (auto& slot : slots) draw_intrinsic(slot.intrinsic_draws);
        worker = std::thread([this] {
#ifdef __linux__
          pthread_setname_np(pthread_self(), "sim-integrate");  // seen by top -H and tests/bench/thread_split.py
#endif
          worker_loop();
        });
      }
      {
        std::unique_lock<std::mutex> lock(mu);
        ++chunks_requested;
        if (ready_chunks() == 0) {
          caller_sleeping = true;
          if (worker_sleeping) cv.notify_all();  // a worker waiting for this request, or for room
          cv.wait(lock, [&] { return ready_chunks() >= kHalf || (ready_chunks() > 0 && (worker_sleeping || worker_waits_for_request)); });
          caller_sleeping = false;
        }
      }
      ReadoutInput& in = slots[chunks_read % kSlots];
      readout(in);
      // The chunk's truth events, in the order the plain simulator gives them.
      if (sink) {
        for (const auto& e : in.truth) {
          if (e.is_period) sink->on_period(e.period);
          else sink->on_crossing(e.crossing);
        }
      }
      in.truth.clear();
      draw_intrinsic(in.intrinsic_draws);  // for the chunk kSlots on, which the worker integrates into this slot
      bool wake = false;
      {
        std::lock_guard<std::mutex> lock(mu);
        ++chunks_read;
        wake = worker_sleeping && (ready_chunks() <= kHalf || worker_waits_for_request);
      }
      if (wake) cv.notify_all();
    }
    out_pos = 0;
    out_len = static_cast<std::size_t>(kSamplesPerChunk);
    samples_made += kSamplesPerChunk;
  }

  ~Impl() {
    if (worker.joinable()) {
      {
        std::lock_guard<std::mutex> lock(mu);
        stop_worker = true;
      }
      cv.notify_all();
      worker.join();
    }
  }
};

Simulator::Simulator(const Scenario& scenario, SimulatorOptions options) : impl_(std::make_unique<Impl>(scenario)) {
  impl_->pipelined = options.pipelined;
}
Simulator::~Simulator() = default;

void Simulator::generate(std::span<std::int16_t> interleaved) {
  Impl& s = *impl_;
  std::size_t pairs = interleaved.size() / 2;
  std::size_t pos = 0;
  while (pairs > 0) {
    if (s.out_pos == s.out_len) s.make_chunk();
    const std::size_t n = std::min(pairs, s.out_len - s.out_pos);
    std::copy_n(s.out.begin() + static_cast<std::ptrdiff_t>(2 * s.out_pos), 2 * n,
                interleaved.begin() + static_cast<std::ptrdiff_t>(2 * pos));
    // Codes at either rail count as clipped (the ADC cannot tell them apart).
    std::int64_t clipped = 0;
    for (std::size_t i = 2 * pos; i < 2 * (pos + n); ++i) {
      clipped += static_cast<int>(interleaved[i] == s.code_max) | static_cast<int>(interleaved[i] == s.code_min);
    }
    s.stats.clipped_samples += clipped;
    if (!s.probe.empty()) {
      const std::size_t np = std::min(n, s.probe.size() - s.probe_pos);
      std::copy_n(s.out_phase.begin() + static_cast<std::ptrdiff_t>(s.out_pos), np,
                  s.probe.begin() + static_cast<std::ptrdiff_t>(s.probe_pos));
      s.probe_pos += np;
    }
    s.out_pos += n;
    pos += n;
    pairs -= n;
    s.samples_emitted += static_cast<std::int64_t>(n);
  }
  s.stats.samples = s.samples_emitted;
}

void Simulator::set_phase_probe(std::span<double> psi_rad) {
  if (impl_->pipelined && !psi_rad.empty()) {
    throw std::logic_error("Simulator::set_phase_probe: not with SimulatorOptions::pipelined (the probe needs the integration's data)");
  }
  impl_->probe = psi_rad;
  impl_->probe_pos = 0;
}
void Simulator::set_truth_sink(TruthSink* sink) { impl_->sink = sink; }
const Scenario& Simulator::scenario() const { return impl_->sc; }
const Derived& Simulator::derived() const { return impl_->d; }
SimulatorStats Simulator::stats() const { return impl_->stats; }
std::int64_t Simulator::total_samples() const { return impl_->total_samples; }
double Simulator::unperturbed_beat_rate(double t_s) {
  double th = 0.0;
  double w = 0.0;
  double wd = 0.0;
  double ang = 0.0;
  impl_->unperturbed_at(t_s, th, w, wd, ang);
  return w;
}
double Simulator::lockin_rad_per_s(double t_s) const { return impl_->lockin_at(t_s); }
double Simulator::lockin_phase_rad(double t_s) const { return impl_->lockin_phase_at(t_s); }
double Simulator::initial_phase_rad() const { return impl_->psi_initial; }

}  // namespace rlg::sim
