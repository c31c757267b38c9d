#pragma once
// Shared helpers for core tests: analytic cubes written from closed-form FMCW physics (independent of sim/).
#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "r2s2/core/array.h"
#include "r2s2/core/error.h"
#include "r2s2/core/radar_config.h"

namespace r2s2::test {

// The message of the r2s2::Error that f throws, or "" when it throws none.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

inline std::string source_dir() {
  const char* env = std::getenv("R2S2_SOURCE_DIR");
  return env ? env : R2S2_SOURCE_DIR;
}
inline std::string preset(const std::string& name) { return source_dir() + "/configs/radars/" + name + ".json"; }

struct PointTarget {
  double range_m = 10.0;
  double velocity_mps = 0.0;  // radial, positive receding
  double azimuth_rad = 0.0;   // positive toward +X
  double elevation_rad = 0.0;
  double amplitude = 1.0;
  double phase_rad = 0.0;
};

// Beat signal of ideal point targets: phase 2*pi*(f_start tau + slope tau t) with tau the round-trip delay
// to each virtual element (tx + rx phase centres), the Tx firing time of each TDM slot, and real or complex
// sampling as the config says. Far field.
inline void add_point_target(AdcCube& cube, const RadarConfig& cfg, const PointTarget& t) {
  const double pi = 3.14159265358979323846;
  const auto va = cfg.virtual_array();
  const double ux = std::sin(t.azimuth_rad) * std::cos(t.elevation_rad), uy = std::sin(t.elevation_rad),
               uz = -std::cos(t.azimuth_rad) * std::cos(t.elevation_rad);
  const auto& w = cfg.waveform;
  for (std::size_t ch = 0; ch < va.size(); ++ch) {
    const auto& p = va[ch].position_m;
    const double path_offset = -(p[0] * ux + p[1] * uy + p[2] * uz);  // virtual element toward target shortens path
    for (int l = 0; l < w.chirp_loops_per_frame; ++l) {
      const double t_chirp = l * cfg.loop_period_s() + va[ch].tdm_slot * cfg.chirp_period_s();
      for (int s = 0; s < w.samples_per_chirp; ++s) {
        const double t_fast = w.adc_start_time_s + s / w.sample_rate_hz;
        const double range = t.range_m + t.velocity_mps * (t_chirp + t_fast);
        const double tau = (2.0 * range + path_offset) / kSpeedOfLight;
        const double phase = 2.0 * pi * (w.start_frequency_hz * tau + w.chirp_slope_hz_per_s * tau * t_fast) + t.phase_rad;
        if (w.sampling == Sampling::Complex)
          cube(ch, l, s) += cfloat(static_cast<float>(t.amplitude * std::cos(phase)), static_cast<float>(t.amplitude * std::sin(phase)));
        else
          cube(ch, l, s) += cfloat(static_cast<float>(t.amplitude * std::cos(phase)), 0.0f);
      }
    }
  }
}

inline AdcCube empty_cube(const RadarConfig& cfg) {
  return AdcCube(cfg.num_virtual_channels(), cfg.waveform.chirp_loops_per_frame, cfg.waveform.samples_per_chirp);
}

// Adds circular complex white noise of the given per-sample power (real part only for real sampling).
inline void add_noise(AdcCube& cube, const RadarConfig& cfg, double power, unsigned seed) {
  std::mt19937_64 rng(seed);
  const bool real = cfg.waveform.sampling == Sampling::Real;
  std::normal_distribution<double> g(0.0, std::sqrt(real ? power : power / 2));
  for (std::size_t i = 0; i < cube.size(); ++i)
    cube.data()[i] += cfloat(static_cast<float>(g(rng)), real ? 0.0f : static_cast<float>(g(rng)));
}

}  // namespace r2s2::test
