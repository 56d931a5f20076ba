// fw_turnaround_study: the measuring instrument of issue 11, item 1.
//
// Runs the firmware on the simulator (host-in-the-loop, as fw_sim_harness.hpp
// does) and measures, against the simulator's truth:
//
//   - G's error per record at 1 record/s: the firmware's G = X - a Y - b Z
//     minus the truth's R = X_true - a Y_true - b Z_true, count rms, where
//       X_true  = the truth period's case-angle increment (4 x dither_free_fringes),
//       Y_true  = sum over the truth crossings in the period of the eq. 5 P1 term
//                 built from the truth's psi'' and psi_H1 at the zero-rate
//                 instant (S = sqrt(2 pi / |psi''|) fs samples; direction -1,
//                 a phase maximum, the paper's "+": P1 = S sin H1, P2 = S cos H1;
//                 direction +1: P1 = S cos H1, P2 = -S sin H1),
//       Z_true  = the same for P2,
//     and a, b the true ones, a = W_L sin(beta + pi/4), b = W_L cos(beta + pi/4)
//     in counts per sample unit (divided by fs and by pi/2 rad per count),
//     given to the firmware as its calibration (a_q40, b_q40) so that G is the
//     firmware's own g_q24 and R uses exactly the same a, b. a P1 + b P2 of the
//     truth is then W_L S cos(psi_lock + direction pi/4): the stationary-phase
//     error of each crossing (README "Sign convention"); cos H1 stands for
//     sin H2 because the firmware's front end removes the quadrature error
//     eps (sin psi_H2 of the truth would put eps into the reference). The
//     program checks this by regressing the truth's error_rad on the truth P
//     terms (printed: the fitted a, b against the formula's).
//     R is input plus intrinsic noise: the case angle less the lock-in
//     errors. G - R holds what the firmware's estimates get wrong; the
//     interpolation share of each crossing's step is in X and in a Y + b Z
//     alike and cancels.
//     R also holds, at each record end, the lock-in phase of the nearest
//     crossing that is not a whole step: inside its Fresnel zone the partial
//     step, beyond it the ripple W_L sin(psi)/W (about 7e-4 count rms per
//     instant at 109 deg/h). The firmware's G, interpolated between
//     turnarounds, has none of it, so G - R has that floor whatever the
//     turnaround estimates. The program also gives G's error against
//     R' = R less that term (computed from the nearest truth crossing with
//     the first-order integral of the beat equation): the ripple-free
//     reference, input plus intrinsic noise.
//   - X's own error: X - X_true, count rms (it keeps the interpolation share).
//   - per turnaround (firmware crossings matched to truth crossings within 20
//     samples): t0 - the truth's zero-rate instant (samples, mean and rms about
//     it), psi'' relative error rms, and the dither-free phase error
//         firmware dither_free  -  (psi_H1 + psi''/w_d^2 + W_in (t0_fw - t0_true))
//     (truth at the zero-rate instant, with the true dither frequency, moved to
//     the firmware's instant at the input rate W_in; modulo 2 pi, the mean
//     removed since a constant cancels in X), split into its curvature part
//     (psi''_fw - psi''_true)/w_d^2, the measured half period's part
//     psi''_fw (1/w_fw^2 - 1/w_d^2) and the phase-at-t0 part.
//
// Alignment of records and truth: the firmware runs at 100 records/s and the
// truth at 10 ms periods; a record ending at sample n is paired with the
// truth period whose t_end_s * fs rounds to n (checked: equal to 1e-6
// sample). A 1-s record is the sum of 100 consecutive 10-ms records: the
// firmware's X, Y, Z at an instant are interpolated cumulative values, so
// the sums telescope to exactly what a 1 record/s run gives (checked bit for
// bit by --check-1hz). "1 record/s" uses the windows ending on whole seconds;
// "all 1-s windows" every window on the 10 ms grid (100x more, for a tighter
// rms). Records with any status bit, and those ending before 2 s, are left
// out.
//
// Noise limits (printed beside the measures): each turnaround estimate is a
// linear functional L of the window's phases (near the true values), so
//   white phase noise s per sample:   var = s^2 sum L_i^2,
//   intrinsic phase random walk D:    var = D sum_ij L_i L_j min(|n_i|, |n_j|) [same side],
// s^2 = (sigma1^2 / A1^2 + sigma2^2 / A2^2) / 2 from the ADC input noise and
// quantisation (sigma^2 = noise^2 + LSB^2/12), D from the intrinsic ARW. For
// the firmware's degree-6 fit L = w_0 + 2 w_2 (H/(pi W))^2 (its integer
// weights); for the limit, the harmonic model c0 + c1 t + B cos w t + D sin w t
// over +-340 us at every sample. G's error from independent turnaround errors
// sigma: var = (4/3) sigma^2 (linear interpolation at two instants), plus with
// intrinsic noise the Brownian bridge the interpolation misses between
// turnarounds, 2 D T_h / 6 (T_h the half period).
//
// Usage:
//   fw_turnaround_study [--variant NAME]... [--model angle|rate|both] [-d S]
//                       [--dump DIR [--dump-seconds S] [--dump-half-us US]]
//                       [--set path=value]... [--json FILE] [--check-1hz] [--list]
// --set overrides a scenario field before the variant is applied (as rlg-sim's).
// --dump writes, per run, DIR/<variant>_<model>/ with windows.bin (the ring's
// codes and the firmware's binary-angle phases around every turnaround, with
// the front-end correction in force), instants.bin (the same for +-4 samples
// around every record end), crossings.csv (firmware and matched
// truth per turnaround), records.csv (10-ms records with their truth) and
// meta.json; studies/turnaround/ reads them.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fw_sim_harness.hpp"
#include "rlg/fw/fixed.hpp"
#include "rlg/sim/scenario.hpp"

using namespace rlg;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2 * kPi;
constexpr std::uint32_t kRingMask = fw::kRingSamples - 1;

// ---------------------------------------------------------------- variants

struct Variant {
  std::string name;
  std::string base;  // built-in scenario
  void (*apply)(sim::Scenario&);
  std::string what;
};

double rate_for_beat_deg_per_h(const sim::Scenario& s, double beat_hz) {
  return sim::rad_per_s_to_deg_per_h(beat_hz / sim::derive(s).scale_factor_fringes_per_rad);
}

