#include "rlg/sim/rng.hpp"

#include <cmath>

namespace rlg::sim {

Xoshiro256pp::Xoshiro256pp(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t x = seed ^ (0xD1B54A32D192ED03ULL * (stream + 1));
  for (auto& w : s_) w = splitmix64(x);
}

namespace {
constexpr double kR = 3.6541528853610088;  // start of the tail (256 layers)
constexpr double kV = 4.92867323399e-3;    // area of each layer
}  // namespace

NormalZiggurat::NormalZiggurat() {
  auto pdf = [](double v) { return std::exp(-0.5 * v * v); };
  x_[0] = kV / pdf(kR);
  x_[1] = kR;
  for (int i = 1; i < kLayers - 1; ++i) {
    x_[static_cast<std::size_t>(i + 1)] =
        std::sqrt(-2.0 * std::log(kV / x_[static_cast<std::size_t>(i)] + pdf(x_[static_cast<std::size_t>(i)])));
  }
  x_[kLayers] = 0.0;
  for (std::size_t i = 0; i <= kLayers; ++i) f_[i] = pdf(x_[i]);
  f_[0] = 0.0;  // unused: layer 0 goes to the tail
}

double NormalZiggurat::slow_path(Xoshiro256pp& g, std::uint64_t layer, double x) {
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
    const double y = f_[layer] + g.uniform() * (f_[layer + 1] - f_[layer]);
    if (y < std::exp(-0.5 * x * x)) return x;
    // Rejected: draw again.
    const std::uint64_t u = g();
    layer = u & 0xFFU;
    const double v = static_cast<double>(static_cast<std::int64_t>(u) >> 11) * 0x1.0p-52;
    x = v * x_[layer];
    if (std::fabs(x) < x_[layer + 1]) return x;
  }
}

}  // namespace rlg::sim
