// Fitting HardwareOptions to measured frames (docs/sim.md, "Fitting the hardware model to a real device").
// Everything is read off one range-Doppler cube per frame with Hann windows (unit mean, low sidelobes so
// strong returns do not lift the noise estimate): a tone of amplitude A at an exact bin has |rd| = A N L,
// white noise of variance s^2 per component has E|rd|^2 = 2 s^2 N L E_r E_d with E = mean(w^2) the
// window's noise bandwidth, and a tone's energy summed over range bins is A^2 N^2 L^2 E_r.
#include "r2s2/sim/hardware_fit.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <nlohmann/json.hpp>

#include "r2s2/core/constants.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/core/window.h"

namespace r2s2::sim {
namespace {

constexpr double kBoltzmann = 1.380649e-23;  // J/K
constexpr double kNoiseTemperature = 290.0;  // K, reference temperature of the noise figure
constexpr double kMinCellSnrDb = 20.0;            // channel fit: static cells at least this far above the noise
constexpr int kSineGrid = 1024;                   // channel fit: direction-sine search steps over [-1, 1]

double median_of(std::vector<double>& v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

using cvec = std::vector<std::complex<double>>;

// Rank-1 fit of the static cells z_ic ~ g_c b_i after removing each cell's steering toward its strongest
// direction; alternates direction search and channel estimate.
cvec fit_channels(const std::vector<cvec>& cells, const std::vector<double>& x_over_lambda, int iterations) {
  const std::size_t C = x_over_lambda.size();
  cvec g(C, {1.0, 0.0});
  std::vector<cvec> z(cells.size(), cvec(C));
  for (int it = 0; it < std::max(1, iterations); ++it) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      double best = -1, best_s = 0;
      for (int k = 0; k <= kSineGrid; ++k) {
        const double s = -1.0 + 2.0 * k / kSineGrid;
        std::complex<double> acc(0, 0);
        for (std::size_t c = 0; c < C; ++c)
          acc += cells[i][c] / g[c] * std::polar(1.0, 2 * kPi * x_over_lambda[c] * s);
        if (std::norm(acc) > best) best = std::norm(acc), best_s = s;
      }
      for (std::size_t c = 0; c < C; ++c) z[i][c] = cells[i][c] * std::polar(1.0, 2 * kPi * x_over_lambda[c] * best_s);
    }
    for (int inner = 0; inner < 4; ++inner) {
      std::vector<std::complex<double>> b(cells.size());
      double gg = 0;
      for (const auto& v : g) gg += std::norm(v);
      for (std::size_t i = 0; i < cells.size(); ++i) {
        std::complex<double> acc(0, 0);
        for (std::size_t c = 0; c < C; ++c) acc += std::conj(g[c]) * z[i][c];
        b[i] = acc / gg;
      }
      double bb = 0;
      for (const auto& v : b) bb += std::norm(v);
      for (std::size_t c = 0; c < C; ++c) {
        std::complex<double> acc(0, 0);
        for (std::size_t i = 0; i < cells.size(); ++i) acc += std::conj(b[i]) * z[i][c];
        g[c] = acc / bb;
      }
      // Normalise: channel 0 at zero phase, unit mean power.
      double p = 0;
      for (const auto& v : g) p += std::norm(v);
      const std::complex<double> ref = std::polar(std::sqrt(p / static_cast<double>(C)), std::arg(g[0]));
      for (auto& v : g) v /= ref;
    }
  }
  return g;
}

// The frames to fit (the dataset's, at most max_frames), after checking the dataset and options.
std::vector<int> frames_to_fit(const std::string& dataset_dir, const DatasetManifest& manifest, const RadarConfig& radar,
                               const HardwareFitOptions& o) {
  const RadarConfig& dr = manifest.radar;
  if (dr.num_virtual_channels() != radar.num_virtual_channels() ||
      dr.waveform.chirp_loops_per_frame != radar.waveform.chirp_loops_per_frame ||
      dr.waveform.samples_per_chirp != radar.waveform.samples_per_chirp || dr.waveform.sampling != radar.waveform.sampling)
    throw Error("fit-hardware: dataset '" + dataset_dir + "' (radar '" + dr.name +
                "') does not have the shape of the radar '" + radar.name + "'");
  if (o.near_range_bins < 1 || o.min_range_bin < 0 || o.guard_doppler_bins < 0 || o.strong_cells < 1 || o.max_frames < 0)
    throw Error("fit-hardware: near_range_bins and strong_cells must be >= 1, the others >= 0");
  std::vector<int> frames;
  for (const auto& f : manifest.frames) frames.push_back(f.index);
  if (o.max_frames > 0 && static_cast<int>(frames.size()) > o.max_frames) frames.resize(static_cast<std::size_t>(o.max_frames));
  if (frames.empty()) throw Error("fit-hardware: dataset '" + dataset_dir + "' has no frames");
  return frames;
}

// Noise bandwidth mean(w^2) of a window of n points.
double noise_bandwidth(const WindowSpec& w, int n) {
  double acc = 0;
  for (float v : make_window(w, n)) acc += static_cast<double>(v) * v;
  return acc / n;
}

// The shape and scale of what the fit reads: the range-Doppler maps and the ADC codes.
struct FitSetup {
  const HardwareFitOptions* o = nullptr;
  std::size_t C = 0;     // virtual channels
  int R = 0, D = 0, d0 = 0;  // range bins, Doppler bins, zero-Doppler bin
  double NL = 0;         // samples per chirp x chirp loops
  double enbw_r = 0, enbw_d = 0;
  bool complex_sampling = false;
  double code_max = 0, code_min = 0;
  double gain = 0, lsb = 0;  // receiver voltage gain, volts per ADC count
};

FitSetup fit_setup(const RadarConfig& radar, const RangeDopplerOptions& rdo, const RangeDopplerProcessor& proc,
                   const HardwareFitOptions& o) {
  FitSetup fs;
  fs.o = &o;
  fs.C = static_cast<std::size_t>(radar.num_virtual_channels());
  fs.R = proc.range_bins();
  fs.D = proc.doppler_bins();
  fs.d0 = fs.D / 2;
  fs.NL = static_cast<double>(radar.waveform.samples_per_chirp) * radar.waveform.chirp_loops_per_frame;
  fs.enbw_r = noise_bandwidth(rdo.range_window, radar.waveform.samples_per_chirp);
  fs.enbw_d = noise_bandwidth(rdo.doppler_window, radar.waveform.chirp_loops_per_frame);
  if (o.min_range_bin >= fs.R || o.near_range_bins >= fs.R)
    throw Error("fit-hardware: range-bin options exceed the radar's range bins");
  fs.complex_sampling = radar.waveform.sampling == Sampling::Complex;
  fs.code_max = std::pow(2.0, radar.hardware.adc_bits - 1) - 1;
  fs.code_min = -std::pow(2.0, radar.hardware.adc_bits - 1);
  fs.gain = std::pow(10.0, radar.hardware.receiver_gain_db / 20.0);
  fs.lsb = radar.hardware.adc_full_scale_v / std::pow(2.0, radar.hardware.adc_bits - 1);
  return fs;
}

// What the fit gathers frame by frame.
struct FrameStatistics {
  std::vector<std::vector<double>> floor_per_frame;  // per range bin: median cell power of each frame
  std::vector<std::vector<double>> near_power;       // per frame: per channel zero-Doppler power in the near bins
  std::vector<cvec> near_sum;                        // per channel: zero-Doppler values over leakage_bins(), summed over frames
  std::vector<std::vector<cvec>> static_cells;       // per frame: the strongest static cells
  std::vector<std::vector<double>> static_scores;    // per frame: their power summed over channels
  double sum_sq = 0, peak = 0;                       // of the raw samples
  std::size_t values = 0, clipped = 0;               // real values, and those at the ADC's limits
};

void add_sample_levels(const AdcCube& adc, const FitSetup& fs, FrameStatistics& st) {
  for (std::size_t i = 0; i < adc.size(); ++i) {
    const cfloat v = adc.data()[i];
    st.sum_sq += std::norm(std::complex<double>(v.real(), v.imag()));
    const double re = v.real(), im = v.imag();
    st.peak = std::max({st.peak, std::abs(re), std::abs(im)});
    st.clipped += (re >= fs.code_max || re <= fs.code_min) + (fs.complex_sampling && (im >= fs.code_max || im <= fs.code_min));
    st.values += fs.complex_sampling ? 2 : 1;
  }
}

// Per range bin: the median cell power away from zero Doppler, as the mean of its exponential distribution.
void add_noise_floor(const RangeDopplerCube& rd, const FitSetup& fs, FrameStatistics& st, std::vector<double>& cellbuf) {
  for (int r = 0; r < fs.R; ++r) {
    cellbuf.clear();
    for (std::size_t c = 0; c < fs.C; ++c)
      for (int d = 0; d < fs.D; ++d)
        if (std::abs(d - fs.d0) > fs.o->guard_doppler_bins)
          cellbuf.push_back(std::norm(rd(c, static_cast<std::size_t>(r), static_cast<std::size_t>(d))));
    st.floor_per_frame[static_cast<std::size_t>(r)].push_back(median_of(cellbuf) / kLn2);
  }
}

// Range bins of the leakage tone fit: the near bins and as many again beyond them (a coupling path longer than
// the antenna spacing puts the tone a bin or two out); negative bins only where complex sampling has them.
std::vector<int> leakage_bins(const FitSetup& fs) {
  std::vector<int> k;
  for (int b = fs.complex_sampling ? -fs.o->near_range_bins : 0; b <= 2 * fs.o->near_range_bins && b < fs.R; ++b) k.push_back(b);
  return k;
}

void add_near_power(const RangeDopplerCube& rd, const FitSetup& fs, FrameStatistics& st) {
  const int R = fs.R;
  const std::size_t d0 = static_cast<std::size_t>(fs.d0);
  std::vector<double> near(fs.C, 0.0);
  for (std::size_t c = 0; c < fs.C; ++c)
    for (int k = -(fs.o->near_range_bins - 1); k < fs.o->near_range_bins; ++k)
      near[c] += std::norm(rd(c, static_cast<std::size_t>((k + R) % R), d0));
  st.near_power.push_back(near);
  const std::vector<int> bins = leakage_bins(fs);
  if (st.near_sum.empty()) st.near_sum.assign(fs.C, cvec(bins.size(), {0.0, 0.0}));
  for (std::size_t c = 0; c < fs.C; ++c)
    for (std::size_t i = 0; i < bins.size(); ++i) {
      const cfloat v = rd(c, static_cast<std::size_t>((bins[i] + R) % R), d0);
      st.near_sum[c][i] += std::complex<double>(v.real(), v.imag());
    }
}

// Strongest static cells: local maxima over range of the zero-Doppler power summed over channels.
void add_static_cells(const RangeDopplerCube& rd, const FitSetup& fs, std::size_t fi, FrameStatistics& st) {
  const int R = fs.R;
  const std::size_t C = fs.C, d0 = static_cast<std::size_t>(fs.d0);
  std::vector<double> score(static_cast<std::size_t>(R), 0.0);
  for (int r = 0; r < R; ++r)
    for (std::size_t c = 0; c < C; ++c) score[static_cast<std::size_t>(r)] += std::norm(rd(c, static_cast<std::size_t>(r), d0));
  std::vector<int> peaks;
  for (int r = std::max(1, fs.o->min_range_bin); r + 1 < R; ++r)
    if (score[static_cast<std::size_t>(r)] >= score[static_cast<std::size_t>(r - 1)] &&
        score[static_cast<std::size_t>(r)] >= score[static_cast<std::size_t>(r + 1)])
      peaks.push_back(r);
  std::sort(peaks.begin(), peaks.end(), [&](int a, int b) { return score[static_cast<std::size_t>(a)] > score[static_cast<std::size_t>(b)]; });
  if (static_cast<int>(peaks.size()) > fs.o->strong_cells) peaks.resize(static_cast<std::size_t>(fs.o->strong_cells));
  for (int r : peaks) {
    cvec x(C);
    for (std::size_t c = 0; c < C; ++c) {
      const cfloat v = rd(c, static_cast<std::size_t>(r), d0);
      x[c] = {v.real(), v.imag()};
    }
    st.static_cells[fi].push_back(x);
    st.static_scores[fi].push_back(score[static_cast<std::size_t>(r)]);
  }
}

FrameStatistics gather_frames(const std::string& dataset_dir, const DatasetManifest& manifest, const std::vector<int>& frames,
                              const RangeDopplerProcessor& proc, const FitSetup& fs) {
  FrameStatistics st;
  st.floor_per_frame.resize(static_cast<std::size_t>(fs.R));
  st.static_cells.resize(frames.size());
  st.static_scores.resize(frames.size());
  std::vector<double> cellbuf;
  for (std::size_t fi = 0; fi < frames.size(); ++fi) {
    const AdcCube adc = read_dataset_frame(dataset_dir, manifest, frames[fi]);
    add_sample_levels(adc, fs, st);
    const RangeDopplerCube rd = proc.process(adc);
    add_noise_floor(rd, fs, st, cellbuf);
    add_near_power(rd, fs, st);
    add_static_cells(rd, fs, fi, st);
  }
  return st;
}

// Noise floor: per range bin the mean over frames; overall the median over range bins from min_range_bin.
// Returns the noise variance per real component (counts^2).
double fit_noise(const FrameStatistics& st, const FitSetup& fs, const RadarConfig& radar, const std::string& dataset_dir,
                 HardwareFitSummary& s) {
  const double NL = fs.NL, enbw_r = fs.enbw_r, enbw_d = fs.enbw_d;
  std::vector<double> sigma2_vs_range(static_cast<std::size_t>(fs.R));
  // Mean over frames, not median: an upper median of a handful of noisy per-frame estimates is biased high.
  for (int r = 0; r < fs.R; ++r) {
    const auto& v = st.floor_per_frame[static_cast<std::size_t>(r)];
    double mean = 0;
    for (double x : v) mean += x;
    sigma2_vs_range[static_cast<std::size_t>(r)] = mean / static_cast<double>(v.size()) / (2 * NL * enbw_r * enbw_d);
  }
  std::vector<double> far(sigma2_vs_range.begin() + fs.o->min_range_bin, sigma2_vs_range.end());
  const double sigma2 = median_of(far);
  if (!(sigma2 > 0) || !std::isfinite(sigma2))
    throw Error("fit-hardware: dataset '" + dataset_dir + "' shows no noise (all-zero or constant frames?)");
  s.noise_sigma_counts = std::sqrt(sigma2);
  for (double v : sigma2_vs_range) s.noise_floor_vs_range_db.push_back(10 * std::log10(std::max(2 * v, 1e-30)));
  const double sigma_v = s.noise_sigma_counts * fs.lsb / fs.gain;
  const double bandwidth = fs.complex_sampling ? radar.waveform.sample_rate_hz : 0.5 * radar.waveform.sample_rate_hz;
  s.noise_figure_db = 10 * std::log10(sigma_v * sigma_v / (radar.hardware.system_impedance_ohm * kBoltzmann * kNoiseTemperature * bandwidth));
  return sigma2;
}

void fit_levels(const FrameStatistics& st, const FitSetup& fs, HardwareFitSummary& s) {
  const double samples = static_cast<double>(st.values) / (fs.complex_sampling ? 2.0 : 1.0);
  s.rms_counts = std::sqrt(st.sum_sq / samples);
  s.peak_counts = st.peak;
  s.rms_dbfs = 20 * std::log10(std::max(s.rms_counts, 1e-30) / fs.code_max);
  s.clipped_fraction = static_cast<double>(st.clipped) / static_cast<double>(st.values);
}

// Leakage: near-range static power less the noise it holds, as a tone amplitude. Returns whether any is left.
bool fit_leakage(const FrameStatistics& st, const FitSetup& fs, const RadarConfig& radar, double cell_noise,
                 HardwareFitSummary& s) {
  const double NL = fs.NL;
  const int near_bins = 2 * fs.o->near_range_bins - 1;
  double mean_near = 0;
  for (const auto& fr : st.near_power)
    for (double p : fr) mean_near += p;
  mean_near /= static_cast<double>(st.near_power.size() * fs.C);
  const double tone_power = (mean_near - near_bins * cell_noise) / (NL * NL * fs.enbw_r);
  s.leakage_over_noise_db = 10 * std::log10(mean_near / near_bins / cell_noise);
  s.leakage_amplitude_counts = tone_power > 0 ? std::sqrt(tone_power) : 0.0;
  const bool leakage = tone_power > 0;
  s.tx_rx_leakage_db =
      leakage ? 20 * std::log10(s.leakage_amplitude_counts * fs.lsb / fs.gain / leakage_amplitude_v(radar, 0.0)) : 0.0;
  return leakage;
}

// The leakage tone: one beat frequency (a fractional range bin beta) for every channel, each channel with its
// own complex amplitude a_c. The frames' coherent zero-Doppler mean m_c(k) over leakage_bins() is fitted as
// a_c H(beta, k), H the windowed range response of a static tone of unit amplitude; beta on a grid of
// kLeakageBinStep, a_c by least squares.
constexpr double kLeakageBinStep = 0.01;

void fit_leakage_tone(const FrameStatistics& st, const FitSetup& fs, const RadarConfig& radar, const RangeDopplerOptions& rdo,
                      HardwareFitSummary& s) {
  const Waveform& w = radar.waveform;
  const int N = w.samples_per_chirp;
  const std::vector<float> win = make_window(rdo.range_window, N);
  // A static tone lands in the zero-Doppler bin with the Doppler window's sum, L for a unit-mean window.
  const double doppler_gain = static_cast<double>(w.chirp_loops_per_frame);
  const std::vector<int> bins = leakage_bins(fs);
  const double frames = static_cast<double>(st.near_power.size());
  auto response = [&](double beta) {
    cvec h(bins.size());
    for (std::size_t i = 0; i < bins.size(); ++i) {
      std::complex<double> acc(0, 0);
      for (int n = 0; n < N; ++n) acc += static_cast<double>(win[static_cast<std::size_t>(n)]) * std::polar(1.0, kTwoPi * (beta - bins[i]) * n / N);
      h[i] = acc * doppler_gain;
    }
    return h;
  };
  double energy = 0;
  for (const auto& m : st.near_sum)
    for (const auto& v : m) energy += std::norm(v / frames);
  double best_residual = energy, best_beta = 0;
  cvec best_a(fs.C);
  const int steps = static_cast<int>(std::lround((fs.o->near_range_bins + 1) / kLeakageBinStep));
  for (int step = 0; step <= steps; ++step) {
    const double beta = step * kLeakageBinStep;
    double explained = 0;
    cvec a(fs.C);
    if (fs.complex_sampling) {
      const cvec h = response(beta);
      double hh = 0;
      for (const auto& v : h) hh += std::norm(v);
      for (std::size_t c = 0; c < fs.C; ++c) {
        std::complex<double> acc(0, 0);
        for (std::size_t i = 0; i < bins.size(); ++i) acc += std::conj(h[i]) * st.near_sum[c][i] / frames;
        a[c] = acc / hh;
        explained += std::norm(acc) / hh;
      }
    } else {
      // A real tone is (a H(beta) + conj(a) H(-beta)) / 2 in the positive bins, its image overlapping them near
      // zero range: m = Re(a) u + Im(a) v with u = (H+ + H-) / 2, v = j (H+ - H-) / 2, solved for the two reals.
      const cvec hp = response(beta), hm = response(-beta);
      cvec u(bins.size()), v(bins.size());
      for (std::size_t i = 0; i < bins.size(); ++i) {
        u[i] = 0.5 * (hp[i] + hm[i]);
        v[i] = std::complex<double>(0, 0.5) * (hp[i] - hm[i]);
      }
      double uu = 0, uv = 0, vv = 0;
      for (std::size_t i = 0; i < bins.size(); ++i) {
        uu += std::norm(u[i]);
        vv += std::norm(v[i]);
        uv += (std::conj(u[i]) * v[i]).real();
      }
      const double det = uu * vv - uv * uv;
      for (std::size_t c = 0; c < fs.C; ++c) {
        double bu = 0, bv = 0;
        for (std::size_t i = 0; i < bins.size(); ++i) {
          const std::complex<double> m = st.near_sum[c][i] / frames;
          bu += (std::conj(u[i]) * m).real();
          bv += (std::conj(v[i]) * m).real();
        }
        // At beta = 0 the tone is its own image (v = 0): only its real part shows.
        if (det > 1e-12 * uu * vv && vv > 0) {
          const double ar = (vv * bu - uv * bv) / det, ai = (uu * bv - uv * bu) / det;
          a[c] = {ar, ai};
          explained += ar * bu + ai * bv;
        } else {
          a[c] = {bu / uu, 0.0};
          explained += bu * bu / uu;
        }
      }
    }
    if (energy - explained < best_residual) best_residual = energy - explained, best_beta = beta, best_a = a;
  }
  // Beat frequency beta fs / N = slope tau, tau = length / c.
  s.leakage_length_m = best_beta * w.sample_rate_hz / N / w.chirp_slope_hz_per_s * kSpeedOfLight;
  s.leakage_fit_residual = energy > 0 ? best_residual / energy : 0.0;
  double mean_db = 0;
  for (const auto& a : best_a) mean_db += 20 * std::log10(std::max(std::abs(a), 1e-30));
  mean_db /= static_cast<double>(fs.C);
  s.leakage_gains_db.clear();
  s.leakage_phases_deg.clear();
  for (const auto& a : best_a) {
    s.leakage_gains_db.push_back(20 * std::log10(std::max(std::abs(a), 1e-30)) - mean_db);
    s.leakage_phases_deg.push_back(std::arg(a / best_a[0]) * 180.0 / kPi);
  }
  // The level: the channels' geometric mean amplitude, in volts at the antenna port.
  const double amplitude_v = std::pow(10.0, mean_db / 20.0) * fs.lsb / fs.gain;
  s.tx_rx_leakage_db = 20 * std::log10(amplitude_v / leakage_amplitude_v(radar, 0.0));
}

// Channel errors from static cells well above the noise: gains relative to their mean in dB, phases to
// channel 0.
void fit_channel_errors(const FrameStatistics& st, const FitSetup& fs, const RadarConfig& radar, double cell_noise,
                        HardwareFitSummary& s) {
  const std::size_t C = fs.C;
  std::vector<cvec> cells;
  for (std::size_t fi = 0; fi < st.static_cells.size(); ++fi)
    for (std::size_t i = 0; i < st.static_cells[fi].size(); ++i)
      if (st.static_scores[fi][i] >= static_cast<double>(C) * cell_noise * std::pow(10.0, kMinCellSnrDb / 10))
        cells.push_back(st.static_cells[fi][i]);
  s.channel_cells = static_cast<int>(cells.size());
  if (cells.empty()) return;
  const auto va = radar.virtual_array();
  std::vector<double> xl(C);
  for (std::size_t c = 0; c < C; ++c) xl[c] = va[c].position_m[0] / radar.wavelength_m();
  const cvec g = fit_channels(cells, xl, fs.o->iterations);
  double mean_db = 0;
  for (const auto& v : g) mean_db += 20 * std::log10(std::abs(v));
  mean_db /= static_cast<double>(C);
  for (const auto& v : g) {
    s.channel_gains_db.push_back(20 * std::log10(std::abs(v)) - mean_db);
    s.channel_phases_deg.push_back(std::arg(v / g[0]) * 180.0 / kPi);
  }
}

// The fit as simulator options.
void set_fitted_options(HardwareFitSummary& s, bool leakage) {
  s.options.scene_hardware = false;
  HardwareOptions& h = s.options.hardware;
  // A negative fitted figure (the device has more gain than the radar JSON says) cannot be expressed: 0 dB.
  h.noise_figure_db = std::max(0.0, s.noise_figure_db);
  h.leakage = leakage;
  if (leakage) {
    h.tx_rx_leakage_db = s.tx_rx_leakage_db;
    h.leakage_length_m = s.leakage_length_m;
    h.leakage_gains_db = s.leakage_gains_db;
    h.leakage_phases_deg = s.leakage_phases_deg;
  }
  h.channel_errors = false;
  h.channel_gains_db = s.channel_gains_db;
  h.channel_phases_deg = s.channel_phases_deg;
}

}  // namespace

