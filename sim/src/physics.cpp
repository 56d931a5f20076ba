#include "rlg/sim/physics.hpp"

#include <algorithm>
#include <cmath>

#include "rlg/sim/fastmath.hpp"
#include "rlg/sim/units.hpp"

namespace rlg::sim {

namespace {
constexpr std::uint64_t kStreamDither = 1;
}  // namespace

DitherModel::DitherModel(const Scenario& s, double amplitude_rad)
    : f_hz_(s.dither_frequency_hz),
      w_(kTwoPi * s.dither_frequency_hz),
      a0_(amplitude_rad),
      sigma_(s.noise_injection_percent / 100.0),
      u0_(s.dither_initial_phase_deg / 360.0),
      model_(s.noise_model),
      outages_(s.dither_outages),
      rng_(s.seed, kStreamDither) {
  // The first half cycle that can be needed is the one before the start.
  const auto k_start = static_cast<std::int64_t>(std::llround(2.0 * u0_));
  first_k_ = next_k_ = k_start - 1;
}

double DitherModel::amplitude(std::int64_t k) {
  while (next_k_ <= k) {
    double n = normal_(rng_);
    n = std::clamp(n, -4.0, 4.0);
    double a = a0_ * (1.0 + sigma_ * n);
    if (!outages_.empty()) a *= outage_envelope((0.5 * static_cast<double>(next_k_) - u0_) / f_hz_);  // rate peak k
    ring_[static_cast<std::size_t>(next_k_ % kRing + kRing) % kRing] = a;
    ++next_k_;
    if (next_k_ - first_k_ > kRing) first_k_ = next_k_ - kRing;
  }
  // Time only moves forward; asking further back than the ring holds is a bug.
  if (k < first_k_) k = first_k_;
  return ring_[static_cast<std::size_t>(k % kRing + kRing) % kRing];
}

double DitherModel::outage_envelope(double t) const {
  // The level recovering since `from` from `level` with time constant `tau`.
  double from = 0.0, level = 1.0, tau = 1.0;
  auto recovered = [&](double x) { return 1.0 - (1.0 - level) * std::exp(-(x - from) / tau); };
  for (const DitherOutage& o : outages_) {
    if (t < o.start_s) break;
    const double at_start = recovered(o.start_s);
    if (t < o.start_s + o.duration_s) return at_start * std::exp(-(t - o.start_s) / o.ring_time_s);
    from = o.start_s + o.duration_s;
    level = at_start * std::exp(-o.duration_s / o.ring_time_s);
    tau = o.ring_time_s;
  }
  return recovered(t);
}

DitherState DitherModel::eval(std::int64_t k, double x, double sx, double cx) {
  return dither_shape(model_, w_, amplitude(k - 1), amplitude(k), (k & 1) ? -1.0 : 1.0, x, sx, cx);
}

long double DitherModel::cycles_at(std::int64_t g, double dt_s) const {
  return static_cast<long double>(u0_) +
         static_cast<long double>(g) * static_cast<long double>(dt_s) * static_cast<long double>(f_hz_);
}

DitherState DitherModel::at_time(double t_s) {
  const long double u = static_cast<long double>(u0_) + static_cast<long double>(t_s) * static_cast<long double>(f_hz_);
  const long double k_ld = std::floor(2.0L * u + 0.5L);
  const auto k = static_cast<std::int64_t>(k_ld);
  const double x = static_cast<double>((u - 0.5L * k_ld) * static_cast<long double>(kTwoPi));
  const auto sc = fastmath::sincos(x);
  return eval(k, x, sc.sin, sc.cos);
}

InputModel::InputModel(const Scenario& s, const Derived& d) {
  if (s.input_kind != InputKind::Profile) {
    rate0_ = d.input_rate_rad_per_s;
    return;
  }
  profile_ = s.profile;
  long double cum = 0.0L;
  for (std::size_t i = 0; i < profile_.size(); ++i) {
    t_.push_back(profile_[i].time_s);
    rate_.push_back(deg_per_h_to_rad_per_s(profile_[i].rate_deg_per_h));
  }
  // Angle at each knot relative to t = 0 (the first knot is at or before 0).
  cum_.resize(t_.size());
  cum_[0] = 0.0L;
  for (std::size_t i = 1; i < t_.size(); ++i) {
    const long double h = static_cast<long double>(t_[i]) - t_[i - 1];
    cum += 0.5L * h * (static_cast<long double>(rate_[i]) + rate_[i - 1]);
    cum_[i] = cum;
  }
  // Shift so that the angle is zero at t = 0.
  const long double at0 = angle_rad(0.0L);
  for (auto& c : cum_) c -= at0;
}

long double InputModel::angle_rad(long double t) const {
  if (profile_.empty()) return static_cast<long double>(rate0_) * t;
  const std::size_t n = t_.size();
  if (t >= t_[n - 1]) return cum_[n - 1] + static_cast<long double>(rate_[n - 1]) * (t - t_[n - 1]);
  // Segment search in long double, like the test above (a double conversion
  // could round t onto the last knot), and never past the last segment.
  const auto it = std::upper_bound(t_.begin(), t_.end(), t,
                                   [](long double a, double b) { return a < static_cast<long double>(b); });
  std::size_t i = it == t_.begin() ? 0 : static_cast<std::size_t>(it - t_.begin()) - 1;
  if (i + 1 >= n) i = n - 2;
  const long double h = static_cast<long double>(t_[i + 1]) - t_[i];
  const long double tau = t - t_[i];
  const long double slope = (static_cast<long double>(rate_[i + 1]) - rate_[i]) / h;
  return cum_[i] + rate_[i] * tau + 0.5L * slope * tau * tau;
}

double InputModel::rate_rad_per_s(double t) const {
  if (profile_.empty()) return rate0_;
  const std::size_t n = t_.size();
  if (t >= t_[n - 1]) return rate_[n - 1];
  const auto it = std::upper_bound(t_.begin(), t_.end(), t);
  std::size_t i = it == t_.begin() ? 0 : static_cast<std::size_t>(it - t_.begin()) - 1;
  if (i + 1 >= n) i = n - 2;
  const double f = (t - t_[i]) / (t_[i + 1] - t_[i]);
  return rate_[i] + f * (rate_[i + 1] - rate_[i]);
}

double InputModel::rate_slope_rad_per_s2(double t) const {
  if (profile_.empty()) return 0.0;
  const std::size_t n = t_.size();
  if (t >= t_[n - 1]) return 0.0;
  const auto it = std::upper_bound(t_.begin(), t_.end(), t);
  std::size_t i = it == t_.begin() ? 0 : static_cast<std::size_t>(it - t_.begin()) - 1;
  if (i + 1 >= n) i = n - 2;
  return (rate_[i + 1] - rate_[i]) / (t_[i + 1] - t_[i]);
}

}  // namespace rlg::sim
