#include "r2s2/core/point_targets.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "r2s2/core/constants.h"
#include "r2s2/core/radar_config.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// point_target_cube accumulates the beat phase by recurrence. Its samples are float, so they round to about
// 6e-8 of the amplitude; the recurrence itself (double, resynchronised every 32 samples) adds below 1e-12.
// 1e-5 of the amplitude is loose for both and still fails any wrong phase term (a one-sample timing error
// alone moves the phase by tenths of a radian).
constexpr double kBeatTolerance = 1e-5;

// The exact beat signal of one target at one sample, written out term by term (the closed form the cube must hold).
std::complex<double> beat(const RadarConfig& radar, const PointScatterer& t, int ch, int loop, int s) {
  const auto va = radar.virtual_array();
  const auto& w = radar.waveform;
  const double t_chirp = loop * radar.loop_period_s() + va[ch].tdm_slot * radar.chirp_period_s();
  const double t_fast = w.adc_start_time_s + s / w.sample_rate_hz;
  const auto& p = va[ch].position_m;
  const double ux = std::sin(t.azimuth_rad) * std::cos(t.elevation_rad), uy = std::sin(t.elevation_rad),
               uz = -std::cos(t.azimuth_rad) * std::cos(t.elevation_rad);
  const double tau = (2.0 * (t.range_m + t.velocity_mps * (t_chirp + t_fast)) - (p[0] * ux + p[1] * uy + p[2] * uz)) /
                     kSpeedOfLight;
  return std::polar(t.amplitude, 2.0 * kPi * (w.start_frequency_hz * tau + w.chirp_slope_hz_per_s * tau * t_fast) + t.phase_rad);
}

TEST(PointTargets, CubeIsTheClosedFormBeatSignal) {
  for (const char* name : {"paper-16ch", "awr1843-usrr"}) {
    for (const bool complex_sampling : {false, true}) {
      RadarConfig radar = load_radar_config(test::preset(name));
      radar.waveform.sampling = complex_sampling ? Sampling::Complex : Sampling::Real;
      // Fast, off-axis targets: range migration, Doppler and the TDM firing delay all enter the phase.
      std::vector<PointScatterer> targets(2);
      targets[0].range_m = 0.37 * radar.max_range_m();
      targets[0].velocity_mps = 0.83 * radar.max_velocity_mps();
      targets[0].azimuth_rad = 0.4;
      targets[0].phase_rad = 1.1;
      targets[1].range_m = 0.71 * radar.max_range_m();
      targets[1].velocity_mps = -0.55 * radar.max_velocity_mps();
      targets[1].azimuth_rad = -0.2;
      targets[1].elevation_rad = 0.05;
      targets[1].amplitude = 0.3;
      PointTargetCubeOptions o;
      o.threads = 2;
      const AdcCube cube = point_target_cube(radar, targets, o);
      double worst = 0;
      for (std::size_t ch = 0; ch < cube.dim(0); ch += 3)
        for (std::size_t loop = 0; loop < cube.dim(1); loop += 7)
          for (std::size_t s = 0; s < cube.dim(2); ++s) {
            const int c = static_cast<int>(ch), l = static_cast<int>(loop), k = static_cast<int>(s);
            std::complex<double> want = beat(radar, targets[0], c, l, k) + beat(radar, targets[1], c, l, k);
            if (!complex_sampling) want = want.real();
            const std::complex<double> got(cube(ch, loop, s).real(), cube(ch, loop, s).imag());
            worst = std::max(worst, std::abs(got - want));
          }
      EXPECT_LT(worst, kBeatTolerance) << name << (complex_sampling ? " complex" : " real");
    }
  }
}

}  // namespace
}  // namespace r2s2
