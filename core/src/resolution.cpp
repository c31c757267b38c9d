// The two-target angular resolution study (resolution.h, docs/core.md).
#include "r2s2/core/constants.h"
#include "r2s2/core/resolution.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <random>

#include "r2s2/core/detail/json_strict.h"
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

// Processed response of one unit echo per TDM slot (element at the origin, so only the slot's firing delay
// and the TDM compensation differ), over the whole range-Doppler map. Real sampling keeps two real
// responses, of the real and imaginary parts of the complex beat signal: Re(z s) = Re(z) Re(s) - Im(z) Im(s).
struct BaseResponse {
  int slots = 0;
  std::vector<RangeDopplerCube> re, im;  // per slot, (1, R, D); complex sampling: im empty, re = response
  int doppler_cell = 0;                  // Doppler bin of the peak at the targets' range bin
};

struct Geometry {
  const RadarConfig* radar = nullptr;
  RadarConfig slot_radar;  // one Rx at the origin, every Tx at the origin, the radar's TDM order
  RadarConfig complex_slot_radar;
  RangeDopplerOptions rdo;
  std::unique_ptr<RangeDopplerProcessor> slot_rdp;  // for slot_radar (real) or complex_slot_radar
  bool real = true;
  int rb = 0;  // targets' range bin
  double range_m = 0;
  int range_bins = 0, doppler_bins = 0;
};

BaseResponse base_response(const Geometry& g, double velocity_mps) {
  PointScatterer probe;
  probe.range_m = g.range_m;
  probe.velocity_mps = velocity_mps;
  PointTargetCubeOptions po;
  po.threads = 1;
  const AdcCube sig = point_target_cube(g.complex_slot_radar, {probe}, po);
  BaseResponse b;
  b.slots = static_cast<int>(sig.dim(0));
  // Channels are processed independently (FFTs, then the TDM phase of each channel's slot), so one pass
  // over the slot radar's cube gives every slot's response.
  auto split = [&](const RangeDopplerCube& rd, std::vector<RangeDopplerCube>& out) {
    for (int s = 0; s < b.slots; ++s) {
      RangeDopplerCube one(1, rd.dim(1), rd.dim(2));
      std::copy(rd.plane(s), rd.plane(s) + rd.dim(1) * rd.dim(2), one.plane(0));
      out.push_back(std::move(one));
    }
  };
  if (g.real) {
    AdcCube re(sig.dim(0), sig.dim(1), sig.dim(2)), im(sig.dim(0), sig.dim(1), sig.dim(2));
    for (std::size_t i = 0; i < sig.size(); ++i) {
      re.data()[i] = cfloat(sig.data()[i].real(), 0);
      im.data()[i] = cfloat(sig.data()[i].imag(), 0);
    }
    split(g.slot_rdp->process(re), b.re);
    split(g.slot_rdp->process(im), b.im);
  } else {
    split(g.slot_rdp->process(sig), b.re);
  }
  // The cell the pair is scored at: the strongest Doppler bin of slot 0 at the targets' range.
  double best = -1;
  for (int d = 0; d < g.doppler_bins; ++d) {
    const double p = std::norm(b.re[0](0, g.rb, d)) + (g.real ? std::norm(b.im[0](0, g.rb, d)) : 0.0);
    if (p > best) best = p, b.doppler_cell = d;
  }
  return b;
}

// One trial's draws and precomputed data, reused at every separation.
struct Trial {
  double centre = 0;           // rad
  double phase[2] = {0, 0};    // rad
  double amplitude[2] = {1, 1};
  std::shared_ptr<const BaseResponse> base;
  std::vector<cfloat> noise_cell;  // per ULA channel, at the scored cell
  Array3<cfloat> noise_window;     // (ULA channel, model window), known channels only, when a model runs
  int d0 = 0;                      // first Doppler bin of the model window
  int cell() const { return base->doppler_cell; }
};

struct ConditionSpec {
  std::string name, description;
  bool training_like = false;
};

// Everything measure_angular_resolution derives once from the radar and options.
struct Study {
  const RadarConfig* radar = nullptr;
  const ResolutionOptions* o = nullptr;
  Geometry g;
  UniformLine ula;
  int n = 0, k = 0;
  std::vector<int> input;
  std::vector<bool> known;
  std::vector<int> slot_of;        // per ULA channel: its TDM slot
  std::vector<int> virtual_of;     // per ULA channel: its virtual channel
  std::vector<Vec3> ula_pos;       // per ULA channel
  RadarConfig sub;
  double d_over_lambda = 0, wavelength = 0;
  BeamformOptions music;
  int threads = 1;
  std::unique_ptr<RangeDopplerProcessor> noise_rdp;  // the radar's own processing
  std::shared_ptr<const BaseResponse> zero_base;     // zero Doppler
  double cell_power = 0, noise_gain = 0;             // unit echo's cell power; windows' noise power gain
};

// Complex factor of target q on ULA channel c for trial t (device errors included when `gains` is set).
std::complex<double> steering(const Study& st, const Trial& t, int q, double az, int c,
                              const std::vector<std::complex<double>>& gains) {
  const double ux = std::sin(az), uz = -std::cos(az);
  const double path = st.ula_pos[c][0] * ux + st.ula_pos[c][2] * uz;
  std::complex<double> z = std::polar(t.amplitude[q], t.phase[q] - 2 * kPi * path / st.wavelength);
  if (!gains.empty()) z *= gains[c];
  return z;
}

