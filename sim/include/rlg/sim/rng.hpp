// Random numbers for the simulator: xoshiro256++ (Blackman & Vigna) seeded
// through splitmix64, and a ziggurat normal generator (Marsaglia & Tsang,
// 256 layers). Both are specified bit for bit here, so a seed gives the same
// stream on every platform and library version (std::normal_distribution
// does not promise that).
#pragma once

#include <array>
#include <cstdint>

namespace rlg::sim {

/// splitmix64 step: used to expand one seed into independent streams.
inline std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

class Xoshiro256pp {
 public:
  using result_type = std::uint64_t;
  /// Stream `stream` of seed `seed`: different streams are independent.
  Xoshiro256pp(std::uint64_t seed, std::uint64_t stream);
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return ~result_type{0}; }
  result_type operator()() {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform double in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_{};
};

/// Standard normal variates by the ziggurat method. The tables are built once
/// (first use) from exp/log/sqrt; ~99% of draws take one random word, one
/// multiply and one compare.
class NormalZiggurat {
 public:
  NormalZiggurat();
  double operator()(Xoshiro256pp& g) {
    const std::uint64_t u = g();
    const std::uint64_t layer = u & 0xFFU;
    // 53-bit signed uniform in [-1, 1) from the bits above the layer index.
    const double v = static_cast<double>(static_cast<std::int64_t>(u) >> 11) * 0x1.0p-52;
    const double x = v * x_[layer];
    const double ax = x < 0 ? -x : x;
    if (ax < x_[layer + 1]) return x;
    return slow_path(g, layer, x);
  }

 private:
  static constexpr int kLayers = 256;
  double slow_path(Xoshiro256pp& g, std::uint64_t layer, double x);
  // x_[i]: right edge of layer i (x_[0] is the base layer's equivalent width,
  // x_[1] the start of the tail, x_[256] = 0); f_[i] = exp(-x_[i]^2 / 2).
  std::array<double, kLayers + 1> x_{};
  std::array<double, kLayers + 1> f_{};
};

}  // namespace rlg::sim
