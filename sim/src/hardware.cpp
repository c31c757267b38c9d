// The receiver hardware model (docs/sim.md, "Hardware model"). Random draws come from counter-based
// streams keyed by (seed, channel or chirp, purpose), so results do not depend on the thread count.
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/parallel.h"
#include "r2s2/sim/synthesis.h"

namespace r2s2::sim {

namespace {

constexpr double kBoltzmann = 1.380649e-23;     // J/K
constexpr double kNoiseTemperature = 290.0;     // K, IEEE reference temperature T0 of the noise figure
constexpr double kPhaseNoiseOffset_hz = 1e6;    // offset at which phase_noise_dbc_per_hz is specified

enum Purpose : std::uint64_t { kThermal = 1, kPhaseNoise = 2, kDc = 3, kGain = 4, kLeakPhase = 5 };

// Gaussian stream: Box-Muller on splitmix64 counters.
class Gaussian {
 public:
  Gaussian(std::uint64_t seed, std::uint64_t stream, std::uint64_t purpose)
      : key_(mix_seed(mix_seed(seed, stream), purpose)) {}
  double next() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    const double u1 = uniform(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(kTwoPi * u2);
    have_spare_ = true;
    return r * std::cos(kTwoPi * u2);
  }

 private:
  double uniform() {  // in (0, 1]
    return (static_cast<double>(mix_seed(key_, counter_++) >> 11) + 1.0) * (1.0 / 9007199254740992.0);
  }
  std::uint64_t key_;
  std::uint64_t counter_ = 0;
  double spare_ = 0;
  bool have_spare_ = false;
};

}  // namespace

DeviceDraw resolve_device(const RadarConfig& radar, const HardwareOptions& o, std::uint64_t device_seed) {
  const std::size_t C = static_cast<std::size_t>(radar.num_virtual_channels());
  for (const auto* list : {&o.channel_gains_db, &o.channel_phases_deg})
    if (!list->empty() && list->size() != C)
      throw Error("hardware: channel_gains_db/channel_phases_deg have " + std::to_string(list->size()) +
                  " values but the radar '" + radar.name + "' has " + std::to_string(C) + " virtual channels");
  DeviceDraw d;
  d.seed = device_seed;
  d.channel_gains_db.assign(C, 0.0);
  d.channel_phases_deg.assign(C, 0.0);
  for (std::size_t ch = 0; ch < C; ++ch) {
    if (o.channel_errors) {
      Gaussian gd(device_seed, ch, kGain);
      d.channel_gains_db[ch] = o.channel_gain_error_db * gd.next();
      d.channel_phases_deg[ch] = o.channel_phase_error_deg * gd.next();
    }
    if (o.channel_gains_db.size() == C) d.channel_gains_db[ch] += o.channel_gains_db[ch];
    if (o.channel_phases_deg.size() == C) d.channel_phases_deg[ch] += o.channel_phases_deg[ch];
  }
  return d;
}

std::string device_draw_json(const DeviceDraw& d) {
  nlohmann::ordered_json j;
  j["seed"] = d.seed;
  j["channel_gains_db"] = d.channel_gains_db;
  j["channel_phases_deg"] = d.channel_phases_deg;
  return j.dump();
}

double thermal_noise_sigma_v(const RadarConfig& radar, double noise_figure_db) {
  const double f = std::pow(10.0, noise_figure_db / 10.0);
  const double fs = radar.waveform.sample_rate_hz;
  const double r = radar.hardware.system_impedance_ohm;
  // Complex sampling: bandwidth fs, variance R k T F fs per component. Real: bandwidth fs / 2.
  const double bandwidth = radar.waveform.sampling == Sampling::Complex ? fs : 0.5 * fs;
  return std::sqrt(r * kBoltzmann * kNoiseTemperature * f * bandwidth);
}

double leakage_amplitude_v(const RadarConfig& radar, double tx_rx_leakage_db) {
  // The echo power of a 0 dBsm target at 1 m, scaled.
  const double lambda = radar.wavelength_m();
  const double pt = dbm_to_watt(radar.hardware.tx_power_dbm);
  const double g = std::pow(10.0, (radar.antenna.tx_gain_dbi + radar.antenna.rx_gain_dbi) / 10.0);
  const double p_ref = pt * g * lambda * lambda / std::pow(2 * kTwoPi, 3);  // (4 pi)^3 with R = 1 m, sigma = 1 m^2
  return std::sqrt(2 * radar.hardware.system_impedance_ohm * p_ref * std::pow(10.0, tx_rx_leakage_db / 10.0));
}

namespace {

void check_hardware_inputs(const AdcCube& cube, const RadarConfig& radar, const HardwareOptions& o) {
  const Waveform& w = radar.waveform;
  const std::size_t C = static_cast<std::size_t>(radar.num_virtual_channels()), L = static_cast<std::size_t>(w.chirp_loops_per_frame),
                    N = static_cast<std::size_t>(w.samples_per_chirp);
  if (cube.dim(0) != C || cube.dim(1) != L || cube.dim(2) != N)
    throw Error("hardware: cube shape does not match the radar '" + radar.name + "'");
  if (!(o.phase_noise_dbc_per_hz < 0) || !std::isfinite(o.phase_noise_dbc_per_hz))
    throw Error("hardware: phase_noise_dbc_per_hz must be negative");
  if (!(o.dc_offset_fraction >= 0) || !(o.channel_gain_error_db >= 0) || !(o.channel_phase_error_deg >= 0) ||
      !(o.leakage_length_m >= 0) || !std::isfinite(o.tx_rx_leakage_db) || !std::isfinite(o.iq_gain_imbalance_db) ||
      !std::isfinite(o.iq_phase_imbalance_deg))
    throw Error("hardware: an impairment parameter is negative or not finite");
  const std::pair<const char*, const std::vector<double>*> lists[] = {{"channel_gains_db", &o.channel_gains_db},
                                                                       {"channel_phases_deg", &o.channel_phases_deg},
                                                                       {"leakage_gains_db", &o.leakage_gains_db},
                                                                       {"leakage_phases_deg", &o.leakage_phases_deg}};
  for (const auto& [key, list] : lists) {
    if (!list->empty() && list->size() != C)
      throw Error(std::string("hardware: ") + key + " has " + std::to_string(list->size()) + " values but the radar '" +
                  radar.name + "' has " + std::to_string(C) + " virtual channels");
    for (double v : *list)
      if (!std::isfinite(v)) throw Error(std::string("hardware: ") + key + " holds a non-finite value");
  }
}

// Phase noise: range-correlated difference phi(t) - phi(t - tau) for the strongest path's delay, with phi a
// random walk whose 1/f^2 spectrum passes through the given level at 1 MHz. (fired chirp, sample) phases in
// rad; empty when phase noise is off or there is no path.
std::vector<float> phase_noise_samples(const RadarConfig& radar, const HardwareOptions& o, std::uint64_t frame_seed,
                                       double strongest_path_length_m, int threads) {
  const Waveform& w = radar.waveform;
  const std::size_t L = static_cast<std::size_t>(w.chirp_loops_per_frame), N = static_cast<std::size_t>(w.samples_per_chirp);
  const double tau_pn = strongest_path_length_m / kSpeedOfLight;
  const double diffusion = kTwoPi * kTwoPi * kPhaseNoiseOffset_hz * kPhaseNoiseOffset_hz *
                           std::pow(10.0, o.phase_noise_dbc_per_hz / 10.0);  // 4 pi^2 f^2 L(f), rad^2/s
  const std::size_t fired = L * static_cast<std::size_t>(radar.num_tx_in_order());
  std::vector<float> pn;
  if (!o.phase_noise || !(tau_pn > 0)) return pn;
  pn.assign(fired * N, 0.0f);
  const double dt = 1.0 / w.sample_rate_hz;
  parallel_for(fired, threads, [&](std::size_t q0, std::size_t q1) {
    for (std::size_t q = q0; q < q1; ++q) {
      Gaussian gauss(frame_seed, q, kPhaseNoise);
      float* row = pn.data() + q * N;
      if (tau_pn <= dt) {
        // Windows (t - tau, t] of successive samples do not overlap: independent increments.
        const double s = std::sqrt(diffusion * tau_pn);
        for (std::size_t n = 0; n < N; ++n) row[n] = static_cast<float>(s * gauss.next());
      } else {
        // Overlapping windows: sum increments on a grid of dt / 4 over a window of r steps.
        const std::size_t sub = 4;
        const double step = dt / sub;
        const std::size_t r = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(tau_pn / step)));
        const double s = std::sqrt(diffusion * step);
        std::vector<double> prefix(N * sub + r + 1, 0.0);
        for (std::size_t j = 1; j < prefix.size(); ++j) prefix[j] = prefix[j - 1] + s * gauss.next();
        for (std::size_t n = 0; n < N; ++n) row[n] = static_cast<float>(prefix[n * sub + r] - prefix[n * sub]);
      }
    }
  });
  return pn;
}

