// The lock-in compensation (paper eq. 6): G = X - a Y - b Z, in fixed point.
//
// a and b come from a calibration (rlg-calib) in Q.40 counts per sample
// unit. Scaling: |a_q40| < 2^31 (|a| < 2e-3), |Y_q16| < 2^32 per record
// (65,000 sample units: 1 s at 718 crossings of S ~ 100), products < 2^63;
// the sum >> 32 is Q.24 counts, like X.
#pragma once

#include <cstdint>

namespace rlg::fw {

struct CompensationConfig {
  std::int64_t a_q40 = 0;  ///< a * 2^40, counts per sample unit
  std::int64_t b_q40 = 0;
  bool enabled = false;    ///< false: G = X
};

/// G in counts Q.24 from X (Q.24 counts) and Y, Z (Q.16 sample units).
inline std::int64_t compensate(const CompensationConfig& c, std::int64_t x_q24, std::int64_t y_q16, std::int64_t z_q16) {
  if (!c.enabled) return x_q24;
  return x_q24 - ((c.a_q40 * y_q16 + c.b_q40 * z_q16) >> 32);
}

}  // namespace rlg::fw