HardwareFitSummary fit_hardware(const std::string& dataset_dir, const RadarConfig& radar,
                                const HardwareFitOptions& o) {
  radar.validate();
  const DatasetManifest manifest = load_dataset_manifest(dataset_dir);
  const std::vector<int> frames = frames_to_fit(dataset_dir, manifest, radar, o);

  RangeDopplerOptions rdo;
  rdo.range_window = WindowSpec{WindowKind::Hann};
  rdo.doppler_window = WindowSpec{WindowKind::Hann};
  rdo.compensate_tdm = false;
  rdo.threads = o.threads;
  RangeDopplerProcessor proc(radar, rdo);
  const FitSetup fs = fit_setup(radar, rdo, proc, o);

  HardwareFitSummary s;
  s.frames = static_cast<int>(frames.size());
  const FrameStatistics st = gather_frames(dataset_dir, manifest, frames, proc, fs);
  const double sigma2 = fit_noise(st, fs, radar, dataset_dir, s);
  fit_levels(st, fs, s);
  const double cell_noise = 2 * sigma2 * fs.NL * fs.enbw_r * fs.enbw_d;
  const bool leakage = fit_leakage(st, fs, radar, cell_noise, s);
  if (leakage) fit_leakage_tone(st, fs, radar, rdo, s);
  fit_channel_errors(st, fs, radar, cell_noise, s);
  set_fitted_options(s, leakage);
  return s;
}