// Adds the pair's echo at ULA channel c to `dst` over a window [r0, r0 + nr) x [d0, d0 + nd) of the map.
void add_echo(const Study& st, const Trial& t, const double az[2], int c, const std::vector<std::complex<double>>& gains,
              cfloat* dst, int r0, int nr, int d0, int nd) {
  const BaseResponse& b = *t.base;
  const int s = st.slot_of[c];
  const int D = st.g.doppler_bins;
  for (int q = 0; q < 2; ++q) {
    const std::complex<double> z = steering(st, t, q, az[q], c, gains);
    if (st.g.real) {
      const float zr = static_cast<float>(z.real()), zi = static_cast<float>(z.imag());
      for (int r = 0; r < nr; ++r) {
        const cfloat* br = b.re[s].plane(0) + static_cast<std::size_t>(r0 + r) * D + d0;
        const cfloat* bi = b.im[s].plane(0) + static_cast<std::size_t>(r0 + r) * D + d0;
        cfloat* o = dst + static_cast<std::size_t>(r) * nd;
        for (int d = 0; d < nd; ++d) o[d] += zr * br[d] - zi * bi[d];
      }
    } else {
      const cfloat zf(static_cast<float>(z.real()), static_cast<float>(z.imag()));
      for (int r = 0; r < nr; ++r) {
        const cfloat* br = b.re[s].plane(0) + static_cast<std::size_t>(r0 + r) * D + d0;
        cfloat* o = dst + static_cast<std::size_t>(r) * nd;
        for (int d = 0; d < nd; ++d) o[d] += zf * br[d];
      }
    }
  }
}

int first_bin(int centre, int window, int total) { return std::clamp(centre - window / 2, 0, total - window); }

std::vector<std::complex<double>> device_gains(const Study& st, const DeviceErrors& dev) {
  std::vector<std::complex<double>> g(st.n, std::complex<double>(1, 0));
  for (int c = 0; c < st.n; ++c) {
    const int v = st.virtual_of[c];
    if (!dev.channel_gains_db.empty()) g[c] *= std::pow(10.0, dev.channel_gains_db[v] / 20.0);
    if (!dev.channel_phases_deg.empty()) g[c] *= std::polar(1.0, dev.channel_phases_deg[v] * kDeg);
  }
  return g;
}

// Draws trial `index` of stream (condition, SNR) and precomputes its noise; win_r x win_d (0 = no model) is
// the model window, starting at range bin r0 and centred on the trial's Doppler cell where the map allows.
Trial make_trial(const Study& st, std::uint64_t condition, std::uint64_t snr_index, std::uint64_t index,
                 bool training_like, double noise_power, int win_r, int win_d, int r0, AdcCube& noise) {
  const ResolutionOptions& o = *st.o;
  const Geometry& g = st.g;
  Trial t;
  std::mt19937_64 rng(mix(o.seed ^ mix((condition + 1) * 0x100000001b3ULL + snr_index * 1000003ULL + index * 7919ULL)));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  t.centre = (2 * u(rng) - 1) * o.centre_spread_deg * kDeg;
  t.phase[0] = 2 * kPi * u(rng);
  t.phase[1] = 2 * kPi * u(rng);
  if (training_like) {
    const double weak = std::pow(10.0, -o.weaker_target_db / 20.0);
    if (u(rng) < 0.5)
      t.amplitude[1] = weak;
    else
      t.amplitude[0] = weak;
    const double v = (2 * u(rng) - 1) * o.velocity_fraction * st.radar->max_velocity_mps();
    t.base = std::make_shared<const BaseResponse>(base_response(g, v));
  } else {
    t.base = st.zero_base;
  }
  // White ADC noise through the radar's own processing (bins correlated exactly as in real data).
  std::normal_distribution<double> gauss(0.0, std::sqrt(g.real ? noise_power : noise_power / 2));
  for (std::size_t i = 0; i < noise.size(); ++i)
    noise.data()[i] = cfloat(static_cast<float>(gauss(rng)), g.real ? 0.0f : static_cast<float>(gauss(rng)));
  const RangeDopplerCube rd = st.noise_rdp->process(noise);
  t.noise_cell.resize(st.n);
  for (int c = 0; c < st.n; ++c) t.noise_cell[c] = rd(st.ula.channels[c], g.rb, t.cell());
  if (win_r > 0) {
    t.d0 = first_bin(t.cell(), win_d, g.doppler_bins);
    t.noise_window = Array3<cfloat>(st.n, win_r, win_d, cfloat(0, 0));
    for (int c = 0; c < st.n; ++c)
      if (st.known[c])
        for (int r = 0; r < win_r; ++r)
          for (int d = 0; d < win_d; ++d) t.noise_window(c, r, d) = rd(st.ula.channels[c], r0 + r, t.d0 + d);
  }
  return t;
}

// The model's input for trial t at a separation: the known channels of the window, the rest zero.
Array3<cfloat> model_input(const Study& st, const Trial& t, double half_rad, const std::vector<std::complex<double>>& gains,
                           int r0) {
  const double az[2] = {t.centre - half_rad, t.centre + half_rad};
  Array3<cfloat> cube = t.noise_window;
  const int wr = static_cast<int>(cube.dim(1)), wd = static_cast<int>(cube.dim(2));
  for (int c = 0; c < st.n; ++c)
    if (st.known[c]) add_echo(st, t, az, c, gains, cube.plane(c), r0, wr, t.d0, wd);
  return cube;
}

// The completed array at (r, d) of a cube the model returned, checked for shape.
std::vector<cfloat> completed_cell(const Array3<cfloat>& cube, int n, int wr, int wd, int r, int d) {
  if (cube.dim(0) != static_cast<std::size_t>(n) || cube.dim(1) != static_cast<std::size_t>(wr) ||
      cube.dim(2) != static_cast<std::size_t>(wd))
    throw Error("resolution: the model returned a cube of another shape than it was given");
  std::vector<cfloat> v(n);
  for (int c = 0; c < n; ++c) v[c] = cube(c, r, d);
  return v;
}

