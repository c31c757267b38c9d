// Analytic plane-wave frames for the curriculum (curriculum.h), through the dataset's own chain.
#include "r2s2/train/curriculum.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "r2s2/core/beamform.h"
#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/train/data.h"
#include "r2s2/train/partition.h"

namespace r2s2::train {

namespace {

// Portable uniform and Gaussian draws from a splitmix64 stream (std distributions differ between libraries).
struct Stream {
  std::uint64_t state;
  double uniform() {  // [0, 1)
    state += 0x9E3779B97F4A7C15ULL;
    return unit_interval(mix64(state));
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int integer(int lo, int hi) { return lo + static_cast<int>(uniform_below(state, static_cast<std::uint64_t>(hi - lo + 1))); }
  // Box-Muller; 1 - u keeps the log finite. Each (u, v) pair gives two independent draws, the second kept
  // for the next call (the noise of a frame is most of the cost of making it).
  double gaussian() {
    if (has_spare) {
      has_spare = false;
      return spare;
    }
    const double u = 1.0 - uniform(), v = uniform();
    const double r = std::sqrt(-2.0 * std::log(u));
    spare = r * std::sin(kTwoPi * v);
    has_spare = true;
    return r * std::cos(kTwoPi * v);
  }
  double spare = 0;
  bool has_spare = false;
};

constexpr std::uint64_t kNoiseStream = 0x6e6f697365ULL;  // "noise"

// Nearest range a cell can hold: echoes closer than a few bins sit in the DC/leakage region of real radars.
constexpr double kMinRangeFraction = 0.05;
// Farthest: the range FFT's last bins carry the anti-aliasing roll-off on real hardware.
constexpr double kMaxRangeFraction = 0.9;

}  // namespace

AnalyticScene draw_analytic_scene(const RadarConfig& radar, const CurriculumConfig& c, std::uint64_t seed) {
  Stream s{mix64(seed), 0, false};
  AnalyticScene scene;
  scene.snr_db = s.uniform(c.snr_db_min, c.snr_db_max);
  const double max_az = (c.max_azimuth_deg > 0 ? c.max_azimuth_deg : 0.5 * radar.antenna.azimuth_fov_deg) * kDeg;
  const double vmax = radar.max_velocity_mps();
  // The window the locations are drawn in (range m, velocity m/s); draws only when a region is set, so the
  // draws of configs without one stay as they were.
  double r_lo = kMinRangeFraction * radar.max_range_m(), r_hi = kMaxRangeFraction * radar.max_range_m();
  double v_lo = -vmax, v_hi = vmax;
  if (c.region_range_bins > 0) {
    const double width = std::min(r_hi - r_lo, c.region_range_bins * radar.range_resolution_m());
    r_lo = s.uniform(r_lo, r_hi - width);
    r_hi = r_lo + width;
  }
  if (c.region_doppler_bins > 0) {
    const double width = std::min(v_hi - v_lo, c.region_doppler_bins * radar.velocity_resolution_mps());
    v_lo = s.uniform(v_lo, v_hi - width);
    v_hi = v_lo + width;
  }
  // One wave at a location; its carrier phase is drawn last, after the caller's azimuth and level draws.
  const auto add_wave = [&](double range, double velocity, double azimuth_rad, double below_db) {
    PointScatterer p;
    p.range_m = range;
    p.velocity_mps = velocity;
    p.azimuth_rad = azimuth_rad;
    p.amplitude = std::pow(10.0, -below_db / 20.0);
    p.phase_rad = s.uniform(0.0, kTwoPi);
    scene.targets.push_back(p);
  };
  const int clusters = s.integer(1, c.max_clusters);
  for (int k = 0; k < clusters; ++k) {
    const double range = s.uniform(r_lo, r_hi);
    const double velocity = s.uniform(v_lo, v_hi);
    // The pair draw consumes the stream only when pairs are on, so the draws of older configs stay as they were.
    if (c.pair_fraction > 0 && s.uniform() < c.pair_fraction) {
      const double sep = s.uniform(c.pair_min_separation_deg, c.pair_max_separation_deg) * kDeg;
      const double centre_max = std::max(0.0, max_az - 0.5 * sep);
      const double centre = s.uniform(-centre_max, centre_max);
      const double first_db = k == 0 ? 0.0 : s.uniform(0.0, c.weaker_db_max);
      const double second_db = first_db + s.uniform(0.0, c.pair_weaker_db_max);
      const double side = s.uniform() < 0.5 ? -1.0 : 1.0;  // which of the two is the weaker one
      add_wave(range, velocity, centre + 0.5 * side * sep, first_db);
      add_wave(range, velocity, centre - 0.5 * side * sep, second_db);
      continue;
    }
    const int waves = s.integer(1, c.max_waves);
    for (int w = 0; w < waves; ++w) {
      const double azimuth = s.uniform(-max_az, max_az);
      add_wave(range, velocity, azimuth, (k == 0 && w == 0) ? 0.0 : s.uniform(0.0, c.weaker_db_max));
    }
  }
  return scene;
}

RadarConfig crop_sized_radar(const RadarConfig& radar, int range_bins, int doppler_bins) {
  RadarConfig r = radar;
  r.name = radar.name + "-crop";
  r.waveform.samples_per_chirp = radar.waveform.sampling == Sampling::Real ? 2 * range_bins : range_bins;
  r.waveform.chirp_loops_per_frame = doppler_bins;
  r.validate();
  return r;
}

RangeDopplerCube analytic_ula_range_doppler(const FrameSource& source, const AnalyticFrames& analytic,
                                            std::uint64_t seed) {
  const RadarConfig& radar = analytic.radar ? *analytic.radar : source.manifest().radar;
  const auto ula_range_doppler = [&](const AdcCube& adc) {
    return analytic.processor ? extract_ula(analytic.processor->process(adc), radar) : source.ula_range_doppler(adc);
  };
  const AnalyticScene scene = draw_analytic_scene(radar, analytic.config, seed);
  PointTargetCubeOptions po;
  po.threads = 1;  // the loader parallelises over samples
  // Device errors act on the beat tone's amplitude and phase: for a real-sampling radar, the analytic
  // (complex) tone times the error, then its real part, as a real receiver would record it.
  const bool real = radar.waveform.sampling == Sampling::Real;
  RadarConfig complex_radar = radar;
  complex_radar.waveform.sampling = Sampling::Complex;
  AdcCube echoes = point_target_cube(complex_radar, scene.targets, po);

  const DeviceErrors& dev = analytic.device;
  const std::size_t channels = echoes.dim(0), per_channel = echoes.dim(1) * echoes.dim(2);
  for (std::size_t ch = 0; ch < channels; ++ch) {
    const double gain_db = dev.channel_gains_db.empty() ? 0.0 : dev.channel_gains_db.at(ch);
    const double phase_deg = dev.channel_phases_deg.empty() ? 0.0 : dev.channel_phases_deg.at(ch);
    const auto g = std::polar(static_cast<float>(std::pow(10.0, gain_db / 20.0)), static_cast<float>(phase_deg * kDeg));
    cfloat* x = echoes.plane(ch);
    for (std::size_t i = 0; i < per_channel; ++i) x[i] = real ? cfloat((g * x[i]).real(), 0.0f) : g * x[i];
  }

  Stream ns{mix64(seed ^ kNoiseStream), 0, false};
  AdcCube noise(echoes.dim(0), echoes.dim(1), echoes.dim(2));
  for (std::size_t i = 0; i < noise.size(); ++i)
    noise.data()[i] = cfloat(static_cast<float>(ns.gaussian()), real ? 0.0f : static_cast<float>(ns.gaussian()));

  RangeDopplerCube rd = ula_range_doppler(echoes);
  const RangeDopplerCube rd_noise = ula_range_doppler(noise);
  const std::size_t ula = rd.dim(0), cells = rd.dim(1) * rd.dim(2);
  double peak = 0, noise_power = 0;
  for (std::size_t i = 0; i < cells; ++i) {
    double p = 0;
    for (std::size_t c = 0; c < ula; ++c) {
      p += std::norm(rd.plane(c)[i]);
      noise_power += std::norm(rd_noise.plane(c)[i]);
    }
    peak = std::max(peak, p / static_cast<double>(ula));
  }
  noise_power /= static_cast<double>(ula * cells);
  if (!(peak > 0) || !(noise_power > 0))
    throw Error("curriculum: analytic frame " + std::to_string(seed) + " has no echo or no noise power (radar '" +
                radar.name + "')");
  const auto k = static_cast<float>(std::sqrt(peak / (noise_power * std::pow(10.0, scene.snr_db / 10.0))));
  for (std::size_t i = 0; i < rd.size(); ++i) rd.data()[i] += k * rd_noise.data()[i];
  return rd;
}

}  // namespace r2s2::train
