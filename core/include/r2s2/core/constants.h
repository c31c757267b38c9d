#pragma once
// Mathematical and physical constants, unit conversions and dataset format limits: the one place they are
// defined (SI units throughout).
#include <cmath>

namespace r2s2 {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kDeg = kPi / 180.0;        // one degree in radians: angle_deg * kDeg is radians
inline constexpr double kRadToDeg = 180.0 / kPi;   // angle_rad * kRadToDeg is degrees
// ln 2: also the median of a unit-mean exponential, i.e. of a noise cell's power over its mean.
inline constexpr double kLn2 = 0.69314718055994530942;
inline constexpr double kSpeedOfLight = 299792458.0;  // m/s

// Power in watts of a level in dBm.
inline double dbm_to_watt(double dbm) { return std::pow(10.0, (dbm - 30.0) / 10.0); }

// Dataset frames are named by a 6-digit index (frames/NNNNNN.adc.npy): indices 0..kMaxFrameIndex.
inline constexpr int kMaxFrameIndex = 999999;

}  // namespace r2s2
