#include "r2s2/core/resolution.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "json_strict.h"
#include "r2s2/core/baselines.h"
#include "r2s2/core/beamform.h"
#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/image.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/parallel.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/core/window.h"

namespace r2s2 {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Power spectrum of a ULA snapshot against sin(azimuth): bin k (centred) is sin = -(k - n/2) lambda / (n d).
struct AngleSpectrum {
  std::vector<double> power;  // by bin, ordered by increasing azimuth
  std::vector<double> sine;   // sin(azimuth) of each bin
};

AngleSpectrum spectrum_of(const std::vector<cfloat>& x, int nfft, double spacing_over_lambda) {
  std::vector<cfloat, AlignedAllocator<cfloat>> in(nfft, cfloat(0, 0)), out(nfft);
  for (std::size_t i = 0; i < x.size(); ++i) in[i] = x[i];
  FftLayout l;
  l.n = nfft;
  fft_c2c(in.data(), out.data(), l);
  AngleSpectrum s;
  s.power.resize(nfft);
  s.sine.resize(nfft);
  // Reverse the centred FFT so the index increases with azimuth (steering exp(-j 2 pi n d sin / lambda)).
  for (int j = 0; j < nfft; ++j) {
    const int k = (nfft - (j - nfft / 2)) % nfft;  // FFT bin holding centred index j, reversed
    s.power[j] = std::norm(out[k]);
    s.sine[j] = (j - nfft / 2) / (nfft * spacing_over_lambda);
  }
  return s;
}

// Resolution test on an angle spectrum; truth angles in radians.
bool resolved_in_spectrum(const AngleSpectrum& s, double az1, double az2, double dip_db) {
  const int n = static_cast<int>(s.power.size());
  std::vector<int> peaks;
  for (int j = 1; j + 1 < n; ++j)
    if (std::abs(s.sine[j]) <= 1.0 && s.power[j] > s.power[j - 1] && s.power[j] >= s.power[j + 1]) peaks.push_back(j);
  if (peaks.size() < 2) return false;
  std::partial_sort(peaks.begin(), peaks.begin() + 2, peaks.end(), [&](int a, int b) { return s.power[a] > s.power[b]; });
  int a = std::min(peaks[0], peaks[1]), b = std::max(peaks[0], peaks[1]);
  const double est_a = std::asin(s.sine[a]), est_b = std::asin(s.sine[b]);
  const double lo = std::min(az1, az2), hi = std::max(az1, az2), quarter = 0.25 * (hi - lo);
  if (std::abs(est_a - lo) > quarter || std::abs(est_b - hi) > quarter) return false;
  double dip = s.power[a];
  for (int j = a; j <= b; ++j) dip = std::min(dip, s.power[j]);
  const double weaker = std::min(s.power[a], s.power[b]);
  return dip > 0 ? 10.0 * std::log10(weaker / dip) >= dip_db : true;
}

bool resolved_by_estimates(std::vector<double> est, double az1, double az2) {
  if (est.size() < 2) return false;
  std::sort(est.begin(), est.begin() + 2);
  const double lo = std::min(az1, az2), hi = std::max(az1, az2), quarter = 0.25 * (hi - lo);
  return std::abs(est[0] - lo) <= quarter && std::abs(est[1] - hi) <= quarter;
}

double min_resolved(const std::vector<double>& sep, const std::vector<double>& prob, double required) {
  double best = -1;
  for (int i = static_cast<int>(sep.size()) - 1; i >= 0; --i) {
    if (prob[i] + 1e-12 < required) break;
    best = sep[i];
  }
  return best;
}

// The input sub-array as a radar of its own (one Tx at the origin, receivers at the ULA positions), so the
// subspace estimators see exactly the elements the other methods are given.
RadarConfig input_subarray_radar(const RadarConfig& radar, const UniformLine& ula, const std::vector<int>& input) {
  RadarConfig sub = radar;
  sub.name = radar.name + "-input";
  sub.array.tx_positions_m = {Vec3{0, 0, 0}};
  sub.array.tdm_tx_order = {0};
  sub.array.rx_positions_m.clear();
  for (int i : input) sub.array.rx_positions_m.push_back(Vec3{i * ula.spacing_m, 0, 0});
  sub.validate();
  return sub;
}

}  // namespace

