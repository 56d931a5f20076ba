#include "rlg/fw/fixed.hpp"

namespace rlg::fw {

namespace {
// atan(z) / (2 pi) = sum c_k z^(2k+1) on [0, 1], c_k in q31 (fit: see tests).
constexpr std::int64_t kAtanQ31[7] = {341781310, -113872993, 67699711, -45229237, 27213765, -11485057, 2328041};
}  // namespace

bam_t atan2_bam(std::int32_t y, std::int32_t x) {
  const std::int64_t ax0 = x < 0 ? -static_cast<std::int64_t>(x) : x;
  const std::int64_t ay0 = y < 0 ? -static_cast<std::int64_t>(y) : y;
  if (ax0 == 0 && ay0 == 0) return 0;
  const bool swap = ay0 > ax0;
  const std::int64_t num = swap ? ax0 : ay0;
  const std::int64_t den = swap ? ay0 : ax0;
  // z = num/den in [0, 1], q31. num <= 2^31, so num << 31 < 2^62.
  const std::int64_t z = (num << 31) / den;
  const std::int64_t z2 = (z * z) >> 31;
  std::int64_t acc = kAtanQ31[6];
  for (int k = 5; k >= 0; --k) acc = ((acc * z2) >> 31) + kAtanQ31[k];
  // Turn fraction in [0, 1/8], q31 -> bam (x 2).
  std::uint32_t a = static_cast<std::uint32_t>(((acc * z) >> 31) << 1);
  if (swap) a = 0x40000000U - a;   // pi/2 - a
  if (x < 0) a = 0x80000000U - a;  // pi - a
  if (y < 0) a = 0U - a;           // -a
  return a;
}

void sincos_bam(bam_t angle, q30_t& s, q30_t& c) {
  // Octant: the nearest multiple of pi/2 and the remainder r in [-pi/4, pi/4).
  const std::uint32_t quadrant = (angle + 0x20000000U) >> 30;
  const auto rem = static_cast<std::int32_t>(angle - (quadrant << 30));  // [-2^29, 2^29): [-pi/4, pi/4)
  // r in rad, q30: rem * 2 pi / 2^32 = rem * (pi / 2^31); pi in q29.
  constexpr std::int64_t kPiQ29 = 1686629713LL;  // pi * 2^29
  const std::int64_t r = (static_cast<std::int64_t>(rem) * kPiQ29) >> 30;  // q30 rad, |r| <= 0.786
  const std::int64_t r2 = (r * r) >> 30;
  // sin r = r (1 - r^2/6 (1 - r^2/20 (1 - r^2/42 (1 - r^2/72))))
  std::int64_t ps = kQ30One - r2 / 72;
  ps = kQ30One - ((r2 * ps) >> 30) / 42;
  ps = kQ30One - ((r2 * ps) >> 30) / 20;
  ps = kQ30One - ((r2 * ps) >> 30) / 6;
  const std::int64_t sr = (r * ps) >> 30;
  // cos r = 1 - r^2/2 (1 - r^2/12 (1 - r^2/30 (1 - r^2/56 (1 - r^2/90))))
  std::int64_t pc = kQ30One - r2 / 90;
  pc = kQ30One - ((r2 * pc) >> 30) / 56;
  pc = kQ30One - ((r2 * pc) >> 30) / 30;
  pc = kQ30One - ((r2 * pc) >> 30) / 12;
  const std::int64_t cr = kQ30One - ((r2 * pc) >> 30) / 2;
  switch (quadrant & 3U) {
    case 0: s = static_cast<q30_t>(sr); c = static_cast<q30_t>(cr); break;
    case 1: s = static_cast<q30_t>(cr); c = static_cast<q30_t>(-sr); break;
    case 2: s = static_cast<q30_t>(-sr); c = static_cast<q30_t>(-cr); break;
    default: s = static_cast<q30_t>(-cr); c = static_cast<q30_t>(sr); break;
  }
}

std::uint32_t isqrt64(std::uint64_t v) {
  std::uint64_t res = 0;
  std::uint64_t bit = 1ULL << 62;
  while (bit > v) bit >>= 2;
  while (bit != 0) {
    if (v >= res + bit) {
      v -= res + bit;
      res = (res >> 1) + bit;
    } else {
      res >>= 1;
    }
    bit >>= 2;
  }
  return static_cast<std::uint32_t>(res);
}

}  // namespace rlg::fw