const std::vector<Variant>& variants() {
  static const std::vector<Variant> v = {
      {"paper", "paper", [](sim::Scenario&) {}, "14 bit, 2 MHz, no intrinsic noise (issue 11 target 1, 2 MHz)"},
      {"adc12", "paper", [](sim::Scenario& s) { s.adc_bits = 12; }, "12-bit ADC"},
      {"quad2deg", "paper", [](sim::Scenario& s) { s.quadrature_error_deg = 2.0; }, "2 deg quadrature error"},
      {"bandwidth300k", "paper", [](sim::Scenario& s) { s.ch1.bandwidth_hz = s.ch2.bandwidth_hz = 300e3; },
       "photodiodes at 300 kHz"},
      {"bandwidth_mismatch", "paper",
       [](sim::Scenario& s) {
         s.ch1.bandwidth_hz = 300e3;
         s.ch2.bandwidth_hz = 250e3;
       },
       "300 / 250 kHz"},
      {"fs1MHz", "paper", [](sim::Scenario& s) { s.sample_rate_hz = 1e6; }, "1 MHz (issue 11 target 1, 1 MHz)"},
      {"near_bias", "paper",
       [](sim::Scenario& s) {
         s.input_kind = sim::InputKind::Constant;
         s.constant_rate_deg_per_h = rate_for_beat_deg_per_h(s, 0.5 * 150e3);
       },
       "input at half the dither bias"},
      {"paper_noisy", "paper-noisy", [](sim::Scenario&) {}, "3.0e-4 deg/sqrt(h) intrinsic noise (issue 11 target 2)"},
      {"paper_noisy_1MHz", "paper-noisy", [](sim::Scenario& s) { s.sample_rate_hz = 1e6; }, "paper-noisy at 1 MHz"},
      {"target12", "paper",
       [](sim::Scenario& s) {
         s.adc_bits = 12;
         s.sample_rate_hz = 1e6;
         s.ch1.noise_v_rms = s.ch2.noise_v_rms = 3.0 * 2.0 * s.adc_full_scale_v / 4096.0;  // 3 LSB rms
         s.quadrature_error_deg = 2.0;
         s.lockin_deg_per_h = 150.0;
         s.offset_angle_deg = 75.0;
       },
       "12 bit, 3 LSB, 1 MHz, 2 deg quadrature, lock-in 150 deg/h, offset 75 deg (issue 11 target 3)"},
      {"target12_noisy", "paper-noisy",
       [](sim::Scenario& s) {
         s.adc_bits = 12;
         s.sample_rate_hz = 1e6;
         s.ch1.noise_v_rms = s.ch2.noise_v_rms = 3.0 * 2.0 * s.adc_full_scale_v / 4096.0;
         s.quadrature_error_deg = 2.0;
         s.lockin_deg_per_h = 150.0;
         s.offset_angle_deg = 75.0;
       },
       "target12 plus the paper-noisy intrinsic noise"},
  };
  return v;
}

// ---------------------------------------------------------------- noise model

/// A linear turnaround estimate: value = sum L_i phase(n_i), n_i in samples from the centre.
struct LinearEstimate {
  std::vector<int> n;
  std::vector<double> L;
};

double var_white(const LinearEstimate& e) {
  double s = 0;
  for (double l : e.L) s += l * l;
  return s;
}

/// sum_ij L_i L_j min(|n_i|, |n_j|) over pairs on the same side of the centre
/// (two independent random walks from the centre, unit diffusion per sample).
double var_walk(const LinearEstimate& e) {
  double total = 0;
  for (int side : {+1, -1}) {
    std::vector<std::pair<int, double>> pts;
    for (std::size_t i = 0; i < e.n.size(); ++i)
      if (e.n[i] * side > 0) pts.emplace_back(e.n[i] * side, e.L[i]);
    std::sort(pts.begin(), pts.end());
    // sum_k (|n_k| - |n_{k-1}|) (sum_{i >= k} L_i)^2
    double tail = 0;
    for (const auto& p : pts) tail += p.second;
    int prev = 0;
    for (const auto& p : pts) {
      total += (p.first - prev) * tail * tail;
      tail -= p.second;
      prev = p.first;
    }
  }
  return total;
}

/// Least-squares c0 of c0 + c1 n + B cos(w n) + D sin(w n) on n = -T..T (the
/// dither-free phase at the centre). Even and odd parts separate on a
/// symmetric grid; c0 comes from the even pair {1, 1 - cos(w n)}.
LinearEstimate harmonic_estimate(int T, double w, int step = 1) {
  double s00 = 0, s01 = 0, s11 = 0;
  for (int n = -T; n <= T; n += step) {
    const double g = 1 - std::cos(w * n);
    s00 += 1;
    s01 += g;
    s11 += g * g;
  }
  const double det = s00 * s11 - s01 * s01;
  // phi = alpha + beta g: alpha = c0 + B, beta = -B, so c0 = alpha + beta.
  LinearEstimate e;
  for (int n = -T; n <= T; n += step) {
    const double g = 1 - std::cos(w * n);
    const double la = (s11 - s01 * g) / det;
    const double lb = (-s01 + s00 * g) / det;
    e.n.push_back(n);
    e.L.push_back(la + lb);
  }
  return e;
}

struct NoiseModel {
  double s_rad = 0;         ///< white phase noise per sample
  double d_rad2_per_s = 0;  ///< intrinsic phase diffusion
  double fw_turn_white = 0, fw_turn_walk = 0;    ///< counts rms per turnaround
  double lim_turn_white = 0, lim_turn_walk = 0;  ///< harmonic +-340 us
  double bridge_g = 0;      ///< counts rms per record from the interpolation's Brownian bridge
  double fw_g = 0, lim_g = 0;
};