ResolutionSummary measure_angular_resolution(const RadarConfig& radar, const ResolutionOptions& o,
                                             const ChannelCompleter& model, const std::string& model_name) {
  radar.validate();
  const UniformLine ula = radar.azimuth_ula();
  const int n = static_cast<int>(ula.channels.size());
  if (n < 4) throw Error("resolution: radar '" + radar.name + "' has a " + std::to_string(n) + "-element azimuth ULA; need at least 4");
  if (o.snr_db.empty()) throw Error("resolution: no SNR given");
  if (o.trials < 1) throw Error("resolution: trials must be at least 1");
  if (!(o.min_separation_deg > 0) || !(o.max_separation_deg >= o.min_separation_deg) || !(o.step_deg > 0))
    throw Error("resolution: separation sweep must satisfy 0 < min <= max and step > 0");
  if (!(o.required_probability > 0 && o.required_probability <= 1)) throw Error("resolution: required_probability must be in (0, 1]");
  if (o.spectrum_bins < 2 * n) throw Error("resolution: spectrum_bins must be at least twice the ULA length");
  std::vector<int> input = o.input_channels;
  if (input.empty()) {
    const int k = std::max(2, n / 4);
    for (int i = 0; i < k; ++i) input.push_back((n - k) / 2 + i);
  }
  std::vector<bool> known(n, false);
  for (int i : input) {
    if (i < 0 || i >= n) throw Error("resolution: input channel " + std::to_string(i) + " is not in the " + std::to_string(n) + "-element ULA");
    if (known[i]) throw Error("resolution: input channel " + std::to_string(i) + " listed twice");
    known[i] = true;
  }
  for (std::size_t i = 1; i < input.size(); ++i)
    if (input[i] != input[i - 1] + 1) throw Error("resolution: input channels must be contiguous (a sub-array), e.g. 6,7,8,9");
  const int k = static_cast<int>(input.size());
  const RadarConfig sub = input_subarray_radar(radar, ula, input);
  const double d_over_lambda = ula.spacing_m / radar.wavelength_m();

  RangeDopplerOptions rdo;
  rdo.threads = 1;  // parallelism is over trials
  const int rb = std::max(1, static_cast<int>(std::lround(o.range_fraction * radar.range_bins())));
  const int db = radar.waveform.chirp_loops_per_frame / 2;
  const double range_m = rb * radar.range_resolution_m();

  // Range-Doppler processing is linear, and the pair shares range and velocity, so each trial is a
  // superposition of one processed base response scaled by each channel's complex steering factor, plus
  // processed noise. Base responses come from the exact closed-form beat signal of one element at the
  // origin (narrowband array model: the element offsets change only the carrier phase). For real sampling
  // Re(z s) = Re(z) Re(s) - Im(z) Im(s), so two real base responses keep it exact.
  const bool real = radar.waveform.sampling == Sampling::Real;
  RadarConfig single = radar;
  single.array.tx_positions_m = {Vec3{0, 0, 0}};
  single.array.rx_positions_m = {Vec3{0, 0, 0}};
  single.array.tdm_tx_order = {0};
  RangeDopplerOptions single_o = rdo;
  single_o.compensate_tdm = false;
  RangeDopplerProcessor single_rdp(single, single_o);
  PointScatterer probe;
  probe.range_m = range_m;
  RadarConfig complex_single = single;
  complex_single.waveform.sampling = Sampling::Complex;
  const AdcCube base_signal = point_target_cube(complex_single, {probe}, {0.0, 1, 1});
  AdcCube re_part(1, base_signal.dim(1), base_signal.dim(2)), im_part(1, base_signal.dim(1), base_signal.dim(2));
  for (std::size_t i = 0; i < base_signal.size(); ++i) {
    re_part.data()[i] = cfloat(base_signal.data()[i].real(), 0);
    im_part.data()[i] = cfloat(base_signal.data()[i].imag(), 0);
  }
  const RangeDopplerCube base_re = real ? single_rdp.process(re_part) : RangeDopplerCube();
  const RangeDopplerCube base_im = real ? single_rdp.process(im_part) : RangeDopplerCube();
  RangeDopplerCube base_c;
  if (!real) {
    RangeDopplerProcessor complex_rdp(complex_single, single_o);
    base_c = complex_rdp.process(base_signal);
  }
  const double cell_power = real ? std::norm(base_re(0, rb, db)) : std::norm(base_c(0, rb, db));
  // Noise per ADC sample for a per-channel cell SNR: the windows' noise gain is the sum of squared weights.
  double wr2 = 0, wd2 = 0;
  for (float w : make_window(rdo.range_window, radar.waveform.samples_per_chirp)) wr2 += double(w) * w;
  for (float w : make_window(rdo.doppler_window, radar.waveform.chirp_loops_per_frame)) wd2 += double(w) * w;
  const std::size_t plane = static_cast<std::size_t>(radar.range_bins()) * radar.waveform.chirp_loops_per_frame;
  // n independent channels for the noise (positions only need to be distinct).
  RadarConfig noise_cfg = single;
  noise_cfg.array.rx_positions_m.assign(n, Vec3{0, 0, 0});
  for (int c = 0; c < n; ++c) noise_cfg.array.rx_positions_m[c] = Vec3{c * 1e-3, 0, 0};
  const RangeDopplerProcessor noise_rdp(noise_cfg, single_o);
  std::vector<Vec3> ula_pos;
  const auto va = radar.virtual_array();
  for (int c : ula.channels) ula_pos.push_back(va[c].position_m);

  ResolutionSummary summary;
  summary.reference_snr_db = o.reference_snr_db >= 0 ? o.reference_snr_db : *std::max_element(o.snr_db.begin(), o.snr_db.end());
  if (std::find(o.snr_db.begin(), o.snr_db.end(), summary.reference_snr_db) == o.snr_db.end())
    throw Error("resolution: reference SNR is not one of the swept SNRs");
  summary.methods = {"input_fft", "full_fft", "burg", "music"};
  if (model) summary.methods.push_back(model_name);
  summary.input_channels = input;
  std::vector<double> seps;
  for (double s = o.min_separation_deg; s <= o.max_separation_deg + 1e-9; s += o.step_deg) seps.push_back(s);
  const int n_methods = static_cast<int>(summary.methods.size());

  BeamformOptions music;
  music.sources = 2;
  music.subarray = std::max(3, k - 1);
  if (music.subarray > k) music.subarray = k;
  const int threads = o.threads <= 0 ? default_thread_count() : o.threads;

  for (std::size_t si = 0; si < o.snr_db.size(); ++si) {
    const double noise_power = cell_power / (std::pow(10.0, o.snr_db[si] / 10.0) * wr2 * wd2);
    std::vector<ResolutionCurve> curves(n_methods);
    for (int m = 0; m < n_methods; ++m) {
      curves[m].method = summary.methods[m];
      curves[m].snr_db = o.snr_db[si];
      curves[m].separation_deg = seps;
    }
    for (std::size_t pi = 0; pi < seps.size(); ++pi) {
      std::vector<std::vector<std::uint8_t>> hits(o.trials, std::vector<std::uint8_t>(n_methods, 0));
      std::vector<Array3<cfloat>> ula_rds(model ? o.trials : 0);
      std::vector<std::pair<double, double>> truth(o.trials);
      parallel_for(static_cast<std::size_t>(o.trials), threads, [&](std::size_t t0, std::size_t t1) {
        for (std::size_t t = t0; t < t1; ++t) {
          std::mt19937_64 rng(mix(o.seed ^ mix(si * 1000003ULL + pi * 7919ULL + t)));
          std::uniform_real_distribution<double> u(0.0, 1.0);
          const double centre = (2 * u(rng) - 1) * o.centre_spread_deg * kDeg, half = 0.5 * seps[pi] * kDeg;
          const double az[2] = {centre - half, centre + half};
          const double phase[2] = {2 * kPi * u(rng), 2 * kPi * u(rng)};
          truth[t] = {az[0], az[1]};
          // Noise: white ADC noise through the same processing (correlated bins exactly as in real data).
          AdcCube noise(n, radar.waveform.chirp_loops_per_frame, radar.waveform.samples_per_chirp);
          {
            std::normal_distribution<double> g(0.0, std::sqrt(real ? noise_power : noise_power / 2));
            for (std::size_t i = 0; i < noise.size(); ++i)
              noise.data()[i] = cfloat(static_cast<float>(g(rng)), real ? 0.0f : static_cast<float>(g(rng)));
          }
          RangeDopplerCube rd = noise_rdp.process(noise);
          for (int c = 0; c < n; ++c) {
            cfloat* dst = rd.plane(c);
            for (int q = 0; q < 2; ++q) {
              const double ux = std::sin(az[q]), uz = -std::cos(az[q]);
              const double path = ula_pos[c][0] * ux + ula_pos[c][2] * uz;
              const std::complex<double> z = std::polar(1.0, phase[q] - 2 * kPi * path / radar.wavelength_m());
              if (real) {
                const float zr = static_cast<float>(z.real()), zi = static_cast<float>(z.imag());
                const cfloat* br = base_re.plane(0);
                const cfloat* bi = base_im.plane(0);
                for (std::size_t i = 0; i < plane; ++i) dst[i] += zr * br[i] - zi * bi[i];
              } else {
                const cfloat zf(static_cast<float>(z.real()), static_cast<float>(z.imag()));
                const cfloat* b = base_c.plane(0);
                for (std::size_t i = 0; i < plane; ++i) dst[i] += zf * b[i];
              }
            }
          }
          std::vector<cfloat> full(n), in(k);
          for (int c = 0; c < n; ++c) full[c] = rd(c, rb, db);
          for (int c = 0; c < k; ++c) in[c] = full[input[c]];
          const auto& [a1, a2] = truth[t];
          hits[t][0] = resolved_in_spectrum(spectrum_of(in, o.spectrum_bins, d_over_lambda), a1, a2, o.dip_db);
          hits[t][1] = resolved_in_spectrum(spectrum_of(full, o.spectrum_bins, d_over_lambda), a1, a2, o.dip_db);
          std::vector<cfloat> burg(full);
          for (int c = 0; c < n; ++c)
            if (!known[c]) burg[c] = cfloat(0, 0);
          reconstruct_vector(burg, known, ReconstructionMethod::Burg);
          hits[t][2] = resolved_in_spectrum(spectrum_of(burg, o.spectrum_bins, d_over_lambda), a1, a2, o.dip_db);
          hits[t][3] = resolved_by_estimates(estimate_azimuths(in, sub, BeamformerKind::Music, music, 2), a1, a2);
          if (model) {
            Array3<cfloat>& cube = ula_rds[t];
            cube = Array3<cfloat>(n, rd.dim(1), rd.dim(2));
            for (int c = 0; c < n; ++c)
              if (known[c]) std::copy(rd.plane(c), rd.plane(c) + plane, cube.plane(c));
          }
        }
      });
      if (model) {
        // The model gets all trials of this separation in one call (it batches and parallelises internally).
        model(ula_rds, known);
        for (int t = 0; t < o.trials; ++t) {
          std::vector<cfloat> completed(n);
          for (int c = 0; c < n; ++c) completed[c] = ula_rds[t](c, rb, db);
          hits[t][4] = resolved_in_spectrum(spectrum_of(completed, o.spectrum_bins, d_over_lambda), truth[t].first,
                                            truth[t].second, o.dip_db);
        }
      }
      for (int m = 0; m < n_methods; ++m) {
        int count = 0;
        for (int t = 0; t < o.trials; ++t) count += hits[t][m];
        curves[m].resolved_probability.push_back(static_cast<double>(count) / o.trials);
      }
    }
    for (auto& c : curves) {
      c.min_separation_deg = min_resolved(c.separation_deg, c.resolved_probability, o.required_probability);
      summary.curves.push_back(c);
    }
  }
  for (const auto& m : summary.methods)
    for (const auto& c : summary.curves)
      if (c.method == m && c.snr_db == summary.reference_snr_db) summary.min_separation_deg.push_back(c.min_separation_deg);
  return summary;
}