// Phase noise rotates the analytic signal; a real cube gets its imaginary part back from a Hilbert transform
// of each chirp (an FFT with the negative frequencies removed).
void restore_analytic_signal(AdcCube& cube, int threads) {
  const std::size_t C = cube.dim(0), L = cube.dim(1), N = cube.dim(2);
  parallel_for(C, threads, [&](std::size_t c0, std::size_t c1) {
    // 64-byte aligned like the cube rows, so FFTW always takes the same (aligned) plan: bit-identical results.
    std::vector<cfloat, AlignedAllocator<cfloat>> spec(N);
    FftLayout lay;
    lay.n = static_cast<int>(N);
    lay.howmany = 1;
    lay.in_dist = lay.out_dist = static_cast<int>(N);
    for (std::size_t ch = c0; ch < c1; ++ch)
      for (std::size_t l = 0; l < L; ++l) {
        cfloat* row = cube.row(ch, l);
        for (std::size_t n = 0; n < N; ++n) row[n] = cfloat(row[n].real(), 0.0f);
        fft_c2c(row, spec.data(), lay);
        const float scale = 1.0f / static_cast<float>(N);
        for (std::size_t k = 0; k < N; ++k) {
          const float f = (k == 0 || 2 * k == N) ? 1.0f : (2 * k < N ? 2.0f : 0.0f);
          spec[k] *= f * scale;
        }
        fft_c2c(spec.data(), row, lay, true);
      }
  });
}

