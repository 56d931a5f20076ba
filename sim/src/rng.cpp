#include "rlg/sim/rng.hpp"

#include <cmath>

namespace rlg::sim {

Xoshiro256pp::Xoshiro256pp(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t x = seed ^ (0xD1B54A32D192ED03ULL * (stream + 1));
  for (auto& w : s_) w = splitmix64(x);
}

namespace {

constexpr int kLayers = 256;
constexpr double kR = 3.6541528853610088;        // start of the tail
constexpr double kV = 4.92867323399e-3;          // area of each layer

struct ZigguratTables {
  // x[i]: right edge of layer i (x[0] is the base layer's equivalent width,
  // x[1] = kR, x[kLayers] = 0); f[i] = exp(-x[i]^2/2).
  std::array<double, kLayers + 1> x{};
  std::array<double, kLayers + 1> f{};
  ZigguratTables() {
    auto pdf = [](double v) { return std::exp(-0.5 * v * v); };
    x[0] = kV / pdf(kR);
    x[1] = kR;
    for (int i = 1; i < kLayers - 1; ++i) {
      x[i + 1] = std::sqrt(-2.0 * std::log(kV / x[i] + pdf(x[i])));
    }
    x[kLayers] = 0.0;
    for (int i = 0; i <= kLayers; ++i) f[i] = pdf(x[i]);
    f[0] = 0.0;  // unused
  }
};

const ZigguratTables& tables() {
  static const ZigguratTables t;
  return t;
}

}  // namespace

double NormalZiggurat::operator()(Xoshiro256pp& g) {
  const auto& t = tables();
  const std::uint64_t u = g();
  const std::uint64_t layer = u & 0xFFU;
  // 53-bit signed uniform in (-1, 1) from the remaining bits.
  const double v = static_cast<double>(static_cast<std::int64_t>(u) >> 11) * 0x1.0p-52;
  const double x = v * t.x[layer];
  if (std::fabs(x) < t.x[layer + 1]) return x;
  return slow_path(g, layer, x);
}

double NormalZiggurat::slow_path(Xoshiro256pp& g, std::uint64_t layer, double x) {
  const auto& t = tables();
  for (;;) {
    if (layer == 0) {
      // Tail beyond kR (Marsaglia 1964).
      double xt = 0.0;
      double yt = 0.0;
      do {
        xt = -std::log(1.0 - g.uniform()) / kR;
        yt = -std::log(1.0 - g.uniform());
      } while (yt + yt < xt * xt);
      return x > 0 ? kR + xt : -(kR + xt);
    }
    const double y = t.f[layer] + g.uniform() * (t.f[layer + 1] - t.f[layer]);
    if (y < std::exp(-0.5 * x * x)) return x;
    // Rejected: draw again.
    const std::uint64_t u = g();
    layer = u & 0xFFU;
    const double v = static_cast<double>(static_cast<std::int64_t>(u) >> 11) * 0x1.0p-52;
    x = v * t.x[layer];
    if (std::fabs(x) < t.x[layer + 1]) return x;
  }
}

}  // namespace rlg::sim