std::string ResolutionSummary::to_json() const {
  using detail::json;
  json methods_json = json::object();
  for (std::size_t m = 0; m < methods.size(); ++m) {
    json per_snr = json::object(), curves_json = json::object();
    for (const auto& c : curves)
      if (c.method == methods[m]) {
        char key[32];
        std::snprintf(key, sizeof key, "%g", c.snr_db);
        per_snr[key] = c.min_separation_deg < 0 ? json(nullptr) : json(c.min_separation_deg);
        curves_json[key] = {{"separation_deg", c.separation_deg}, {"resolved_probability", c.resolved_probability}};
      }
    methods_json[methods[m]] = {
        {"min_separation_deg", min_separation_deg[m] < 0 ? json(nullptr) : json(min_separation_deg[m])},
        {"per_snr_db", per_snr},
        {"curves", curves_json}};
  }
  json j;
  j["methods"] = methods_json;
  j["reference_snr_db"] = reference_snr_db;
  j["input_channels"] = input_channels;
  // improvement_factor = input_fft / model (the last method when a model ran).
  json factor = nullptr;
  if (methods.size() == 5 && min_separation_deg[0] > 0 && min_separation_deg[4] > 0)
    factor = min_separation_deg[0] / min_separation_deg[4];
  j["improvement_factor"] = factor;
  json full_factor = nullptr;
  if (min_separation_deg[0] > 0 && min_separation_deg[1] > 0) full_factor = min_separation_deg[0] / min_separation_deg[1];
  j["full_array_factor"] = full_factor;
  return j.dump(2) + "\n";
}

void write_resolution_outputs(const std::string& dir, const ResolutionSummary& s) {
  make_directories(dir);
  write_text_atomic(dir + "/resolution.json", s.to_json());
  std::map<double, std::vector<LineSeries>> by_snr;
  for (const auto& c : s.curves) by_snr[c.snr_db].push_back({c.method, c.separation_deg, c.resolved_probability});
  for (const auto& [snr, series] : by_snr) {
    LinePlotOptions lo;
    char title[96], file[64];
    std::snprintf(title, sizeof title, "two-target resolution, SNR %g dB", snr);
    std::snprintf(file, sizeof file, "/resolution_snr%gdB.png", snr);
    lo.title = title;
    lo.x_label = "separation (deg)";
    lo.y_label = "resolved probability";
    write_png(dir + file, render_line_plot(series, lo));
  }
}

}  // namespace r2s2
