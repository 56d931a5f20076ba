// ADC sources for the signal plausibility tests: pure noise, and a source
// that rewires another one's channels (swapped, one inverted, one replaced
// by noise or held at a rail) as a miswired or broken front end would.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <span>

#include "rlg/hal/adc_source.hpp"

namespace rlg::test {

/// White noise on both channels, no interferometer signal: uniform over the
/// whole code range (`sigma_codes` 0) or Gaussian about `mean_codes`,
/// clipped to the range.
class NoiseSource {
 public:
  NoiseSource(double fs, int bits, std::uint64_t pairs, double sigma_codes, std::uint32_t seed, double mean_codes = 0)
      : fs_(fs), bits_(bits), total_(pairs), sigma_(sigma_codes), mean_(mean_codes), g_(seed) {}
  hal::AdcRead read(std::span<std::int16_t> buf) {
    hal::AdcRead r;
    r.first_sample = next_;
    const std::uint64_t room = buf.size() / 2, left = total_ - next_;
    r.pairs = static_cast<std::uint32_t>(left < room ? left : room);
    const double hi = std::ldexp(1.0, bits_ - 1) - 1, lo = -hi - 1;
    std::uniform_int_distribution<int> u(static_cast<int>(lo), static_cast<int>(hi));
    std::normal_distribution<double> n(mean_, sigma_ > 0 ? sigma_ : 1.0);
    for (std::uint32_t i = 0; i < 2 * r.pairs; ++i) {
      buf[i] = static_cast<std::int16_t>(sigma_ > 0 ? std::lround(std::fmin(hi, std::fmax(lo, n(g_)))) : u(g_));
    }
    next_ += r.pairs;
    r.end = next_ >= total_;
    return r;
  }
  double sample_rate_hz() const { return fs_; }
  int bits() const { return bits_; }
  std::int64_t total_pairs() const { return static_cast<std::int64_t>(total_); }

 private:
  double fs_;
  int bits_;
  std::uint64_t total_, next_ = 0;
  double sigma_, mean_;
  std::mt19937_64 g_;
};
static_assert(hal::AdcSource<NoiseSource>);

/// How a front end can be miswired or broken.
enum class Wiring {
  Normal,
  Swapped,       ///< ch1 <-> ch2
  Ch1Inverted,   ///< ch1 -> -ch1
  Ch2Inverted,   ///< ch2 -> -ch2
  Rotated,       ///< ch1 <- ch2, ch2 <- -ch1: swapped and one inverted, a rotation by 90 deg (orientation kept)
  Ch2Noise,      ///< ch2 replaced by uniform noise over the code range
  Ch1AtRail,     ///< ch1 stuck at the top rail
  Ch2Dead,       ///< ch2 stuck at one code (0)
};

/// `Src` with its channels rewired from stream sample `from` on (0: from the
/// start). Inverting clips -code_min to code_max, as an inverting amplifier
/// in front of the ADC would.
template <hal::AdcSource Src>
class RewiredSource {
 public:
  RewiredSource(Src& src, Wiring w, std::uint64_t from = 0, std::uint32_t seed = 7)
      : src_(src), w_(w), from_(from), g_(seed) {}
  hal::AdcRead read(std::span<std::int16_t> buf) {
    const hal::AdcRead r = src_.read(buf);
    const int hi = (1 << (src_.bits() - 1)) - 1, lo = -hi - 1;
    std::uniform_int_distribution<int> u(lo, hi);
    const auto inv = [hi](std::int16_t v) { return static_cast<std::int16_t>(-v > hi ? hi : -v); };
    for (std::uint32_t i = 0; i < r.pairs; ++i) {
      if (r.first_sample + i < from_) continue;
      std::int16_t& a = buf[2 * i];
      std::int16_t& b = buf[2 * i + 1];
      switch (w_) {
        case Wiring::Normal: break;
        case Wiring::Swapped: { const std::int16_t t = a; a = b; b = t; break; }
        case Wiring::Ch1Inverted: a = inv(a); break;
        case Wiring::Ch2Inverted: b = inv(b); break;
        case Wiring::Rotated: { const std::int16_t t = a; a = b; b = inv(t); break; }
        case Wiring::Ch2Noise: b = static_cast<std::int16_t>(u(g_)); break;
        case Wiring::Ch1AtRail: a = static_cast<std::int16_t>(hi); break;
        case Wiring::Ch2Dead: b = 0; break;
      }
    }
    return r;
  }
  double sample_rate_hz() const { return src_.sample_rate_hz(); }
  int bits() const { return src_.bits(); }
  std::int64_t total_pairs() const { return src_.total_pairs(); }

 private:
  Src& src_;
  Wiring w_;
  std::uint64_t from_;
  std::mt19937_64 g_;
};

}  // namespace rlg::test
