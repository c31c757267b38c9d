// Closed-form FMCW beat signals of ideal point scatterers (point_targets.h).
#include "r2s2/core/constants.h"
#include "r2s2/core/point_targets.h"

#include <array>
#include <cmath>
#include <complex>
#include <random>

#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

AdcCube point_target_cube(const RadarConfig& radar, const std::vector<PointScatterer>& targets,
                          const PointTargetCubeOptions& options) {
  radar.validate();
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const PointScatterer& t = targets[i];
    if (!std::isfinite(t.range_m) || !std::isfinite(t.velocity_mps) || !std::isfinite(t.azimuth_rad) ||
        !std::isfinite(t.elevation_rad) || !std::isfinite(t.amplitude) || !std::isfinite(t.phase_rad))
      throw Error("point targets: target " + std::to_string(i) + " has a non-finite parameter");
  }
  if (!(options.noise_power >= 0.0)) throw Error("point targets: noise_power must be non-negative");
  const auto va = radar.virtual_array();
  const auto& w = radar.waveform;
  const bool real = w.sampling == Sampling::Real;
  AdcCube cube(va.size(), w.chirp_loops_per_frame, w.samples_per_chirp);
  const std::size_t rows = va.size() * static_cast<std::size_t>(w.chirp_loops_per_frame);
  // Each target's unit direction, once, not per row: crop-sized frames have rows of only 32 samples.
  std::vector<std::array<double, 3>> direction(targets.size());
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const PointScatterer& t = targets[i];
    direction[i] = {std::sin(t.azimuth_rad) * std::cos(t.elevation_rad), std::sin(t.elevation_rad),
                    -std::cos(t.azimuth_rad) * std::cos(t.elevation_rad)};
  }
  parallel_for(rows, options.threads, [&](std::size_t r0, std::size_t r1) {
    for (std::size_t row = r0; row < r1; ++row) {
      const std::size_t ch = row / w.chirp_loops_per_frame, loop = row % w.chirp_loops_per_frame;
      const double t_chirp = static_cast<double>(loop) * radar.loop_period_s() + va[ch].tdm_slot * radar.chirp_period_s();
      cfloat* out = cube.row(ch, loop);
      for (std::size_t i = 0; i < targets.size(); ++i) {
        const PointScatterer& t = targets[i];
        const auto& u = direction[i];
        const auto& p = va[ch].position_m;
        const double offset = -(p[0] * u[0] + p[1] * u[1] + p[2] * u[2]);
        // With t_fast = t0 + s / fs the delay is tau0 + beta s, so the beat phase
        // 2 pi (f0 tau + slope tau t_fast) + phi is exactly quadratic in s: a + b s + c s^2. It is
        // accumulated by phasor recurrence (two complex products per sample instead of a sine and a
        // cosine), with the exact phasor recomputed every kResync samples so rounding cannot build up.
        const double t0 = w.adc_start_time_s, fs = w.sample_rate_hz, f0 = w.start_frequency_hz, k = w.chirp_slope_hz_per_s;
        const double tau0 = (2.0 * (t.range_m + t.velocity_mps * (t_chirp + t0)) + offset) / kSpeedOfLight;
        const double beta = 2.0 * t.velocity_mps / (kSpeedOfLight * fs);
        const double a = 2.0 * kPi * (f0 * tau0 + k * tau0 * t0) + t.phase_rad;
        const double b = 2.0 * kPi * (f0 * beta + k * tau0 / fs + k * beta * t0);
        const double c = 2.0 * kPi * k * beta / fs;
        constexpr int kResync = 32;
        const std::complex<double> step2 = std::polar(1.0, 2.0 * c);
        std::complex<double> z, dz;
        for (int s = 0; s < w.samples_per_chirp; ++s) {
          if (s % kResync == 0) {
            const double sd = static_cast<double>(s);
            z = std::polar(t.amplitude, a + b * sd + c * sd * sd);
            dz = std::polar(1.0, b + c * (2.0 * sd + 1.0));
          }
          out[s] += real ? cfloat(static_cast<float>(z.real()), 0.0f)
                         : cfloat(static_cast<float>(z.real()), static_cast<float>(z.imag()));
          z *= dz;
          dz *= step2;
        }
      }
    }
  });
  if (options.noise_power > 0) {
    // Sequential draw so the noise is identical for any thread count.
    std::mt19937_64 rng(options.seed);
    std::normal_distribution<double> g(0.0, std::sqrt(real ? options.noise_power : options.noise_power / 2));
    for (std::size_t i = 0; i < cube.size(); ++i)
      cube.data()[i] += cfloat(static_cast<float>(g(rng)), real ? 0.0f : static_cast<float>(g(rng)));
  }
  return cube;
}

std::vector<PointScatterer> demo_point_targets(const RadarConfig& radar) {
  const double rmax = radar.max_range_m(), vmax = radar.max_velocity_mps();
  const double deg = kPi / 180.0;
  // (range fraction, velocity fraction, azimuth deg, amplitude)
  const double table[][4] = {{0.15, 0.0, 0.0, 1.0},   {0.3, -0.4, -20.0, 0.5}, {0.45, 0.25, 15.0, 0.7},
                             {0.6, 0.0, -35.0, 0.4},  {0.6, 0.0, 30.0, 0.4},   {0.75, -0.6, 5.0, 0.3},
                             {0.75, -0.6, 12.0, 0.3}, {0.9, 0.5, -8.0, 0.25}};
  std::vector<PointScatterer> out;
  for (const auto& row : table) {
    PointScatterer p;
    p.range_m = row[0] * rmax;
    p.velocity_mps = row[1] * vmax;
    p.azimuth_rad = row[2] * deg;
    p.amplitude = row[3];
    p.phase_rad = 0.7 * static_cast<double>(out.size());
    out.push_back(p);
  }
  return out;
}

}  // namespace r2s2