NoiseModel noise_model(const sim::Scenario& s, const sim::Derived& d, std::uint32_t W, std::uint32_t stride) {
  NoiseModel m;
  const double lsb = 2.0 * s.adc_full_scale_v / std::ldexp(1.0, s.adc_bits);
  const double v1 = s.ch1.noise_v_rms * s.ch1.noise_v_rms + lsb * lsb / 12;
  const double v2 = s.ch2.noise_v_rms * s.ch2.noise_v_rms + lsb * lsb / 12;
  m.s_rad = std::sqrt(0.5 * (v1 / (s.ch1.amplitude_v * s.ch1.amplitude_v) + v2 / (s.ch2.amplitude_v * s.ch2.amplitude_v)));
  m.d_rad2_per_s = d.intrinsic_beat_rad_per_rt_s * d.intrinsic_beat_rad_per_rt_s;
  const double fs = s.sample_rate_hz;
  const double H = fs / (2 * s.dither_frequency_hz);
  const double count_per_rad = 2 / kPi;
  // The firmware's estimate: the same model on its own grid (every stride-th sample of +-W).
  const auto fwe = harmonic_estimate(static_cast<int>(W), kPi / H, static_cast<int>(stride));
  const auto lim = harmonic_estimate(static_cast<int>(std::lround(340e-6 * fs)), kPi / H);
  m.fw_turn_white = std::sqrt(var_white(fwe)) * m.s_rad * count_per_rad;
  m.fw_turn_walk = std::sqrt(var_walk(fwe) * m.d_rad2_per_s / fs) * count_per_rad;
  m.lim_turn_white = std::sqrt(var_white(lim)) * m.s_rad * count_per_rad;
  m.lim_turn_walk = std::sqrt(var_walk(lim) * m.d_rad2_per_s / fs) * count_per_rad;
  const double bridge_var = 2 * m.d_rad2_per_s * (H / fs) / 6 * count_per_rad * count_per_rad;
  m.bridge_g = std::sqrt(bridge_var);
  const auto g = [bridge_var](double a, double b) { return std::sqrt(4.0 / 3.0 * (a * a + b * b) + bridge_var); };
  m.fw_g = g(m.fw_turn_white, m.fw_turn_walk);
  m.lim_g = g(m.lim_turn_white, m.lim_turn_walk);
  return m;
}

// ---------------------------------------------------------------- the run

struct CrossingExtra {
  fw::CrossingResult r;
  std::int64_t half_period_q16;
  fw::FrontEndCorrection corr;
  std::int64_t count_centre;  ///< full x4 count of sample round(t0)
};

struct DumpHeader {
  std::int64_t index;
  std::int64_t centre;
  std::int64_t count_centre;
  std::int64_t half_period_q16;
  std::int32_t off1_q8, off2_q8, gain1, gain2, sec_q30, tan_q30;
  std::int32_t half;
  std::int32_t reserved;
};
static_assert(sizeof(DumpHeader) == 64);
struct DumpSample {
  std::int16_t ch1, ch2;
  std::uint32_t bam;
};
static_assert(sizeof(DumpSample) == 8);

struct Run {
  sim::Scenario scen;
  sim::Derived derived{};
  fw::PipelineConfig cfg;
  std::unique_ptr<fw::PipelineState> st;
  std::vector<CrossingExtra> crossings;
  std::vector<fw::OutputRecord> records;
  sim::TruthCollector truth;
  // dumping
  FILE* dump = nullptr;
  double dump_seconds = 0;
  int dump_half = 0;
  std::vector<std::uint32_t> hist;  ///< packed codes, ch1 low, by sample index & mask
  static constexpr std::uint32_t kHist = 1u << 15;
  struct Pending {
    std::size_t index;
  };
  std::vector<Pending> pending;
  // output instants: +-kInstantHalf samples around every record end (for the instants' lock-in terms)
  FILE* instants = nullptr;
  std::uint64_t next_instant = 0;
  static constexpr int kInstantHalf = 4;
};

void on_crossing(void* ctx, const fw::CrossingResult& r) {
  auto& run = *static_cast<Run*>(ctx);
  CrossingExtra x{r, run.st->detect.half_period_q16, run.st->fe.corr, 0};
  const std::uint64_t n0 = static_cast<std::uint64_t>((r.t0_q16 + (1 << 15)) >> 16);
  const std::int64_t now = run.st->counter.count_x4;
  const auto lo = static_cast<std::uint32_t>(run.st->ring[n0 & kRingMask].count_lo);
  x.count_centre = now + static_cast<std::int32_t>(lo - static_cast<std::uint32_t>(now));
  run.crossings.push_back(x);
  if (run.dump != nullptr && static_cast<double>(n0) < run.dump_seconds * run.scen.sample_rate_hz) {
    run.pending.push_back({run.crossings.size() - 1});
  }
}

void write_pending(Run& run, std::uint64_t n_done, bool flush) {
  std::size_t kept = 0;
  for (const auto& p : run.pending) {
    const CrossingExtra& x = run.crossings[p.index];
    const std::int64_t c = (x.r.t0_q16 + (1 << 15)) >> 16;
    if (c + run.dump_half >= static_cast<std::int64_t>(n_done) || c < run.dump_half) {
      if (!flush) run.pending[kept++] = p;
      continue;
    }
    DumpHeader h{static_cast<std::int64_t>(p.index), c, x.count_centre, x.half_period_q16, x.corr.off1_q8,
                 x.corr.off2_q8, x.corr.gain1, x.corr.gain2, x.corr.sec_q30, x.corr.tan_q30, run.dump_half, 0};
    std::fwrite(&h, sizeof h, 1, run.dump);
    std::vector<DumpSample> w(static_cast<std::size_t>(2 * run.dump_half + 1));
    for (int k = -run.dump_half; k <= run.dump_half; ++k) {
      const std::uint32_t packed = run.hist[static_cast<std::uint32_t>(c + k) & (Run::kHist - 1)];
      DumpSample& d = w[static_cast<std::size_t>(k + run.dump_half)];
      d.ch1 = static_cast<std::int16_t>(packed & 0xFFFF);
      d.ch2 = static_cast<std::int16_t>(packed >> 16);
      std::int32_t sq = 0, cq = 0;
      fw::frontend_apply(x.corr, d.ch1, d.ch2, sq, cq);
      d.bam = fw::atan2_bam(sq, cq);
    }
    std::fwrite(w.data(), sizeof(DumpSample), w.size(), run.dump);
  }
  run.pending.resize(kept);
}