double relative_change(const std::vector<cfloat>& a, const std::vector<cfloat>& ref) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    num += std::norm(cdouble(a[i]) - cdouble(ref[i]));
    den += std::norm(cdouble(ref[i]));
  }
  return den > 0 ? std::sqrt(num / den) : (num > 0 ? 1.0 : 0.0);
}

// The smallest window (sides multiples of `multiple`, grown together up to the whole map) on which the
// completed target cell of every probe stays within the tolerance of its whole-map value.
struct WindowChoice {
  int range_bins = 0, doppler_bins = 0;
  double deviation = 0;
};

WindowChoice choose_window(const Study& st, const ChannelCompleter& model, const std::vector<ConditionSpec>& conditions,
                           const std::vector<std::complex<double>>& dev_gains) {
  const ResolutionOptions& o = *st.o;
  const Geometry& g = st.g;
  const int R = g.range_bins, D = g.doppler_bins, m = std::max(1, model.size_multiple);
  std::vector<std::pair<int, int>> candidates;
  for (int s = m;; s += m) {
    const int wr = std::min(s, R), wd = std::min(s, D);  // a side capped at the map is the whole axis
    if (wr == R && wd == D) break;
    candidates.push_back({wr, wd});
  }
  WindowChoice whole{R, D, 0.0};
  if (candidates.empty() || o.window_probes < 1) return whole;
  // Probes at the highest SNR, alternating conditions, separations spread over the sweep; their own stream.
  const double snr = *std::max_element(o.snr_db.begin(), o.snr_db.end());
  const double noise_power = st.cell_power / (std::pow(10.0, snr / 10.0) * st.noise_gain);
  const int probes = o.window_probes;
  std::vector<Trial> trials(probes);
  std::vector<double> half(probes);
  std::vector<const std::vector<std::complex<double>>*> gains(probes);
  static const std::vector<std::complex<double>> no_gains;
  parallel_for(static_cast<std::size_t>(probes), st.threads, [&](std::size_t a, std::size_t b) {
    AdcCube noise(st.radar->num_virtual_channels(), st.radar->waveform.chirp_loops_per_frame, st.radar->waveform.samples_per_chirp);
    for (std::size_t i = a; i < b; ++i) {
      const ConditionSpec& cond = conditions[i % conditions.size()];
      trials[i] = make_trial(st, 1000, 0, i, cond.training_like, noise_power, R, D, 0, noise);
      gains[i] = cond.training_like ? &dev_gains : &no_gains;
      const double f = (static_cast<double>(i) + 0.5) / probes;
      half[i] = 0.5 * kDeg * (o.min_separation_deg + (o.max_separation_deg - o.min_separation_deg) * f);
    }
  });
  std::vector<Array3<cfloat>> full(probes);
  for (int i = 0; i < probes; ++i) full[i] = model_input(st, trials[i], half[i], *gains[i], 0);
  std::vector<Array3<cfloat>> done = full;
  model.complete(done, st.known);
  std::vector<std::vector<cfloat>> ref(probes);
  for (int i = 0; i < probes; ++i) ref[i] = completed_cell(done[i], st.n, R, D, g.rb, trials[i].cell());
  for (const auto& [wr, wd] : candidates) {
    const int r0 = first_bin(g.rb, wr, R);
    std::vector<Array3<cfloat>> cubes(probes);
    std::vector<int> d0(probes);
    for (int i = 0; i < probes; ++i) {
      d0[i] = first_bin(trials[i].cell(), wd, D);
      cubes[i] = Array3<cfloat>(st.n, wr, wd);
      for (int c = 0; c < st.n; ++c)
        for (int r = 0; r < wr; ++r)
          for (int d = 0; d < wd; ++d) cubes[i](c, r, d) = full[i](c, r0 + r, d0[i] + d);
    }
    model.complete(cubes, st.known);
    double worst = 0;
    for (int i = 0; i < probes; ++i)
      worst = std::max(worst, relative_change(completed_cell(cubes[i], st.n, wr, wd, g.rb - r0, trials[i].cell() - d0[i]), ref[i]));
    if (worst <= o.window_tolerance) return {wr, wd, worst};
  }
  return whole;
}

}  // namespace

