#pragma once
// Closed-form FMCW cubes of ideal point scatterers (docs/conventions.md signal model), for demos, benchmarks
// and quick checks without the ray tracer.
#include <cstdint>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

struct PointScatterer {
  double range_m = 10.0;        // m, at the start of the frame
  double velocity_mps = 0.0;    // m/s, radial, positive receding
  double azimuth_rad = 0.0;     // rad, positive toward +X
  double elevation_rad = 0.0;   // rad, positive toward +Y
  double amplitude = 1.0;       // ADC units (linear amplitude of the beat tone)
  double phase_rad = 0.0;       // rad, carrier phase offset
};

struct PointTargetCubeOptions {
  double noise_power = 0.0;     // ADC units^2 per sample; complex circular (real part only for real sampling)
  std::uint64_t seed = 1;       // noise seed
  int threads = 0;              // 0 = all cores
};

// Exact beat signal: range migration within and across chirps, TDM firing times, virtual-element phases.
AdcCube point_target_cube(const RadarConfig& radar, const std::vector<PointScatterer>& targets,
                          const PointTargetCubeOptions& options = {});

// A fixed, documented demo scene for `r2s2 process`/`r2s2 demo` when no cube is given: a few targets
// spread over the radar's range, velocity and azimuth span, at 30-50 dB SNR.
std::vector<PointScatterer> demo_point_targets(const RadarConfig& radar);

}  // namespace r2s2