/// The samples around each output instant, with the front-end correction in
/// force when they arrived (header as windows.bin, centre = the instant).
void write_instants(Run& run, std::uint64_t n_done) {
  const std::uint64_t P = run.st->d.output_period_samples;
  if (run.next_instant == 0) run.next_instant = P;
  while (run.next_instant + Run::kInstantHalf < n_done &&
         static_cast<double>(run.next_instant) < run.dump_seconds * run.scen.sample_rate_hz) {
    const auto c = static_cast<std::int64_t>(run.next_instant);
    const fw::FrontEndCorrection& corr = run.st->fe.corr;
    DumpHeader h{c, c, 0, run.st->detect.half_period_q16, corr.off1_q8, corr.off2_q8, corr.gain1, corr.gain2,
                 corr.sec_q30, corr.tan_q30, Run::kInstantHalf, corr.valid ? 1 : 0};
    std::fwrite(&h, sizeof h, 1, run.instants);
    for (int k = -Run::kInstantHalf; k <= Run::kInstantHalf; ++k) {
      const std::uint32_t packed = run.hist[static_cast<std::uint32_t>(c + k) & (Run::kHist - 1)];
      DumpSample d{static_cast<std::int16_t>(packed & 0xFFFF), static_cast<std::int16_t>(packed >> 16), 0};
      std::int32_t sq = 0, cq = 0;
      fw::frontend_apply(corr, d.ch1, d.ch2, sq, cq);
      d.bam = fw::atan2_bam(sq, cq);
      std::fwrite(&d, sizeof d, 1, run.instants);
    }
    run.next_instant += P;
  }
}

void run_once(Run& run, double output_rate_hz) {
  hal::SimAdcSource src(run.scen);
  sim::Simulator& simulator = src.simulator();
  simulator.set_truth_sink(&run.truth);
  run.derived = simulator.derived();
  run.st = std::make_unique<fw::PipelineState>();
  if (fw::pipeline_init(*run.st, run.cfg, fw::RecordSink{[](void* ctx, const fw::OutputRecord& r) {
        static_cast<Run*>(ctx)->records.push_back(r);
      }, &run}) != fw::Status::Ok ||
      fw::pipeline_attach_crossing_sink(*run.st, fw::CrossingSink{on_crossing, &run}) != fw::Status::Ok) {
    std::fprintf(stderr, "pipeline_init failed\n");
    std::exit(1);
  }
  (void)output_rate_hz;
  if (run.dump != nullptr) run.hist.assign(Run::kHist, 0);
  std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
  const hal::RunEnd e = hal::run_blocks(src, *run.st, buf, [&](const hal::AdcRead& r) {
    const std::uint64_t done = r.first_sample, n = r.pairs;
    if (run.dump != nullptr) {
      for (std::uint64_t i = 0; i < n; ++i) {
        run.hist[static_cast<std::uint32_t>(done + i) & (Run::kHist - 1)] =
            static_cast<std::uint16_t>(buf[2 * i]) | (static_cast<std::uint32_t>(static_cast<std::uint16_t>(buf[2 * i + 1])) << 16);
      }
      write_pending(run, done + n, false);
    }
    if (run.instants != nullptr) write_instants(run, done + n);
    return true;
  });
  if (e.status != fw::Status::Ok) {
    std::fprintf(stderr, "pipeline_process refused a block\n");
    std::exit(1);
  }
  const std::int64_t total = simulator.total_samples();
  if (run.dump != nullptr) write_pending(run, static_cast<std::uint64_t>(total), true);
}

// ---------------------------------------------------------------- analysis

/// The first-order lock-in phase at instant t (s) beyond whole crossing steps,
/// from the nearest truth crossing: W_L Re[e^{i psi_lock} int_{t0}^{t} e^{i theta}]
/// - e (H(t - t0) - 1/2), theta the unperturbed beat phase about t0 (harmonic
/// dither with the input rate w_in: theta(s) = w_in s - (w_in/w) sin ws +
/// (psi''/w^2)(1 - cos ws)), e = W_L S cos(psi_lock + direction pi/4). In the
/// Fresnel zone this is the partial step, beyond it the ripple W_L sin psi / W.
/// rad of beat phase.
double instant_lockin_rad(const std::vector<sim::CrossingTruth>& tc, double t, double w, double w_in, double fs) {
  if (tc.empty()) return 0;
  auto it = std::lower_bound(tc.begin(), tc.end(), t, [](const sim::CrossingTruth& c, double v) { return c.time_s < v; });
  const sim::CrossingTruth* c = nullptr;
  if (it == tc.end()) c = &tc.back();
  else if (it == tc.begin()) c = &*it;
  else c = (t - (it - 1)->time_s < it->time_s - t) ? &*(it - 1) : &*it;
  const double tau = t - c->time_s;
  const double dd = c->psi_dd_rad_per_s2;
  const int n = std::max(8, 2 * static_cast<int>(std::ceil(std::fabs(tau) * fs * 4 / 2)));  // even, 4 per sample
  const double h = tau / n;
  double re = 0, im = 0;
  for (int k = 0; k <= n; ++k) {
    const double sv = k * h;
    const double th = w_in * sv - w_in / w * std::sin(w * sv) + dd / (w * w) * (1 - std::cos(w * sv));
    const double wt = (k == 0 || k == n) ? 1 : (k % 2 ? 4 : 2);  // Simpson
    re += wt * std::cos(th);
    im += wt * std::sin(th);
  }
  re *= h / 3;
  im *= h / 3;
  const double d1 = c->lockin_rad_per_s * (std::cos(c->psi_lock_rad) * re - std::sin(c->psi_lock_rad) * im);
  const double S = std::sqrt(kTwoPi / std::fabs(dd));
  const double e = c->lockin_rad_per_s * S * std::cos(c->psi_lock_rad + c->direction * kPi / 4);
  return d1 - e * ((tau > 0 ? 1.0 : 0.0) - 0.5);
}

struct Stats {
  double sum = 0, sum2 = 0;
  std::size_t n = 0;
  void add(double v) {
    sum += v;
    sum2 += v * v;
    ++n;
  }
  double mean() const { return n ? sum / n : NAN; }
  double rms() const { return n ? std::sqrt(sum2 / n) : NAN; }
  double sd() const { return n > 1 ? std::sqrt(std::max(0.0, sum2 / n - mean() * mean())) : NAN; }
};

struct Result {
  std::string variant, model;
  std::size_t turnarounds = 0, unmatched_fw = 0, unmatched_truth = 0;
  double t0_mean = 0, t0_sd = 0, dd_rel_rms = 0;
  double df_sd = 0, df_mean_max = 0, df_mean_min = 0;  ///< counts
  double df_curv_sd = 0, df_w_sd = 0, df_w_mean_alt = 0, df_phase_sd = 0;
  double p_err_rms = 0;  ///< a P1 + b P2 of each crossing against the truth's, counts rms
  double g_1hz = 0, x_1hz = 0;
  std::size_t n_1hz = 0;
  double g_all = 0, x_all = 0;
  double gp_1hz = 0, gp_all = 0;  ///< against R' = R less the instants' lock-in terms
  double gp_odd = 0;              ///< against R', windows of 1 s + one record
  std::size_t n_all = 0;
  double g_mean_all = 0;
  double a_fit_ratio = 0, b_fit_ratio = 0;
  NoiseModel noise;
};