std::string hardware_fit_report_json(const HardwareFitSummary& s) {
  nlohmann::json j;
  j["frames"] = s.frames;
  j["noise_sigma_counts"] = s.noise_sigma_counts;
  j["noise_figure_db"] = s.noise_figure_db;
  j["noise_floor_vs_range_db"] = s.noise_floor_vs_range_db;
  j["rms_counts"] = s.rms_counts;
  j["peak_counts"] = s.peak_counts;
  j["rms_dbfs"] = s.rms_dbfs;
  j["clipped_fraction"] = s.clipped_fraction;
  j["leakage_amplitude_counts"] = s.leakage_amplitude_counts;
  j["leakage_over_noise_db"] = s.leakage_over_noise_db;
  j["tx_rx_leakage_db"] = s.tx_rx_leakage_db;
  j["leakage_length_m"] = s.leakage_length_m;
  j["leakage_gains_db"] = s.leakage_gains_db;
  j["leakage_phases_deg"] = s.leakage_phases_deg;
  j["leakage_fit_residual"] = s.leakage_fit_residual;
  j["channel_gains_db"] = s.channel_gains_db;
  j["channel_phases_deg"] = s.channel_phases_deg;
  j["channel_cells"] = s.channel_cells;
  j["options"] = nlohmann::json::parse(sim_options_to_json(s.options));
  return j.dump(2) + "\n";
}

}  // namespace r2s2::sim
