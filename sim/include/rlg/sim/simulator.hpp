// The ring laser gyro simulator: integrates the beat equation with dither,
// lock-in and noise, and produces the two photodiode signals as ADC codes.
//
// Beat equation (paper eq. 2, with the dither as a mechanical angle):
//   dpsi/dt = W(t) + W_L cos(psi + phi_L) + n(t),
//   W(t) = 2 pi K (Omega_in(t) + d theta_d/dt),
// psi the beat phase (rad), K the scale factor (fringes per rad of rotation),
// theta_d the dither angle of the block against the case, W_L = 2 pi K
// Omega_L the lock-in and phi_L its coupling phase, n white rate noise.
//
// How it is integrated (simulator.cpp has the derivation): psi = Theta + d
// with Theta = int W dt known in closed form; z = exp(i d) then obeys a
// Riccati equation, which is exactly a linear 2x2 system (an SU(1,1)
// rotation). Each grid interval is advanced by a fourth-order Magnus step of
// that linear system. The stationary-phase result of the paper (eq. 3) is not
// used anywhere here; tests use it only to check the result.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "rlg/sim/physics.hpp"
#include "rlg/sim/scenario.hpp"

namespace rlg::sim {

/// One lock-in crossing (dither turnaround), as the physics had it.
struct CrossingTruth {
  std::int64_t index;         ///< 0, 1, 2, ... in time order
  double time_s;              ///< zero-rate instant: W(t) = 0 (dither + input)
  int direction;              ///< +1: phase minimum (psi'' > 0), -1: phase maximum
  double psi_lock_rad;        ///< psi + phi_L at the zero-rate instant, in [-pi, pi)
  double psi_dd_rad_per_s2;   ///< psi'' = dW/dt at the zero-rate instant
  double psi_h1_rad;          ///< readout phase of photodiode 1 there, [-pi, pi)
  double psi_h2_rad;          ///< readout phase of photodiode 2 there, [-pi, pi)
  double lockin_rad_per_s;    ///< W_L at that time
  /// The angle the crossing's half cycle lost or gained: change of the
  /// ripple-free d = psi - Theta between the rate peaks around the crossing
  /// (rad of beat phase; includes intrinsic noise when that is enabled).
  /// NaN for a crossing whose preceding rate peak was before the start.
  double error_rad;
};

/// One truth period (scenario truth.period_s), ending at a sample instant.
struct PeriodTruth {
  std::int64_t index;
  double t_end_s;
  double raw_fringes;          ///< increment of psi / 2 pi (what a counter sees)
  double dither_free_fringes;  ///< increment of psi/2pi - K theta_d (the case angle)
  double input_fringes;        ///< K * increment of the input angle
  double dither_angle_end_arcsec;  ///< theta_d at the period's end
  /// Increment of the intrinsic (white rate) noise's beat phase / 2 pi: with
  /// input_fringes the truth floor, input plus intrinsic noise, exactly
  /// (dither_free_fringes also holds the lock-in errors).
  double intrinsic_fringes;
};

/// The truth floor of one truth period, fringes: what a perfect lock-in
/// compensation leaves, the input plus the intrinsic noise (exact: the case
/// angle less the true crossing errors). The one definition rlg-paper and
/// rlg-point both read.
inline double truth_floor_fringes(const PeriodTruth& p) { return p.input_fringes + p.intrinsic_fringes; }

/// Receives truth as it is produced. Crossings arrive when the rate peak
/// after them has passed (their error is known then).
class TruthSink {
 public:
  virtual ~TruthSink() = default;
  virtual void on_crossing(const CrossingTruth&) {}
  virtual void on_period(const PeriodTruth&) {}
};

/// How the simulator runs (not what it simulates: the bytes are the same).
struct SimulatorOptions {
  /// Integrate the next chunk in a worker thread while generate() reads the
  /// current one out through the photodiodes and the ADC: the two halves of
  /// the work on two cores, the same output bytes and truth. The truth sink
  /// is then called from the worker thread; set it (and no phase probe)
  /// before the first generate(), and call only generate() and stats()
  /// while it runs.
  bool pipelined = false;
};

struct SimulatorStats {
  std::int64_t samples = 0;
  std::int64_t clipped_samples = 0;   ///< handed-out ADC codes at a rail (counted per channel)
  std::int64_t crossings = 0;
};

class Simulator {
 public:
  explicit Simulator(const Scenario& scenario, SimulatorOptions options = {});
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Fill `interleaved` (ch1, ch2, ch1, ch2, ...; right-justified ADC codes)
  /// with the next size()/2 sample pairs. Any block size works; the output is
  /// the same bytes whatever the sizes of the calls.
  void generate(std::span<std::int16_t> interleaved);

  /// Optional: beat phase psi(t) - psi(0) (rad) at each generated sample is
  /// written here, one value per pair, for tests. Pass an empty span to stop.
  void set_phase_probe(std::span<double> psi_rad);

  void set_truth_sink(TruthSink* sink);

  const Scenario& scenario() const;
  const Derived& derived() const;
  SimulatorStats stats() const;
  std::int64_t total_samples() const;  ///< duration_s * fs, rounded

  /// Reference right-hand side for independent checks: W(t) (rad/s), the
  /// unperturbed beat rate at time t (dither plus input). Not used by the
  /// integrator's grid loop.
  double unperturbed_beat_rate(double t_s);
  double lockin_rad_per_s(double t_s) const;
  double lockin_phase_rad(double t_s) const;
  double initial_phase_rad() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rlg::sim