Result analyse(const Run& run, const std::string& variant, const std::string& model, const std::string& dump_dir) {
  Result res;
  res.variant = variant;
  res.model = model;
  const auto& s = run.scen;
  const double fs = s.sample_rate_hz;
  const double wd = kTwoPi * s.dither_frequency_hz;
  const double K = run.derived.scale_factor_fringes_per_rad;
  const double w_in = kTwoPi * K * run.derived.input_rate_rad_per_s;  // beat rad/s
  const double wl = run.derived.lockin_beat_rad_per_s;
  const double beta = s.offset_angle_deg * kPi / 180;
  const double a_cnt = static_cast<double>(run.cfg.compensation.a_q40) / std::ldexp(1.0, 40);
  const double b_cnt = static_cast<double>(run.cfg.compensation.b_q40) / std::ldexp(1.0, 40);
  const std::uint32_t W = run.st->d.window_half_width;

  // Match crossings (fw_sim_harness's rule).
  test::HarnessResult h;
  h.truth_crossings = run.truth.crossings;
  h.fs = fs;
  h.crossings.reserve(run.crossings.size());
  for (const auto& c : run.crossings) h.crossings.push_back(c.r);
  const auto m = test::match(h, &res.unmatched_fw, &res.unmatched_truth);
  // Per-crossing index of the match (m is in firmware order, a subset).
  std::vector<const sim::CrossingTruth*> truth_of(run.crossings.size(), nullptr);
  {
    std::size_t k = 0;
    for (const auto& x : m) {
      while (&h.crossings[k] != x.fw) ++k;
      truth_of[k] = x.truth;
    }
  }

  // Per turnaround.
  Stats t0, dd, df, dfc, dfw, dfp, dfmax, dfmin, dfw_max, dfw_min, pe;
  std::vector<double> df_err(run.crossings.size(), NAN);
  for (std::size_t i = 0; i < run.crossings.size(); ++i) {
    const sim::CrossingTruth* tr = truth_of[i];
    if (tr == nullptr || tr->time_s < 1.0) continue;
    const auto& x = run.crossings[i];
    const double t_fw = x.r.t0_q16 / 65536.0 / fs;
    const double dd_fw = kTwoPi * (static_cast<double>(x.r.dd_q48) / 281474976710656.0) * fs * fs;  // rad/s^2
    const double phase_fw = x.r.phase_q32 / 4294967296.0 * kTwoPi;
    const double free_fw = x.r.dither_free_q32 / 4294967296.0 * kTwoPi;
    // The dither-free phase is at the window's centre sample, the phase at t0.
    const double t_c = static_cast<double>(x.r.centre) / fs;
    const double corr_fw = free_fw - phase_fw - w_in * (t_c - t_fw);  // psi''_fw / w_fw^2
    const double dt = t_fw - tr->time_s;
    const double dt_c = t_c - tr->time_s;
    const double e_phase = std::remainder(phase_fw - tr->psi_h1_rad - w_in * dt, kTwoPi);
    const double e_curv = (dd_fw - tr->psi_dd_rad_per_s2) / (wd * wd);
    const double e_w = corr_fw - dd_fw / (wd * wd);
    const double e_total =
        std::remainder(free_fw - (tr->psi_h1_rad + tr->psi_dd_rad_per_s2 / (wd * wd) + w_in * dt_c), kTwoPi);
    t0.add(dt * fs);
    dd.add(dd_fw / tr->psi_dd_rad_per_s2 - 1);
    const double cpr = 2 / kPi;
    df.add(e_total * cpr);
    dfc.add(e_curv * cpr);
    dfw.add(e_w * cpr);
    dfp.add(e_phase * cpr);
    (tr->direction < 0 ? dfmax : dfmin).add(e_total * cpr);
    (tr->direction < 0 ? dfw_max : dfw_min).add(e_w * cpr);
    df_err[i] = e_total * cpr;
    // This crossing's own error term a P1 + b P2 (counts) against the truth's.
    {
      const double S = std::sqrt(kTwoPi / std::fabs(tr->psi_dd_rad_per_s2)) * fs;
      const double sh = std::sin(tr->psi_h1_rad), ch = std::cos(tr->psi_h1_rad);
      const double p1 = tr->direction < 0 ? S * sh : S * ch;
      const double p2 = tr->direction < 0 ? S * ch : -S * sh;
      pe.add(a_cnt * (x.r.p1_q16 / 65536.0 - p1) + b_cnt * (x.r.p2_q16 / 65536.0 - p2));
    }
  }
  res.p_err_rms = pe.rms();
  res.turnarounds = df.n;
  res.t0_mean = t0.mean();
  res.t0_sd = t0.sd();
  res.dd_rel_rms = dd.rms();
  res.df_sd = df.sd();
  res.df_mean_max = dfmax.mean() - df.mean();
  res.df_mean_min = dfmin.mean() - df.mean();
  res.df_curv_sd = dfc.sd();
  res.df_w_sd = dfw.sd();
  res.df_w_mean_alt = 0.5 * (dfw_max.mean() - dfw_min.mean());
  res.df_phase_sd = dfp.sd();

  // Check of a, b: least squares of the truth error_rad on the truth P terms (rad per sample unit / fs).
  {
    double s11 = 0, s12 = 0, s22 = 0, s1e = 0, s2e = 0;
    for (const auto& c : run.truth.crossings) {
      if (!std::isfinite(c.error_rad)) continue;
      const double S = std::sqrt(kTwoPi / std::fabs(c.psi_dd_rad_per_s2));  // s
      const double sh = std::sin(c.psi_h1_rad), ch = std::cos(c.psi_h1_rad);
      const double p1 = c.direction < 0 ? S * sh : S * ch;
      const double p2 = c.direction < 0 ? S * ch : -S * sh;
      s11 += p1 * p1;
      s12 += p1 * p2;
      s22 += p2 * p2;
      s1e += p1 * c.error_rad;
      s2e += p2 * c.error_rad;
    }
    const double det = s11 * s22 - s12 * s12;
    const double af = (s22 * s1e - s12 * s2e) / det, bf = (s11 * s2e - s12 * s1e) / det;
    res.a_fit_ratio = af / (wl * std::sin(beta + kPi / 4));
    res.b_fit_ratio = bf / (wl * std::cos(beta + kPi / 4));
  }

  // Records against truth periods.
  const std::uint64_t P = run.st->d.output_period_samples;
  struct Row {
    bool ok = false;
    double g_fw, x_fw, y_fw, z_fw, x_t, y_t, z_t;
    double inst = 0;  ///< the instant's lock-in term at the record end, counts
    std::uint64_t end;
  };
  std::vector<Row> rows;
  {
    std::size_t ci = 0;
    const auto& tp = run.truth.periods;
    const auto& tc = run.truth.crossings;
    for (const auto& r : run.records) {
      Row row;
      row.end = r.end_sample;
      const std::int64_t p = static_cast<std::int64_t>(r.end_sample / P) - 1;
      if (r.end_sample % P != 0 || p < 0 || p >= static_cast<std::int64_t>(tp.size())) {
        rows.push_back(row);
        continue;
      }
      const auto& per = tp[static_cast<std::size_t>(p)];
      if (std::fabs(per.t_end_s * fs - static_cast<double>(r.end_sample)) > 1e-6) {
        std::fprintf(stderr, "truth period %lld ends at %.9f s, record at sample %llu\n", static_cast<long long>(p),
                     per.t_end_s, static_cast<unsigned long long>(r.end_sample));
        std::exit(1);
      }
      const double t_end = per.t_end_s, t_start = t_end - static_cast<double>(P) / fs;
      double y = 0, z = 0;
      while (ci < tc.size() && tc[ci].time_s <= t_start) ++ci;
      for (std::size_t k = ci; k < tc.size() && tc[k].time_s <= t_end; ++k) {
        const auto& c = tc[k];
        const double S = std::sqrt(kTwoPi / std::fabs(c.psi_dd_rad_per_s2)) * fs;
        const double sh = std::sin(c.psi_h1_rad), ch = std::cos(c.psi_h1_rad);
        if (c.direction < 0) {
          y += S * sh;
          z += S * ch;
        } else {
          y += S * ch;
          z -= S * sh;
        }
      }
      row.x_t = 4 * per.dither_free_fringes;
      row.inst = instant_lockin_rad(tc, t_end, wd, w_in, fs) * (2 / kPi);
      row.y_t = y;
      row.z_t = z;
      row.g_fw = r.g_q24 / 16777216.0;
      row.x_fw = r.x_q24 / 16777216.0;
      row.y_fw = r.y_q16 / 65536.0;
      row.z_fw = r.z_q16 / 65536.0;
      row.ok = r.status == 0 && static_cast<double>(r.end_sample) / fs >= 2.0 && (run.truth.periods.size() > 0);
      rows.push_back(row);
    }
  }
  // 1-s windows of R = 1 s / P records.
  const auto per_s = static_cast<std::size_t>(std::llround(fs / static_cast<double>(P)));
  Stats g1, x1, ga, xa, gp1, gpa;
  for (std::size_t j = per_s; j < rows.size(); ++j) {
    double g = 0, x = 0;
    bool ok = true;
    for (std::size_t k = j + 1 - per_s; k <= j && ok; ++k) {
      const Row& r = rows[k];
      ok = r.ok;
      if (!ok) break;
      const double R = r.x_t - a_cnt * r.y_t - b_cnt * r.z_t;
      g += r.g_fw - R;
      x += r.x_fw - r.x_t;
    }
    if (!ok) continue;
    // R' = R less the change of the instants' lock-in term over the window
    const double gp = g + (rows[j].inst - rows[j - per_s].inst);
    ga.add(g);
    xa.add(x);
    gpa.add(gp);
    if (rows[j].end % static_cast<std::uint64_t>(std::llround(fs)) == 0) {
      g1.add(g);
      x1.add(x);
      gp1.add(gp);
    }
  }
  res.gp_1hz = gp1.rms();
  res.gp_all = gpa.rms();
  // Windows of 1 s + one record (not a whole number of dither periods: at the
  // scenarios' 359.000 Hz an error alternating with the turnaround direction
  // cancels over exactly 1 s, as it would not on a real gyro).
  {
    Stats go;
    for (std::size_t j = per_s + 1; j < rows.size(); ++j) {
      double g = 0;
      bool ok = true;
      for (std::size_t k = j - per_s; k <= j && ok; ++k) {
        ok = rows[k].ok;
        if (ok) g += rows[k].g_fw - (rows[k].x_t - a_cnt * rows[k].y_t - b_cnt * rows[k].z_t);
      }
      if (ok) go.add(g + (rows[j].inst - rows[j - per_s - 1].inst));
    }
    res.gp_odd = go.rms();
  }
  res.g_1hz = g1.rms();
  res.x_1hz = x1.rms();
  res.n_1hz = g1.n;
  res.g_all = ga.rms();
  res.x_all = xa.rms();
  res.n_all = ga.n;
  res.g_mean_all = ga.mean();
  res.noise = noise_model(s, run.derived, W, run.st->d.window_stride);

  if (!dump_dir.empty()) {
    std::ofstream cs(dump_dir + "/crossings.csv");
    cs << "index,t0_q16,direction,dd_q48,s_q16,sin_h1_q30,sin_h2_q30,phase_q32,dither_free_q32,p1_q16,p2_q16,"
          "half_period_q16,count_centre,truth_time_s,truth_direction,truth_psi_dd,truth_psi_h1,truth_psi_h2,"
          "truth_psi_lock,truth_lockin,truth_error_rad,df_error_counts\n";
    char line[1024];
    for (std::size_t i = 0; i < run.crossings.size(); ++i) {
      const auto& x = run.crossings[i];
      const sim::CrossingTruth* tr = truth_of[i];
      std::snprintf(line, sizeof line, "%zu,%lld,%d,%lld,%lld,%d,%d,%lld,%lld,%lld,%lld,%lld,%lld,", i,
                    static_cast<long long>(x.r.t0_q16), x.r.direction, static_cast<long long>(x.r.dd_q48),
                    static_cast<long long>(x.r.s_q16), x.r.sin_h1_q30, x.r.sin_h2_q30,
                    static_cast<long long>(x.r.phase_q32), static_cast<long long>(x.r.dither_free_q32),
                    static_cast<long long>(x.r.p1_q16), static_cast<long long>(x.r.p2_q16),
                    static_cast<long long>(x.half_period_q16), static_cast<long long>(x.count_centre));
      cs << line;
      if (tr != nullptr) {
        std::snprintf(line, sizeof line, "%.12f,%d,%.9e,%.12f,%.12f,%.12f,%.9e,%.9e,%.6e\n", tr->time_s, tr->direction,
                      tr->psi_dd_rad_per_s2, tr->psi_h1_rad, tr->psi_h2_rad, tr->psi_lock_rad, tr->lockin_rad_per_s,
                      tr->error_rad, df_err[i]);
      } else {
        std::snprintf(line, sizeof line, "nan,0,nan,nan,nan,nan,nan,nan,nan\n");
      }
      cs << line;
    }
    std::ofstream rs(dump_dir + "/records.csv");
    rs << "end_sample,ok,x_counts,y_samples,z_samples,g_counts,x_true,y_true,z_true,inst_lockin_counts\n";
    for (const Row& r : rows) {
      if (!r.ok) {
        std::snprintf(line, sizeof line, "%llu,0,nan,nan,nan,nan,nan,nan,nan,%.10f\n", static_cast<unsigned long long>(r.end),
                      r.inst);
      } else {
        std::snprintf(line, sizeof line, "%llu,1,%.10f,%.8f,%.8f,%.10f,%.10f,%.8f,%.8f,%.10f\n",
                      static_cast<unsigned long long>(r.end), r.x_fw, r.y_fw, r.z_fw, r.g_fw, r.x_t, r.y_t, r.z_t, r.inst);
      }
      rs << line;
    }
    nlohmann::json meta;
    meta["variant"] = variant;
    meta["model"] = model;
    meta["fs"] = fs;
    meta["adc_bits"] = s.adc_bits;
    meta["dither_frequency_hz"] = s.dither_frequency_hz;
    meta["scale_factor_fringes_per_rad"] = K;
    meta["lockin_beat_rad_per_s"] = wl;
    meta["offset_angle_deg"] = s.offset_angle_deg;
    meta["quadrature_error_deg"] = s.quadrature_error_deg;
    meta["a_counts_per_sample"] = a_cnt;
    meta["b_counts_per_sample"] = b_cnt;
    meta["input_beat_rad_per_s"] = w_in;
    meta["intrinsic_beat_rad_per_rt_s"] = run.derived.intrinsic_beat_rad_per_rt_s;
    meta["phase_noise_rad_per_sample"] = res.noise.s_rad;
    meta["fw_half_width"] = W;
    meta["record_period_samples"] = P;
    meta["dump_half"] = run.dump_half;
    meta["instant_half"] = Run::kInstantHalf;
    meta["dump_seconds"] = run.dump_seconds;
    meta["duration_s"] = s.duration_s;
    meta["seed"] = s.seed;
    meta["noise_model"] = model;
    meta["scenario"] = sim::to_json(s);
    std::ofstream(dump_dir + "/meta.json") << meta.dump(2) << "\n";
  }
  return res;
}

