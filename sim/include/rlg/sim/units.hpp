// Physical constants and unit conversions used by the simulator.
// Every quantity at an API boundary carries its unit in its name.
#pragma once

#include <numbers>

namespace rlg::sim {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;

inline constexpr double kRadPerDeg = kPi / 180.0;
inline constexpr double kRadPerArcsec = kPi / (180.0 * 3600.0);
inline constexpr double kSecondsPerHour = 3600.0;

/// Earth's sidereal rotation rate (WGS-84), rad/s.
inline constexpr double kEarthRate_rad_per_s = 7.2921150e-5;

/// deg/h -> rad/s
constexpr double deg_per_h_to_rad_per_s(double v) { return v * kRadPerDeg / kSecondsPerHour; }
/// rad/s -> deg/h
constexpr double rad_per_s_to_deg_per_h(double v) { return v / kRadPerDeg * kSecondsPerHour; }
/// Angle random walk: deg/sqrt(h) -> rad/sqrt(s)
constexpr double arw_deg_rt_h_to_rad_rt_s(double v) { return v * kRadPerDeg / 60.0; }
/// Angle random walk: rad/sqrt(s) -> deg/sqrt(h)
constexpr double arw_rad_rt_s_to_deg_rt_h(double v) { return v / kRadPerDeg * 60.0; }

}  // namespace rlg::sim