std::pair<double, double> wilson_interval(int successes, int trials, double z) {
  if (trials <= 0) throw Error("wilson_interval: trials must be positive");
  if (successes < 0 || successes > trials) throw Error("wilson_interval: successes outside [0, trials]");
  const double nn = trials, p = successes / nn, z2 = z * z;
  const double denom = 1 + z2 / nn;
  const double centre = (p + z2 / (2 * nn)) / denom;
  const double half = z / denom * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

std::pair<double, double> search_threshold(const std::function<double(double)>& rate, double min, double max,
                                           double step, double precision, double required) {
  if (!(min > 0) || !(max >= min) || !(step > 0) || !(precision > 0))
    throw Error("resolution: the sweep needs 0 < min <= max, coarse step > 0 and precision > 0");
  std::vector<double> grid;
  for (int i = 0;; ++i) {
    const double s = min + i * step;
    if (s > max - 1e-9) break;
    grid.push_back(s);
  }
  grid.push_back(max);
  // The bracket's lower end is the largest failing grid point, so walk down from the top and stop at the
  // first failure: points below it cannot change the result, and a method that fails high costs one score.
  int last_fail = -1;
  for (int i = static_cast<int>(grid.size()) - 1; i >= 0; --i)
    if (!(rate(grid[i]) + 1e-12 >= required)) {
      last_fail = i;
      break;
    }
  if (last_fail == static_cast<int>(grid.size()) - 1) return {max, -1.0};
  if (last_fail < 0) return {-1.0, min};
  double lo = grid[last_fail], hi = grid[last_fail + 1];
  while (hi - lo > precision + 1e-9) {
    const double mid = 0.5 * (lo + hi);
    if (rate(mid) + 1e-12 >= required)
      hi = mid;
    else
      lo = mid;
  }
  return {lo, hi};
}

DeviceErrors load_device_errors(const std::string& dataset_dir, const RadarConfig& radar) {
  using detail::json;
  const std::string path = dataset_dir + "/manifest.json";
  json m;
  try {
    m = json::parse(read_text_file(path));
  } catch (const json::exception& e) {
    throw Error(path + ": not valid JSON (" + e.what() + ")");
  }
  DeviceErrors d;
  d.source = path + ": no provenance.device channel errors; ideal array used";
  if (!m.is_object() || !m.contains("provenance")) return d;
  const json& prov = m["provenance"];
  if (!prov.is_object() || !prov.contains("device")) return d;
  const json& dev = prov["device"];
  if (!dev.is_object()) throw Error(path + ": key 'provenance.device' must be an object");
  const std::size_t want = static_cast<std::size_t>(radar.num_virtual_channels());
  auto read = [&](const char* key, std::vector<double>& out) {
    if (!dev.contains(key)) return;
    const json& v = dev[key];
    if (!v.is_array()) throw Error(path + ": key 'provenance.device." + key + "' must be an array of numbers");
    for (const json& x : v) {
      if (!x.is_number() || !std::isfinite(x.get<double>()))
        throw Error(path + ": key 'provenance.device." + key + "' holds a value that is not a finite number");
      out.push_back(x.get<double>());
    }
    if (out.size() != want)
      throw Error(path + ": key 'provenance.device." + key + "' has " + std::to_string(out.size()) +
                  " values but radar '" + radar.name + "' has " + std::to_string(want) + " virtual channels");
  };
  read("channel_gains_db", d.channel_gains_db);
  read("channel_phases_deg", d.channel_phases_deg);
  if (!d.ideal()) d.source = path + " (provenance.device)";
  return d;
}

namespace {

// The options' checks that need the radar (the ULA length n included).
void check_resolution_options(const RadarConfig& radar, const ResolutionOptions& o, int n) {
  if (n < 4) throw Error("resolution: radar '" + radar.name + "' has a " + std::to_string(n) + "-element azimuth ULA; need at least 4");
  if (o.snr_db.empty()) throw Error("resolution: no SNR given");
  for (double s : o.snr_db)
    if (!std::isfinite(s)) throw Error("resolution: SNRs must be finite");
  if (o.trials < 1) throw Error("resolution: trials must be at least 1");
  if (!(o.min_separation_deg > 0) || !(o.max_separation_deg >= o.min_separation_deg) || !(o.coarse_step_deg > 0) ||
      !(o.precision_deg > 0))
    throw Error("resolution: separation sweep must satisfy 0 < min <= max, coarse_step_deg > 0 and precision_deg > 0");
  if (!(o.required_probability > 0 && o.required_probability <= 1)) throw Error("resolution: required_probability must be in (0, 1]");
  if (o.spectrum_bins < 2 * n) throw Error("resolution: spectrum_bins must be at least twice the ULA length");
  if (!(o.weaker_target_db >= 0) || !std::isfinite(o.weaker_target_db)) throw Error("resolution: weaker_target_db must be >= 0");
  if (!(o.velocity_fraction > 0 && o.velocity_fraction <= 1)) throw Error("resolution: velocity_fraction must be in (0, 1]");
  if (!(o.range_fraction > 0 && o.range_fraction < 1)) throw Error("resolution: range_fraction must be in (0, 1)");
  if (!(o.window_tolerance >= 0) || !std::isfinite(o.window_tolerance)) throw Error("resolution: window_tolerance must be >= 0");
  const std::size_t nv = static_cast<std::size_t>(radar.num_virtual_channels());
  for (const auto* list : {&o.device.channel_gains_db, &o.device.channel_phases_deg}) {
    if (!list->empty() && list->size() != nv)
      throw Error("resolution: device errors have " + std::to_string(list->size()) + " values but radar '" + radar.name +
                  "' has " + std::to_string(nv) + " virtual channels");
    for (double v : *list)
      if (!std::isfinite(v)) throw Error("resolution: device errors hold a non-finite value");
  }
}

// The input sub-array: the options' channels, or the central quarter of the ULA (at least 2).
void choose_input_channels(Study& st) {
  const int n = st.n;
  st.input = st.o->input_channels;
  if (st.input.empty()) {
    const int k = std::max(2, n / 4);
    for (int i = 0; i < k; ++i) st.input.push_back((n - k) / 2 + i);
  }
  st.known.assign(n, false);
  for (int i : st.input) {
    if (i < 0 || i >= n) throw Error("resolution: input channel " + std::to_string(i) + " is not in the " + std::to_string(n) + "-element ULA");
    if (st.known[i]) throw Error("resolution: input channel " + std::to_string(i) + " listed twice");
    st.known[i] = true;
  }
  for (std::size_t i = 1; i < st.input.size(); ++i)
    if (st.input[i] != st.input[i - 1] + 1) throw Error("resolution: input channels must be contiguous (a sub-array), e.g. 6,7,8,9");
  st.k = static_cast<int>(st.input.size());
}

// Geometry. Range-Doppler processing is linear and the pair shares range and velocity, so each trial is
// a superposition of one processed unit response per TDM slot, scaled by each channel's complex steering
// factor, plus processed noise. The responses come from the exact closed-form beat signal of one element
// at the origin (narrowband array model: the element offsets change only the carrier phase).
void set_up_geometry(Study& st) {
  const RadarConfig& radar = *st.radar;
  const ResolutionOptions& o = *st.o;
  Geometry& g = st.g;
  g.radar = &radar;
  g.rdo.threads = 1;  // parallelism is over trials
  // The pair's echo is a superposition of per-slot responses of a one-element slot radar, so the TDM
  // hypothesis cannot be tested per cell here: on that two-"element" aperture every hypothesis is a perfect
  // plane wave, the decision is a floating-point tie, and a flipped slot broke the array in about a fifth of
  // the training-like trials. The targets' velocities lie inside the unambiguous band, where the right
  // hypothesis is 0, which plain TDM compensation gives.
  g.rdo.disambiguate_tdm = false;
  g.real = radar.waveform.sampling == Sampling::Real;
  g.range_bins = radar.range_bins();
  g.doppler_bins = radar.waveform.chirp_loops_per_frame;
  g.rb = std::clamp(static_cast<int>(std::lround(o.range_fraction * g.range_bins)), 1, g.range_bins - 2);
  g.range_m = g.rb * radar.range_resolution_m();
  g.slot_radar = radar;
  // Transmitters 1 mm apart along x: distinct, as the config requires, and without effect on the probe,
  // which lies at broadside (azimuth and elevation 0), where an x offset changes no path length.
  g.slot_radar.array.tx_positions_m.clear();
  for (std::size_t i = 0; i < radar.array.tx_positions_m.size(); ++i)
    g.slot_radar.array.tx_positions_m.push_back(Vec3{1e-3 * static_cast<double>(i), 0, 0});
  g.slot_radar.array.rx_positions_m = {Vec3{0, 0, 0}};
  g.complex_slot_radar = g.slot_radar;
  g.complex_slot_radar.waveform.sampling = Sampling::Complex;
  g.slot_rdp = std::make_unique<RangeDopplerProcessor>(g.real ? g.slot_radar : g.complex_slot_radar, g.rdo);
  const auto va = radar.virtual_array();
  for (int c : st.ula.channels) {
    st.ula_pos.push_back(va[c].position_m);
    st.slot_of.push_back(va[c].tdm_slot);
    st.virtual_of.push_back(c);
  }
  st.zero_base = std::make_shared<const BaseResponse>(base_response(g, 0.0));
  // Cell power of a unit echo. For real sampling the steering factor z enters as Re(z) P(Re s) - Im(z) P(Im s),
  // whose positive-frequency cell is z times P(Re s) there, so the real part's response gives it.
  st.cell_power = std::norm(st.zero_base->re[0](0, g.rb, st.zero_base->doppler_cell));
  // Noise per ADC sample for a per-channel cell SNR: the windows' noise gain is the sum of squared weights.
  double wr2 = 0, wd2 = 0;
  for (float w : make_window(g.rdo.range_window, radar.waveform.samples_per_chirp)) wr2 += double(w) * w;
  for (float w : make_window(g.rdo.doppler_window, radar.waveform.chirp_loops_per_frame)) wd2 += double(w) * w;
  st.noise_gain = wr2 * wd2;
  st.noise_rdp = std::make_unique<RangeDopplerProcessor>(radar, g.rdo);
}

// The summary before any scoring: options, reference SNR and the methods (the model, when given, fifth).
ResolutionSummary start_summary(const Study& st, const ChannelCompleter& model, const std::string& model_name) {
  const ResolutionOptions& o = *st.o;
  ResolutionSummary summary;
  summary.options = o;
  summary.options.input_channels = st.input;
  summary.reference_snr_db = o.reference_snr_db >= 0 ? o.reference_snr_db : *std::max_element(o.snr_db.begin(), o.snr_db.end());
  if (std::find(o.snr_db.begin(), o.snr_db.end(), summary.reference_snr_db) == o.snr_db.end())
    throw Error("resolution: reference SNR is not one of the swept SNRs");
  summary.methods = {"input_fft", "full_fft", "burg", "music"};
  if (model) summary.methods.push_back(model_name);
  summary.input_channels = st.input;
  return summary;
}

std::vector<ConditionSpec> study_conditions(const RadarConfig& radar, const ResolutionOptions& o) {
  std::vector<ConditionSpec> conditions = {{"ideal", "equal powers, zero Doppler, ideal array", false}};
  if (o.training_like) {
    char desc[512];
    std::snprintf(desc, sizeof desc, "second target %g dB weaker, velocity uniform in +-%.3g m/s, device errors: %s",
                  o.weaker_target_db, o.velocity_fraction * radar.max_velocity_mps(), o.device.source.c_str());
    conditions.push_back({"training_like", desc, true});
  }
  return conditions;
}

// The model's window of the range-Doppler map: win_r x win_d bins from range bin r0 (all 0 without a model).
struct ModelWindow {
  int win_r = 0, win_d = 0, r0 = 0;
};

// Fixed by the completer (0 = whole axis) or chosen on probe trials; recorded in the summary.
ModelWindow model_window(const Study& st, const ChannelCompleter& model, const std::vector<ConditionSpec>& conditions,
                         const std::vector<std::complex<double>>& dev_gains, ResolutionSummary& summary) {
  const Geometry& g = st.g;
  ModelWindow w;
  if (!model) return w;
  if (model.range_bins < 0 || model.doppler_bins < 0 || model.size_multiple < 1)
    throw Error("resolution: model cube size must not be negative and size_multiple at least 1");
  if (model.auto_window) {
    const WindowChoice c = choose_window(st, model, conditions, dev_gains);
    w.win_r = c.range_bins;
    w.win_d = c.doppler_bins;
    summary.model_window_deviation = c.deviation;
  } else {
    w.win_r = model.range_bins == 0 ? g.range_bins : std::min(model.range_bins, g.range_bins);
    w.win_d = model.doppler_bins == 0 ? g.doppler_bins : std::min(model.doppler_bins, g.doppler_bins);
    if (w.win_r == g.range_bins && w.win_d == g.doppler_bins) summary.model_window_deviation = 0;
  }
  w.r0 = first_bin(g.rb, w.win_r, g.range_bins);
  summary.model_range_bins = w.win_r;
  summary.model_doppler_bins = w.win_d;
  return w;
}

// Which of the four baseline methods (input FFT, full FFT, Burg, MUSIC) resolve the pair of trial t at a
// half separation; `method` >= 0 scores that method only.
std::array<std::uint8_t, 4> baseline_hits(const Study& st, const Trial& t, double half,
                                          const std::vector<std::complex<double>>& gains, int method) {
  const ResolutionOptions& o = *st.o;
  const int n = st.n, k = st.k;
  const double az[2] = {t.centre - half, t.centre + half};
  std::vector<cfloat> full(t.noise_cell), in(k);
  for (int c = 0; c < n; ++c) add_echo(st, t, az, c, gains, &full[c], st.g.rb, 1, t.cell(), 1);
  for (int c = 0; c < k; ++c) in[c] = full[st.input[c]];
  auto want = [&](int m) { return method < 0 || method == m; };
  std::array<std::uint8_t, 4> hits = {0, 0, 0, 0};
  if (want(0)) hits[0] = resolved_in_spectrum(spectrum_of(in, o.spectrum_bins, st.d_over_lambda), az[0], az[1], o.dip_db);
  if (want(1)) hits[1] = resolved_in_spectrum(spectrum_of(full, o.spectrum_bins, st.d_over_lambda), az[0], az[1], o.dip_db);
  if (want(2)) {
    std::vector<cfloat> burg(full);
    for (int c = 0; c < n; ++c)
      if (!st.known[c]) burg[c] = cfloat(0, 0);
    reconstruct_vector(burg, st.known, ReconstructionMethod::Burg);
    hits[2] = resolved_in_spectrum(spectrum_of(burg, o.spectrum_bins, st.d_over_lambda), az[0], az[1], o.dip_db);
  }
  if (want(3)) hits[3] = resolved_by_estimates(estimate_azimuths(in, st.sub, BeamformerKind::Music, st.music, 2), az[0], az[1]);
  return hits;
}

// Resolved counts of one (condition, SNR) over its trials, per method and separation. Counts are cached per
// method, so grid points are scored once.
class SeparationScores {
 public:
  SeparationScores(const Study& st, const ChannelCompleter& model, const std::vector<Trial>& trials,
                   const std::vector<std::complex<double>>& gains, const ModelWindow& win, int n_methods, int model_index)
      : st_(st), model_(model), trials_(trials), gains_(gains), win_(win), model_index_(model_index), cache_(n_methods) {}

  // Scores one separation for one method (-1 = every method but the model) over all trials.
  void score(double sep_deg, int method) {
    if (model_ && method == model_index_)
      score_model(sep_deg);
    else
      score_baselines(sep_deg, method);
  }
  // Resolved fraction of a method at a separation, scored on first use.
  double rate(int method, double sep_deg) {
    auto it = cache_[method].find(sep_deg);
    if (it == cache_[method].end()) {
      score(sep_deg, method);
      it = cache_[method].find(sep_deg);
    }
    return static_cast<double>(it->second) / st_.o->trials;
  }
  const std::map<double, int>& counts(int method) const { return cache_[method]; }

 private:
  void score_model(double sep_deg) {
    const ResolutionOptions& o = *st_.o;
    const double half = 0.5 * sep_deg * kDeg;
    constexpr int kChunk = 64;  // cubes per completer call: bounded memory, full batches
    int count = 0;
    for (int c0 = 0; c0 < o.trials; c0 += kChunk) {
      const int c1 = std::min(o.trials, c0 + kChunk);
      std::vector<Array3<cfloat>> cubes(c1 - c0);
      parallel_for(static_cast<std::size_t>(c1 - c0), st_.threads, [&](std::size_t a, std::size_t b) {
        for (std::size_t i = a; i < b; ++i) cubes[i] = model_input(st_, trials_[c0 + i], half, gains_, win_.r0);
      });
      model_.complete(cubes, st_.known);
      for (int i = 0; i < c1 - c0; ++i) {
        const Trial& t = trials_[c0 + i];
        const std::vector<cfloat> completed =
            completed_cell(cubes[i], st_.n, win_.win_r, win_.win_d, st_.g.rb - win_.r0, t.cell() - t.d0);
        count += resolved_in_spectrum(spectrum_of(completed, o.spectrum_bins, st_.d_over_lambda), t.centre - half,
                                      t.centre + half, o.dip_db);
      }
    }
    cache_[model_index_][sep_deg] = count;
  }

  void score_baselines(double sep_deg, int method) {
    const ResolutionOptions& o = *st_.o;
    const double half = 0.5 * sep_deg * kDeg;
    std::vector<std::array<std::uint8_t, 4>> hits(o.trials);
    parallel_for(static_cast<std::size_t>(o.trials), st_.threads, [&](std::size_t t0, std::size_t t1) {
      for (std::size_t ti = t0; ti < t1; ++ti) hits[ti] = baseline_hits(st_, trials_[ti], half, gains_, method);
    });
    for (int m = 0; m < 4; ++m) {
      if (method >= 0 && method != m) continue;
      int count = 0;
      for (const auto& h : hits) count += h[m];
      cache_[m][sep_deg] = count;
    }
  }

  const Study& st_;
  const ChannelCompleter& model_;
  const std::vector<Trial>& trials_;
  const std::vector<std::complex<double>>& gains_;
  const ModelWindow& win_;
  const int model_index_;
  std::vector<std::map<double, int>> cache_;
};

// One method's curve: the threshold bracket and every separation scored on the way.
ResolutionCurve resolution_curve(const ResolutionOptions& o, const std::string& condition, const std::string& method,
                                 double snr_db, const std::map<double, int>& counts, double lo, double hi) {
  ResolutionCurve c;
  c.condition = condition;
  c.method = method;
  c.snr_db = snr_db;
  c.trials = o.trials;
  c.min_separation_deg = hi;
  c.bracket_low_deg = lo;
  for (const auto& [sep, count] : counts) {
    ResolutionPoint p;
    p.separation_deg = sep;
    p.resolved = count;
    p.probability = static_cast<double>(count) / o.trials;
    std::tie(p.ci95_low, p.ci95_high) = wilson_interval(count, o.trials);
    c.points.push_back(p);
  }
  return c;
}

// Every method's curve for condition ci at SNR si, appended to the summary.
void measure_at_snr(const Study& st, const ChannelCompleter& model, std::size_t ci, const ConditionSpec& cond,
                    std::size_t si, const std::vector<std::complex<double>>& gains, const ModelWindow& win,
                    ResolutionSummary& summary) {
  const ResolutionOptions& o = *st.o;
  const RadarConfig& radar = *st.radar;
  const std::size_t nv = static_cast<std::size_t>(radar.num_virtual_channels());
  const double noise_power = st.cell_power / (std::pow(10.0, o.snr_db[si] / 10.0) * st.noise_gain);
  // Per-trial draws and noise, shared by every separation (common random numbers).
  std::vector<Trial> trials(o.trials);
  parallel_for(static_cast<std::size_t>(o.trials), st.threads, [&](std::size_t t0, std::size_t t1) {
    AdcCube noise(nv, radar.waveform.chirp_loops_per_frame, radar.waveform.samples_per_chirp);
    for (std::size_t ti = t0; ti < t1; ++ti)
      trials[ti] = make_trial(st, ci, si, ti, cond.training_like, noise_power, win.win_r, win.win_d, win.r0, noise);
  });

  const int n_methods = static_cast<int>(summary.methods.size());
  SeparationScores scores(st, model, trials, gains, win, n_methods, model ? 4 : -1);
  // The coarse grid for every non-model method in one pass per separation, then each method's search
  // (which finds the grid in the cache).
  {
    std::vector<double> grid;
    for (int i = 0;; ++i) {
      const double s = o.min_separation_deg + i * o.coarse_step_deg;
      if (s > o.max_separation_deg - 1e-9) break;
      grid.push_back(s);
    }
    grid.push_back(o.max_separation_deg);
    for (double s : grid) scores.score(s, -1);
  }
  for (int m = 0; m < n_methods; ++m) {
    const auto [lo, hi] = search_threshold([&scores, m](double sep_deg) { return scores.rate(m, sep_deg); },
                                           o.min_separation_deg, o.max_separation_deg, o.coarse_step_deg,
                                           o.precision_deg, o.required_probability);
    summary.curves.push_back(resolution_curve(o, cond.name, summary.methods[m], o.snr_db[si], scores.counts(m), lo, hi));
  }
}

}  // namespace

ResolutionSummary measure_angular_resolution(const RadarConfig& radar, const ResolutionOptions& o,
                                             const ChannelCompleter& model, const std::string& model_name) {
  const auto t_start = std::chrono::steady_clock::now();
  radar.validate();
  Study st;
  st.radar = &radar;
  st.o = &o;
  st.ula = radar.azimuth_ula();
  st.n = static_cast<int>(st.ula.channels.size());
  check_resolution_options(radar, o, st.n);
  choose_input_channels(st);
  st.sub = input_subarray_radar(radar, st.ula, st.input);
  st.wavelength = radar.wavelength_m();
  st.d_over_lambda = st.ula.spacing_m / st.wavelength;
  set_up_geometry(st);

  ResolutionSummary summary = start_summary(st, model, model_name);
  st.music.sources = 2;
  st.music.subarray = std::min(st.k, std::max(3, st.k - 1));
  st.threads = o.threads <= 0 ? default_thread_count() : o.threads;

  const std::vector<ConditionSpec> conditions = study_conditions(radar, o);
  const std::vector<std::complex<double>> no_gains;
  const std::vector<std::complex<double>> dev_gains = device_gains(st, o.device);
  const ModelWindow win = model_window(st, model, conditions, dev_gains, summary);

  for (std::size_t ci = 0; ci < conditions.size(); ++ci) {
    const ConditionSpec& cond = conditions[ci];
    const std::vector<std::complex<double>>& gains = cond.training_like ? dev_gains : no_gains;
    for (std::size_t si = 0; si < o.snr_db.size(); ++si) measure_at_snr(st, model, ci, cond, si, gains, win, summary);
    ResolutionCondition rc;
    rc.name = cond.name;
    rc.description = cond.description;
    for (const auto& m : summary.methods) {
      const ResolutionCurve* c = summary.curve(cond.name, m, summary.reference_snr_db);
      rc.min_separation_deg.push_back(c ? c->min_separation_deg : -1);
    }
    summary.conditions.push_back(std::move(rc));
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return summary;
}

const ResolutionCurve* ResolutionSummary::curve(const std::string& condition, const std::string& method, double snr_db) const {
  for (const auto& c : curves)
    if (c.condition == condition && c.method == method && c.snr_db == snr_db) return &c;
  return nullptr;
}

std::string ResolutionSummary::to_json() const {
  using detail::json;
  auto opt = [](double v) { return v < 0 ? json(nullptr) : json(v); };
  json conds = json::object();
  for (const auto& cond : conditions) {
    json methods_json = json::object();
    for (std::size_t m = 0; m < methods.size(); ++m) {
      json per_snr = json::object(), curves_json = json::object();
      for (const auto& c : curves) {
        if (c.method != methods[m] || c.condition != cond.name) continue;
        char key[32];
        std::snprintf(key, sizeof key, "%g", c.snr_db);
        per_snr[key] = opt(c.min_separation_deg);
        json sep = json::array(), res = json::array(), prob = json::array(), ci = json::array();
        for (const auto& p : c.points) {
          sep.push_back(p.separation_deg);
          res.push_back(p.resolved);
          prob.push_back(p.probability);
          ci.push_back({p.ci95_low, p.ci95_high});
        }
        curves_json[key] = {{"trials", c.trials},
                            {"separation_deg", sep},
                            {"resolved", res},
                            {"resolved_probability", prob},
                            {"resolved_ci95", ci},
                            {"threshold_bracket_deg", {opt(c.bracket_low_deg), opt(c.min_separation_deg)}}};
      }
      methods_json[methods[m]] = {{"min_separation_deg", opt(cond.min_separation_deg[m])},
                                  {"per_snr_db", per_snr},
                                  {"curves", curves_json}};
    }
    json cj;
    cj["description"] = cond.description;
    cj["methods"] = methods_json;
    // improvement_factor = input_fft / model (the fifth method when a model ran).
    const auto& ms = cond.min_separation_deg;
    cj["improvement_factor"] = (methods.size() == 5 && ms[0] > 0 && ms[4] > 0) ? json(ms[0] / ms[4]) : json(nullptr);
    cj["full_array_factor"] = (ms[0] > 0 && ms[1] > 0) ? json(ms[0] / ms[1]) : json(nullptr);
    if (cond.name == "training_like") {
      cj["weaker_target_db"] = options.weaker_target_db;
      cj["velocity_fraction_of_vmax"] = options.velocity_fraction;
      cj["device_errors"] = {{"source", options.device.source},
                             {"channel_gains_db", options.device.channel_gains_db},
                             {"channel_phases_deg", options.device.channel_phases_deg}};
    }
    conds[cond.name] = cj;
  }
  json j;
  j["conditions"] = conds;
  j["methods"] = methods;
  j["reference_snr_db"] = reference_snr_db;
  j["snr_db"] = options.snr_db;
  j["input_channels"] = input_channels;
  j["trials"] = options.trials;
  j["required_probability"] = options.required_probability;
  j["dip_db"] = options.dip_db;
  j["seed"] = options.seed;
  j["search"] = {{"min_separation_deg", options.min_separation_deg},
                 {"max_separation_deg", options.max_separation_deg},
                 {"coarse_step_deg", options.coarse_step_deg},
                 {"precision_deg", options.precision_deg},
                 {"rule", "coarse grid, then bisection of [largest failing grid point, next grid point]; assumes one "
                          "crossing of the required probability inside that bracket"}};
  j["model_cube_bins"] = model_range_bins > 0 ? json({model_range_bins, model_doppler_bins}) : json(nullptr);
  j["model_window_deviation"] = model_range_bins > 0 && model_window_deviation >= 0 ? json(model_window_deviation) : json(nullptr);
  j["window_tolerance"] = options.window_tolerance;
  j["seconds"] = seconds;
  return j.dump(2) + "\n";
}

void write_resolution_outputs(const std::string& dir, const ResolutionSummary& s) {
  make_directories(dir);
  write_text_atomic(dir + "/resolution.json", s.to_json());
  for (const auto& cond : s.conditions)
    for (double snr : s.options.snr_db) {
      std::vector<LineSeries> series;
      std::vector<const ResolutionCurve*> shown;
      double x_lo = 1e300, x_hi = -1e300;
      for (const auto& m : s.methods) {
        const ResolutionCurve* c = s.curve(cond.name, m, snr);
        if (!c) continue;
        LineSeries ls;
        ls.name = m;
        for (const auto& p : c->points) {
          ls.x.push_back(p.separation_deg);
          ls.y.push_back(p.probability);
          x_lo = std::min(x_lo, p.separation_deg);
          x_hi = std::max(x_hi, p.separation_deg);
        }
        series.push_back(std::move(ls));
        shown.push_back(c);
      }
      if (series.empty()) continue;
      char req[48];
      std::snprintf(req, sizeof req, "required %g", s.options.required_probability);
      series.push_back({req, {x_lo, x_hi}, {s.options.required_probability, s.options.required_probability}});
      // Wilson bars are drawn over the plot in each method's colour, clipped to the data area.
      LinePlotOptions lo;
      char title[160], file[96];
      std::snprintf(title, sizeof title, "two-target resolution, %s, SNR %g dB (bars: Wilson 95%%)", cond.name.c_str(), snr);
      std::snprintf(file, sizeof file, "/resolution_%s_snr%gdB.png", cond.name.c_str(), snr);
      lo.title = title;
      lo.x_label = "separation (deg)";
      lo.y_label = "resolved probability";
      LinePlotSummary ps;
      RgbImage img = render_line_plot(series, lo, &ps);
      const PlotArea& a = ps.plot_area;
      auto px = [&](double x) { return a.left + static_cast<int>(std::lround((x - ps.x_min) / (ps.x_max - ps.x_min) * (a.width - 1))); };
      auto py = [&](double y) { return a.top + static_cast<int>(std::lround((ps.y_max - y) / (ps.y_max - ps.y_min) * (a.height - 1))); };
      for (std::size_t si = 0; si < shown.size(); ++si) {
        const Rgb col = series_color(static_cast<int>(si));
        const int offset = static_cast<int>(si) - static_cast<int>(shown.size()) / 2;  // keep bars of methods apart
        for (const auto& p : shown[si]->points) {
          const int x = px(p.separation_deg) + offset;
          const int y0 = std::max(a.top, py(p.ci95_high)), y1 = std::min(a.top + a.height - 1, py(p.ci95_low));
          if (x < a.left || x >= a.left + a.width) continue;
          for (int y = y0; y <= y1; ++y) img.set(x, y, col);
          for (int dx = -2; dx <= 2; ++dx)  // caps
            if (x + dx >= a.left && x + dx < a.left + a.width)
              for (int y : {y0, y1}) img.set(x + dx, y, col);
        }
      }
      write_png(dir + file, img);
    }
}

}  // namespace r2s2