nlohmann::json to_json(const Result& r) {
  nlohmann::json j;
  j["variant"] = r.variant;
  j["model"] = r.model;
  j["turnarounds"] = r.turnarounds;
  j["unmatched_fw"] = r.unmatched_fw;
  j["unmatched_truth"] = r.unmatched_truth;
  j["t0_mean_samples"] = r.t0_mean;
  j["t0_sd_samples"] = r.t0_sd;
  j["psi_dd_rel_rms"] = r.dd_rel_rms;
  j["df_sd_counts"] = r.df_sd;
  j["df_mean_max_counts"] = r.df_mean_max;
  j["df_mean_min_counts"] = r.df_mean_min;
  j["df_curvature_sd_counts"] = r.df_curv_sd;
  j["df_halfperiod_sd_counts"] = r.df_w_sd;
  j["df_halfperiod_alternating_counts"] = r.df_w_mean_alt;
  j["df_phase_sd_counts"] = r.df_phase_sd;
  j["g_err_1hz_counts"] = r.g_1hz;
  j["x_err_1hz_counts"] = r.x_1hz;
  j["p_term_err_rms_counts"] = r.p_err_rms;
  j["records_1hz"] = r.n_1hz;
  j["g_err_all_windows_counts"] = r.g_all;
  j["g_err_ripple_free_1hz_counts"] = r.gp_1hz;
  j["g_err_ripple_free_all_windows_counts"] = r.gp_all;
  j["g_err_ripple_free_1s_plus_one_record_counts"] = r.gp_odd;
  j["x_err_all_windows_counts"] = r.x_all;
  j["windows"] = r.n_all;
  j["g_err_mean_counts"] = r.g_mean_all;
  j["a_fit_over_formula"] = r.a_fit_ratio;
  j["b_fit_over_formula"] = r.b_fit_ratio;
  j["phase_noise_rad_per_sample"] = r.noise.s_rad;
  j["noise_fw_turn_white_counts"] = r.noise.fw_turn_white;
  j["noise_fw_turn_walk_counts"] = r.noise.fw_turn_walk;
  j["noise_fw_g_counts"] = r.noise.fw_g;
  j["noise_limit_turn_white_counts"] = r.noise.lim_turn_white;
  j["noise_limit_turn_walk_counts"] = r.noise.lim_turn_walk;
  j["noise_limit_g_counts"] = r.noise.lim_g;
  j["bridge_g_counts"] = r.noise.bridge_g;
  return j;
}