// Per channel and sample: device gain and phase, Tx-Rx leakage, phase noise, thermal noise, receiver gain,
// I/Q imbalance, DC offset and quantisation, in that order.
void receiver_chain(AdcCube& cube, const RadarConfig& radar, const HardwareOptions& o, const std::vector<float>& pn,
                    std::uint64_t frame_seed, std::uint64_t device_seed, int threads) {
  const Waveform& w = radar.waveform;
  const std::size_t C = cube.dim(0), L = cube.dim(1), N = cube.dim(2);
  const bool complex_sampling = w.sampling == Sampling::Complex;
  const double nf = o.noise_figure_db >= 0 ? o.noise_figure_db : radar.hardware.noise_figure_db;
  const double sigma = thermal_noise_sigma_v(radar, nf);
  const double gain = std::pow(10.0, radar.hardware.receiver_gain_db / 20.0);
  const double lsb = radar.hardware.adc_full_scale_v / std::pow(2.0, radar.hardware.adc_bits - 1);
  const double code_max = std::pow(2.0, radar.hardware.adc_bits - 1) - 1, code_min = -std::pow(2.0, radar.hardware.adc_bits - 1);
  const double deg = kTwoPi / 360.0;
  const auto va = radar.virtual_array();
  // Leakage amplitude: the echo power of a 0 dBsm target at 1 m, scaled.
  const double leak_amp = leakage_amplitude_v(radar, o.tx_rx_leakage_db);
  const double leak_tau = o.leakage_length_m / kSpeedOfLight;
  const double iq_g = std::pow(10.0, o.iq_gain_imbalance_db / 20.0), iq_phi = o.iq_phase_imbalance_deg * deg;
  const DeviceDraw device = resolve_device(radar, o, device_seed);
  parallel_for(C, threads, [&](std::size_t c0, std::size_t c1) {
    for (std::size_t ch = c0; ch < c1; ++ch) {
      // Fixed per-device draws.
      const std::complex<double> channel_gain =
          std::polar(std::pow(10.0, device.channel_gains_db[ch] / 20.0), device.channel_phases_deg[ch] * deg);
      std::complex<double> dc(0, 0);
      if (o.dc_offset) {
        Gaussian gd(device_seed, ch, kDc);
        const double s = o.dc_offset_fraction * radar.hardware.adc_full_scale_v;
        const double re = s * gd.next(), im = s * gd.next();
        dc = std::complex<double>(re, complex_sampling ? im : 0.0);
      }
      // Each Tx-Rx pair couples with its own (fixed) gain and phase: measured, or equal gains and drawn phases.
      const double leak_phase =
          o.leakage_phases_deg.empty()
              ? kTwoPi * static_cast<double>(mix_seed(mix_seed(device_seed, ch), kLeakPhase) >> 11) / 9007199254740992.0
              : o.leakage_phases_deg[ch] * deg;
      const double leak_amp_ch = o.leakage_gains_db.empty() ? leak_amp : leak_amp * std::pow(10.0, o.leakage_gains_db[ch] / 20.0);
      Gaussian gn(frame_seed, ch, kThermal);
      const int slot = va[ch].tdm_slot;
      for (std::size_t l = 0; l < L; ++l) {
        cfloat* row = cube.row(ch, l);
        const float* pnrow = pn.empty() ? nullptr : pn.data() + (l * static_cast<std::size_t>(radar.num_tx_in_order()) + static_cast<std::size_t>(slot)) * N;
        for (std::size_t n = 0; n < N; ++n) {
          std::complex<double> v(row[n].real(), row[n].imag());
          v *= channel_gain;
          if (o.leakage) {
            const double tf = w.adc_start_time_s + static_cast<double>(n) / w.sample_rate_hz;
            const double cycles = w.start_frequency_hz * leak_tau + w.chirp_slope_hz_per_s * leak_tau * tf;
            v += std::polar(leak_amp_ch, kTwoPi * (cycles - std::floor(cycles)) + leak_phase);
          }
          if (pnrow) v *= std::polar(1.0, static_cast<double>(pnrow[n]));
          if (o.thermal_noise) {
            const double nr = sigma * gn.next();
            const double ni = complex_sampling ? sigma * gn.next() : 0.0;
            v += std::complex<double>(nr, ni);
          }
          v *= gain;
          if (!complex_sampling) v = std::complex<double>(v.real(), 0.0);
          if (complex_sampling && o.iq_imbalance)
            v = std::complex<double>(v.real(), iq_g * (std::cos(iq_phi) * v.imag() + std::sin(iq_phi) * v.real()));
          v += dc;
          double re = v.real() / lsb, im = v.imag() / lsb;
          if (o.quantisation) {
            re = std::min(code_max, std::max(code_min, std::nearbyint(re)));
            im = complex_sampling ? std::min(code_max, std::max(code_min, std::nearbyint(im))) : 0.0;
          }
          row[n] = cfloat(static_cast<float>(re), static_cast<float>(im));
        }
      }
    }
  });
}

}  // namespace

void apply_hardware(AdcCube& cube, const RadarConfig& radar, const HardwareOptions& o, std::uint64_t frame_seed,
                    std::uint64_t device_seed, double strongest_path_length_m, int threads) {
  check_hardware_inputs(cube, radar, o);
  const std::vector<float> pn = phase_noise_samples(radar, o, frame_seed, strongest_path_length_m, threads);
  if (!pn.empty() && radar.waveform.sampling != Sampling::Complex) restore_analytic_signal(cube, threads);
  receiver_chain(cube, radar, o, pn, frame_seed, device_seed, threads);
}

}  // namespace r2s2::sim