void usage() {
  std::printf(
      "fw_turnaround_study [--variant NAME]... [--model angle|rate|both] [-d S] [--seed N]\n"
      "                    [--dump DIR [--dump-seconds S] [--dump-half-us US]] [--set path=value]...\n"
      "                    [--json FILE] [--check-1hz] [--list]\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> names, sets;
  std::string model_opt = "both", dump_root, json_path;
  double duration = 60, dump_seconds = 12, dump_half_us = 420;
  long long seed = -1;
  bool check_1hz = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        usage();
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--variant") names.push_back(next());
    else if (a == "--model") model_opt = next();
    else if (a == "-d" || a == "--duration") duration = std::stod(next());
    else if (a == "--seed") seed = std::stoll(next());
    else if (a == "--dump") dump_root = next();
    else if (a == "--dump-seconds") dump_seconds = std::stod(next());
    else if (a == "--dump-half-us") dump_half_us = std::stod(next());
    else if (a == "--json") json_path = next();
    else if (a == "--check-1hz") check_1hz = true;
    else if (a == "--set") sets.push_back(next());
    else if (a == "--list") {
      for (const auto& v : variants()) std::printf("%-20s %s\n", v.name.c_str(), v.what.c_str());
      return 0;
    } else {
      usage();
      return a == "-h" || a == "--help" ? 0 : 2;
    }
  }
  if (names.empty())
    for (const auto& v : variants()) names.push_back(v.name);
  std::vector<std::string> models;
  if (model_opt == "both" || model_opt == "angle") models.push_back("angle");
  if (model_opt == "both" || model_opt == "rate") models.push_back("rate");

  nlohmann::json all = nlohmann::json::array();
  std::printf(
      "| variant | model | turnarounds | t0 err mean / sd (samples) | psi'' rel rms | dither-free err sd "
      "(count) [curv / half-period / phase] | G err 1 Hz (count rms, N) | G err all 1-s windows | "
      "G err vs R' 1 Hz / all / 1.01 s | X err 1 Hz | noise: fw estimator G | limit G (harmonic +-340 us) |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& name : names) {
    const auto it = std::find_if(variants().begin(), variants().end(), [&](const Variant& v) { return v.name == name; });
    if (it == variants().end()) {
      std::fprintf(stderr, "unknown variant %s (--list)\n", name.c_str());
      return 2;
    }
    for (const auto& model : models) {
      Run run;
      {
        std::filesystem::path base_dir;
        auto doc = sim::scenario_document(it->base, &base_dir);
        for (const auto& kv : sets) sim::apply_override(doc, kv);
        run.scen = sim::parse_scenario(doc, base_dir);
      }
      it->apply(run.scen);
      run.scen.noise_model = model == "angle" ? sim::NoiseInjectionModel::AngleEnvelope : sim::NoiseInjectionModel::RateEnvelope;
      run.scen.duration_s = duration;
      run.scen.truth_period_s = 0.01;
      if (seed >= 0) run.scen.seed = static_cast<std::uint64_t>(seed);
      run.cfg = test::config_for(run.scen, 100.0);
      {
        const auto d = sim::derive(run.scen);
        const double beta = run.scen.offset_angle_deg * kPi / 180;
        const double per = 2 / kPi / run.scen.sample_rate_hz;
        run.cfg.compensation.a_q40 = std::llround(d.lockin_beat_rad_per_s * std::sin(beta + kPi / 4) * per * std::ldexp(1.0, 40));
        run.cfg.compensation.b_q40 = std::llround(d.lockin_beat_rad_per_s * std::cos(beta + kPi / 4) * per * std::ldexp(1.0, 40));
        run.cfg.compensation.enabled = true;
      }
      std::string dump_dir;
      if (!dump_root.empty()) {
        dump_dir = dump_root + "/" + name + "_" + model;
        std::filesystem::create_directories(dump_dir);
        run.dump = std::fopen((dump_dir + "/windows.bin").c_str(), "wb");
        run.instants = std::fopen((dump_dir + "/instants.bin").c_str(), "wb");
        run.dump_seconds = dump_seconds;
        run.dump_half = static_cast<int>(std::lround(dump_half_us * 1e-6 * run.scen.sample_rate_hz));
      }
      run_once(run, 100.0);
      if (run.dump != nullptr) std::fclose(run.dump);
      if (run.instants != nullptr) std::fclose(run.instants);
      const Result r = analyse(run, name, model, dump_dir);
      if (check_1hz) {
        // The same scenario at 1 record/s: each record must equal the sum of its 100 records.
        Run one;
        one.scen = run.scen;
        one.cfg = run.cfg;
        one.cfg.output_rate_millihz = 1000;
        run_once(one, 1.0);
        std::size_t checked = 0, differ = 0;
        for (const auto& r1 : one.records) {
          std::int64_t x = 0, y = 0, z = 0, g = 0;
          std::uint32_t status = 0;
          std::size_t found = 0;
          for (const auto& r100 : run.records) {
            if (r100.end_sample > r1.end_sample - one.st->d.output_period_samples && r100.end_sample <= r1.end_sample) {
              x += r100.x_q24;
              y += r100.y_q16;
              z += r100.z_q16;
              g += r100.g_q24;
              status |= r100.status;
              ++found;
            }
          }
          if (found != 100 || status != 0 || r1.status != 0) continue;
          ++checked;
          // G is computed per record with a truncating shift: the sum may differ by < 1 LSB per record.
          if (x != r1.x_q24 || y != r1.y_q16 || z != r1.z_q16 || std::llabs(g - r1.g_q24) > 100) ++differ;
        }
        std::fprintf(stderr, "[%s/%s] 1 record/s vs sums of 100 records: %zu records compared, %zu differ\n",
                     name.c_str(), model.c_str(), checked, differ);
      }
      std::printf("| %s | %s | %zu (%zu/%zu unmatched) | %.3f / %.3f | %.2e | %.5f [%.5f / %.5f / %.5f] (max %+.5f, min %+.5f) | "
                  "%.5f (%zu) | %.5f (%zu) | %.5f / %.5f / %.5f | %.5f | %.5f | %.5f |\n",
                  name.c_str(), model.c_str(), r.turnarounds, r.unmatched_fw, r.unmatched_truth, r.t0_mean, r.t0_sd,
                  r.dd_rel_rms, r.df_sd, r.df_curv_sd, r.df_w_sd, r.df_phase_sd, r.df_mean_max, r.df_mean_min, r.g_1hz,
                  r.n_1hz, r.g_all, r.n_all, r.gp_1hz, r.gp_all, r.gp_odd, r.x_1hz, r.noise.fw_g, r.noise.lim_g);
      std::fflush(stdout);
      std::fprintf(stderr,
                   "[%s/%s] a, b from the truth's errors / formula: %.5f, %.5f; G err mean %.2e; per-crossing a P1 + b P2 error %.2e count rms; "
                   "half-period part alternating %.5f count; noise: s %.2e rad/sample, fw turn white %.5f walk %.5f, "
                   "limit turn white %.6f walk %.6f, bridge %.5f count\n",
                   name.c_str(), model.c_str(), r.a_fit_ratio, r.b_fit_ratio, r.g_mean_all, r.p_err_rms, r.df_w_mean_alt,
                   r.noise.s_rad, r.noise.fw_turn_white, r.noise.fw_turn_walk, r.noise.lim_turn_white,
                   r.noise.lim_turn_walk, r.noise.bridge_g);
      all.push_back(to_json(r));
    }
  }
  if (!json_path.empty()) std::ofstream(json_path) << all.dump(2) << "\n";
  return 0;
}
