// Channel-reconstruction baselines (baselines.h): zero fill, linear and cubic interpolation, Burg
// extrapolation and the plane-wave fit, per range-Doppler cell of a ULA cube.
#include "r2s2/core/constants.h"
#include "r2s2/core/baselines.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>

#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

ReconstructionMethod parse_reconstruction(const std::string& name) {
  if (name == "zero_fill") return ReconstructionMethod::ZeroFill;
  if (name == "linear") return ReconstructionMethod::Linear;
  if (name == "cubic") return ReconstructionMethod::Cubic;
  if (name == "burg") return ReconstructionMethod::Burg;
  if (name == "plane_wave") return ReconstructionMethod::PlaneWave;
  throw Error("reconstruction method: unknown name '" + name +
              "' (expected zero_fill, linear, cubic, burg or plane_wave)");
}

std::string reconstruction_name(ReconstructionMethod method) {
  switch (method) {
    case ReconstructionMethod::ZeroFill: return "zero_fill";
    case ReconstructionMethod::Linear: return "linear";
    case ReconstructionMethod::Cubic: return "cubic";
    case ReconstructionMethod::Burg: return "burg";
    case ReconstructionMethod::PlaneWave: return "plane_wave";
  }
  throw Error("reconstruction method: invalid enum value");
}

const std::vector<std::string>& reconstruction_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (ReconstructionMethod m : {ReconstructionMethod::ZeroFill, ReconstructionMethod::Linear, ReconstructionMethod::Cubic,
                                   ReconstructionMethod::Burg, ReconstructionMethod::PlaneWave})
      out.push_back(reconstruction_name(m));
    return out;
  }();
  return names;
}

void set_tdm_slots(ReconstructionOptions& options, const RadarConfig& radar) {
  const UniformLine ula = radar.azimuth_ula();
  const std::vector<VirtualChannel> virtual_channels = radar.virtual_array();
  options.tdm_slot_of_channel.clear();
  for (int v : ula.channels)
    options.tdm_slot_of_channel.push_back(virtual_channels.at(static_cast<std::size_t>(v)).tdm_slot);
  options.tdm_slots = std::max(1, radar.num_tx_in_order());
}

namespace {
// ln Gamma(x) for x > 0. lgamma_r, not std::lgamma: glibc's lgamma writes the global signgam, a data race
// when called from parallel code (the race TSan found in cfar.cpp). Same value, bit for bit.
double log_gamma(double x) {
  int sign = 0;
  return ::lgamma_r(x, &sign);
}
}  // namespace

double noise_gate_threshold(int known_count, double false_alarm) {
  if (known_count < 1) throw Error("noise gate: known channel count must be >= 1, got " + std::to_string(known_count));
  if (!(false_alarm > 0.0 && false_alarm < 1.0))
    throw Error("noise gate: gate_false_alarm must be in (0, 1), got " + std::to_string(false_alarm));
  // ln Q(K, x) = -x + ln sum_{i<K} x^i / i!, summed in the log domain (terms reach 1e40 for large K and x).
  auto log_q = [known_count](double x) {
    if (x <= 0.0) return 0.0;
    double top = -std::numeric_limits<double>::infinity();
    for (int i = 0; i < known_count; ++i) top = std::max(top, i * std::log(x) - log_gamma(i + 1.0));
    double sum = 0.0;
    for (int i = 0; i < known_count; ++i) sum += std::exp(i * std::log(x) - log_gamma(i + 1.0) - top);
    return -x + top + std::log(sum);
  };
  const double target = std::log(false_alarm);
  double lo = 0.0, hi = known_count + 10.0;
  while (log_q(hi) > target) hi *= 2.0;  // Q decreases from 1 to 0
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (log_q(mid) > target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

bool reconstruction_extrapolates(ReconstructionMethod method, const std::vector<bool>& known) {
  if (method == ReconstructionMethod::ZeroFill) return false;
  const auto first = std::find(known.begin(), known.end(), true);
  if (first == known.end()) return false;
  const auto last = std::find(known.rbegin(), known.rend(), true);
  return first != known.begin() || last != known.rbegin();  // a missing channel before the first or after the last
}

bool is_interpolating_baseline(ReconstructionMethod method) {
  return method == ReconstructionMethod::Linear || method == ReconstructionMethod::Cubic;
}

namespace {

using Index = std::ptrdiff_t;
// Two-wave fit: the joint LS system [[K, g], [conj g, K]] is used only while det / K^2 = 1 - |g|^2 / K^2 is at
// least this. Below it the two waves are nearly the same vector on the known channels (under about a quarter
// of a main-lobe width apart), their amplitudes amplify noise by more than 1 / sqrt(0.05) ~ 4.5 and cancel,
// and the extrapolation is meaningless.
constexpr double kMinTwoWaveConditioning = 0.05;
// Two-wave fit: alternating rounds stop when a round lowers the residual energy by less than this fraction of
// it (the residual then lies within ~1e-6 of its limit: each round shrinks the excess by about the squared
// cross-leakage of the two waves) or after kMaxTwoWaveRounds (noise-free data converges to rounding level in
// about a dozen rounds for waves a lobe apart).
constexpr double kTwoWaveRelativeGain = 1e-6;
constexpr int kMaxTwoWaveRounds = 40;
// Grid search: a point replaces the best so far only when its power is higher by more than this relative
// margin, so rounding-level differences between equal peaks do not decide.
constexpr double kTieMargin = 1e-9;
// Spatial-frequency refinement stops when a Newton or bisection step is below this (rad per element): far
// below what float input data can resolve (~1e-7), so the refined maximum is the LS optimum of the data.
constexpr double kFrequencyTolerance = 1e-12;

// Piecewise-linear value at x through knots (t, y), extrapolated from the two outermost knots on each side.
double linear_value(const std::vector<double>& t, const std::vector<double>& y, double x) {
  const std::size_t k = t.size();
  if (k == 1) return y[0];
  std::size_t i = 0;  // interval [t[i], t[i+1]] used (end intervals extend beyond the knots)
  while (i + 2 < k && x > t[i + 1]) ++i;
  const double u = (x - t[i]) / (t[i + 1] - t[i]);
  return (1.0 - u) * y[i] + u * y[i + 1];
}

// Natural cubic spline through knots (t, y), continued linearly with the end slopes beyond the end knots.
double cubic_value(const std::vector<double>& t, const std::vector<double>& y, double x) {
  const std::size_t k = t.size();
  if (k <= 2) return linear_value(t, y, x);
  // Second derivatives m at the knots: m[0] = m[k-1] = 0, tridiagonal system for the rest (Thomas algorithm;
  // diagonally dominant, no pivoting needed).
  std::vector<double> m(k, 0.0), diag(k, 0.0), rhs(k, 0.0);
  for (std::size_t i = 1; i + 1 < k; ++i) {
    const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
    diag[i] = 2.0 * (h0 + h1);
    rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
  }
  for (std::size_t i = 2; i + 1 < k; ++i) {  // forward elimination; sub-diagonal of row i is h_{i-1}
    const double w = (t[i] - t[i - 1]) / diag[i - 1];
    diag[i] -= w * (t[i] - t[i - 1]);
    rhs[i] -= w * rhs[i - 1];
  }
  for (std::size_t i = k - 2; i >= 1; --i) {
    m[i] = (rhs[i] - (t[i + 1] - t[i]) * m[i + 1]) / diag[i];
    if (i == 1) break;
  }
  if (x < t[0]) {
    const double h = t[1] - t[0];
    const double slope = (y[1] - y[0]) / h - h * (2.0 * m[0] + m[1]) / 6.0;
    return y[0] + slope * (x - t[0]);
  }
  if (x > t[k - 1]) {
    const double h = t[k - 1] - t[k - 2];
    const double slope = (y[k - 1] - y[k - 2]) / h + h * (m[k - 2] + 2.0 * m[k - 1]) / 6.0;
    return y[k - 1] + slope * (x - t[k - 1]);
  }
  std::size_t i = 0;
  while (i + 2 < k && x > t[i + 1]) ++i;
  const double h = t[i + 1] - t[i], a = t[i + 1] - x, b = x - t[i];
  return (a * y[i] + b * y[i + 1]) / h + ((a * a * a - h * h * a) * m[i] + (b * b * b - h * h * b) * m[i + 1]) / (6.0 * h);
}

// Per-thread scratch, sized once per chunk so the per-cell loop never allocates. Channel-indexed (n): x (known
// data, de-rotated when a TDM hypothesis applies), out (fill values), Burg lattice and predictions.
// Known-indexed (k): y (known data as read), yh, r, e1, e2 (plane-wave fits).
struct Workspace {
  Workspace(std::size_t n, std::size_t k)
      : x(n), out(n), f(n), b(n), fwd(n), bwd(n), a(n + 1), a_prev(n + 1), a_best(n + 1), fwd_ok(n), bwd_ok(n),
        y(k), yh(k), r(k), e1(k), e2(k) {}
  std::vector<cdouble> x, out, f, b, fwd, bwd, a, a_prev, a_best;
  std::vector<char> fwd_ok, bwd_ok;
  std::vector<cdouble> y, yh, r, e1, e2;
};

struct Run {
  Index start = 0, length = 0;
};

struct OneWave {
  double w = 0.0;   // spatial frequency, rad per element
  cdouble s;        // sum_k v_k exp(-j w u_k); LS amplitude (at the centre of the known channels) = s / K
  double power = -1.0;  // |s|^2
};

struct WaveModel {
  int hypothesis = 0;  // index into the filler's hypothesis list
  int waves = 0;       // 0 = gated
  double w[2] = {0.0, 0.0};
  cdouble a[2];        // amplitudes referred to the centre of the known channels
  double residual = 0.0;
};

// Everything that depends only on the known pattern, computed once; fill() is then the per-cell kernel.
class ChannelFiller {
 public:
  // noise_power: sigma^2 for the gate of Burg and PlaneWave; negative = no gate.
  ChannelFiller(const std::vector<bool>& known, ReconstructionMethod method, const ReconstructionOptions& options,
                double noise_power)
      : method_(method), n_(known.size()), options_(options) {
    validate(options);
    for (std::size_t c = 0; c < n_; ++c) (known[c] ? known_ : missing_).push_back(c);
    if (known_.empty() && method != ReconstructionMethod::ZeroFill)
      throw Error("reconstruct: no channel is known; " + reconstruction_name(method) +
                  " needs at least one (only zero_fill works without)");
    Index longest = 0, in_runs = 0;
    for (std::size_t c = 0; c < n_;) {
      if (!known[c]) {
        ++c;
        continue;
      }
      std::size_t e = c;
      while (e < n_ && known[e]) ++e;
      runs_.push_back({static_cast<Index>(c), static_cast<Index>(e - c)});
      longest = std::max(longest, static_cast<Index>(e - c));
      if (e - c >= 2) in_runs += static_cast<Index>(e - c);
      c = e;
    }
    criterion_samples_ = in_runs;
    if (method == ReconstructionMethod::Linear) make_weights(false);
    if (method == ReconstructionMethod::Cubic || method == ReconstructionMethod::Burg) make_weights(true);
    if (method == ReconstructionMethod::Burg) {
      Index order = 0;
      if (options.burg_order > 0) {
        order = options.burg_order;
        fixed_order_ = true;
      } else {
        order = std::min<Index>({options.burg_max_order, longest - 1, in_runs - 2});
      }
      order_ = (order >= 1 && order + 1 <= longest) ? order : 0;  // 0: no run long enough, cubic fallback
      prev_known_.assign(n_, -1);
      next_known_.assign(n_, -1);
      Index last = -1;
      for (std::size_t c = 0; c < n_; ++c) {
        if (known[c]) last = static_cast<Index>(c);
        prev_known_[c] = last;
      }
      last = -1;
      for (std::size_t c = n_; c-- > 0;) {
        if (known[c]) last = static_cast<Index>(c);
        next_known_[c] = last;
      }
    }
    const bool gated_method = method == ReconstructionMethod::Burg || method == ReconstructionMethod::PlaneWave;
    if (gated_method && options.noise_gate && noise_power >= 0.0)
      gate_level_ = noise_power * noise_gate_threshold(static_cast<int>(known_.size()), options.gate_false_alarm);
    if (method == ReconstructionMethod::PlaneWave && options.plane_wave_max_waves == 2 && noise_power >= 0.0) {
      const double aperture = static_cast<double>(known_.back() - known_.front() + 1);
      second_wave_level_ = noise_power * std::log(aperture / options.plane_wave_second_false_alarm);
    }
    const bool burg_search =
        method == ReconstructionMethod::Burg && options.burg_tdm && !options.tdm_slot_of_channel.empty();
    const bool wave_search = method == ReconstructionMethod::PlaneWave || burg_search;
    if (wave_search) {
      make_hypotheses(options);
      make_grid();
    }
    burg_tdm_ = method == ReconstructionMethod::Burg && hypotheses_.size() > 1;
  }

  std::size_t size() const { return n_; }
  std::size_t known_count() const { return known_.size(); }
  Index burg_order() const { return order_; }
  const std::vector<std::size_t>& known() const { return known_; }

  // x[c * stride] for c in [0, n): reads known channels, writes missing ones.
  void fill(cfloat* x, std::size_t stride, Workspace& ws) const {
    if (method_ == ReconstructionMethod::ZeroFill) {
      write_zeros(x, stride);
      return;
    }
    if (gather(x, stride, ws)) {
      write_zeros(x, stride);
      return;
    }
    int hypothesis = 0;
    switch (method_) {
      case ReconstructionMethod::ZeroFill: break;
      case ReconstructionMethod::Linear:
      case ReconstructionMethod::Cubic: apply_weights(ws); break;
      case ReconstructionMethod::Burg:
        hypothesis = burg_fill(ws);
        break;
      case ReconstructionMethod::PlaneWave: {
        const WaveModel model = fit_waves(ws);
        hypothesis = model.hypothesis;
        for (std::size_t c : missing_) {
          const double u = static_cast<double>(c) - centre_;
          cdouble v(0.0, 0.0);
          for (int m = 0; m < model.waves; ++m) v += model.a[m] * std::polar(1.0, model.w[m] * u);
          ws.out[c] = v;
        }
        break;
      }
    }
    for (std::size_t c : missing_) {
      cdouble v = ws.out[c];
      if (!hypotheses_.empty()) v *= rerotate_[static_cast<std::size_t>(hypothesis) * n_ + c];
      x[c * stride] = cfloat(static_cast<float>(v.real()), static_cast<float>(v.imag()));
    }
  }

  // Order used on this vector: 0 = gated or cubic fallback.
  int selected_burg_order(const cfloat* x, Workspace& ws) const {
    if (gather(x, 1, ws)) return 0;
    return static_cast<int>(burg_with_hypothesis(ws).second);
  }

  PlaneWaveFit plane_wave(const cfloat* x, Workspace& ws) const {
    PlaneWaveFit fit;
    if (gather(x, 1, ws)) {
      fit.gated = true;
      return fit;
    }
    const WaveModel model = fit_waves(ws);
    fit.tdm_hypothesis = hypotheses_[static_cast<std::size_t>(model.hypothesis)];
    for (int m = 0; m < model.waves; ++m) {
      fit.frequency_rad.push_back(wrap(model.w[m]));
      fit.amplitude.push_back(model.a[m] * std::polar(1.0, -model.w[m] * centre_));
    }
    fit.residual_energy = model.residual;
    return fit;
  }

 private:
  void validate(const ReconstructionOptions& o) const {
    if (n_ == 0) throw Error("reconstruct: the channel vector is empty");
    if (o.burg_order < 0)
      throw Error("reconstruct: burg_order must be >= 0 (0 = automatic), got " + std::to_string(o.burg_order));
    if (o.burg_max_order < 1)
      throw Error("reconstruct: burg_max_order must be >= 1, got " + std::to_string(o.burg_max_order));
    if (!(o.burg_min_error_ratio >= 0.0 && o.burg_min_error_ratio < 1.0))
      throw Error("reconstruct: burg_min_error_ratio must be in [0, 1), got " + std::to_string(o.burg_min_error_ratio));
    if (!std::isfinite(o.noise_power))
      throw Error("reconstruct: noise_power must be finite (negative = estimate), got " +
                  std::to_string(o.noise_power));
    if (!(o.gate_false_alarm > 0.0 && o.gate_false_alarm < 1.0))
      throw Error("reconstruct: gate_false_alarm must be in (0, 1), got " + std::to_string(o.gate_false_alarm));
    if (o.plane_wave_max_waves < 1 || o.plane_wave_max_waves > 2)
      throw Error("reconstruct: plane_wave_max_waves must be 1 or 2, got " + std::to_string(o.plane_wave_max_waves));
    if (!(o.plane_wave_second_false_alarm > 0.0 && o.plane_wave_second_false_alarm < 1.0))
      throw Error("reconstruct: plane_wave_second_false_alarm must be in (0, 1), got " +
                  std::to_string(o.plane_wave_second_false_alarm));
    if (!(o.plane_wave_min_error_ratio >= 0.0 && o.plane_wave_min_error_ratio < 1.0))
      throw Error("reconstruct: plane_wave_min_error_ratio must be in [0, 1), got " +
                  std::to_string(o.plane_wave_min_error_ratio));
    if (o.tdm_slots < 1) throw Error("reconstruct: tdm_slots must be >= 1, got " + std::to_string(o.tdm_slots));
    if (o.tdm_slot_of_channel.empty()) {
      if (o.tdm_slots > 1)
        throw Error("reconstruct: tdm_slots is " + std::to_string(o.tdm_slots) +
                    " but tdm_slot_of_channel is empty (give the slot of every channel)");
      return;
    }
    if (o.tdm_slot_of_channel.size() != n_)
      throw Error("reconstruct: tdm_slot_of_channel has " + std::to_string(o.tdm_slot_of_channel.size()) +
                  " entries but the data has " + std::to_string(n_) + " channels");
    for (std::size_t c = 0; c < n_; ++c)
      if (o.tdm_slot_of_channel[c] < 0 || o.tdm_slot_of_channel[c] >= o.tdm_slots)
        throw Error("reconstruct: tdm_slot_of_channel[" + std::to_string(c) + "] = " +
                    std::to_string(o.tdm_slot_of_channel[c]) + " is outside 0.." + std::to_string(o.tdm_slots - 1));
  }

  static double wrap(double w) {
    const double v = std::remainder(w, 2.0 * kPi);  // [-pi, pi]
    return v >= kPi ? v - 2.0 * kPi : v;
  }

  void write_zeros(cfloat* x, std::size_t stride) const {
    for (std::size_t c : missing_) x[c * stride] = cfloat(0.0f, 0.0f);
  }

  // Reads the known channels into ws.x (by channel) and ws.y (by known index). Returns true when the gate
  // zeroes the cell.
  bool gather(const cfloat* x, std::size_t stride, Workspace& ws) const {
    double energy = 0.0;
    for (std::size_t j = 0; j < known_.size(); ++j) {
      const cfloat v = x[known_[j] * stride];
      const cdouble d(v.real(), v.imag());
      ws.x[known_[j]] = d;
      ws.y[j] = d;
      energy += std::norm(d);
    }
    return energy <= gate_level_;
  }

  // TDM hypotheses h that the known channels can tell apart: h1 and h2 give the same fit when
  // (h1 - h2)(s_k - s_0) = 0 mod N_tx for every known k; only the smallest of each such class is tried.
  void make_hypotheses(const ReconstructionOptions& o) {
    const std::vector<int>& slot = o.tdm_slot_of_channel;
    const int n_tx = slot.empty() ? 1 : o.tdm_slots;
    for (int h = 0; h < n_tx; ++h) {
      bool distinct = true;
      for (int g : hypotheses_) {
        bool same = true;
        for (std::size_t c : known_)
          if (((h - g) * (slot[c] - slot[known_[0]])) % n_tx != 0) same = false;
        if (same) distinct = false;
      }
      if (distinct) hypotheses_.push_back(h);
    }
    const std::size_t k = known_.size();
    derotate_.resize(hypotheses_.size() * k);
    rerotate_.resize(hypotheses_.size() * n_);
    for (std::size_t i = 0; i < hypotheses_.size(); ++i) {
      auto phase = [&](std::size_t c) {
        return slot.empty() ? 0.0 : 2.0 * kPi * ((hypotheses_[i] * slot[c]) % n_tx) / n_tx;
      };
      for (std::size_t j = 0; j < k; ++j) derotate_[i * k + j] = std::polar(1.0, -phase(known_[j]));
      for (std::size_t c = 0; c < n_; ++c) rerotate_[i * n_ + c] = std::polar(1.0, phase(c));
    }
  }

  // Coarse search grid: L >= 4 points per main-lobe width 2 pi / D of the known aperture D, so the refinement
  // starts within a quarter lobe of the maximum and the bracket +-2 pi / L holds it.
  void make_grid() {
    const std::size_t k = known_.size();
    double sum = 0.0;
    for (std::size_t c : known_) sum += static_cast<double>(c);
    centre_ = sum / static_cast<double>(k);
    for (std::size_t c : known_) u_.push_back(static_cast<double>(c) - centre_);
    const std::size_t aperture = known_.back() - known_.front() + 1;
    grid_size_ = 16;
    while (grid_size_ < 4 * aperture) grid_size_ *= 2;
    grid_.resize(grid_size_ * k);
    for (std::size_t g = 0; g < grid_size_; ++g) {
      const double w = -kPi + 2.0 * kPi * static_cast<double>(g) / static_cast<double>(grid_size_);
      for (std::size_t j = 0; j < k; ++j) grid_[g * k + j] = std::polar(1.0, -w * u_[j]);
    }
  }

  // S(w) = sum_k v_k exp(-j w u_k) and its first two derivatives in w.
  void spectrum(const cdouble* v, double w, cdouble& s, cdouble& s1, cdouble& s2) const {
    s = s1 = s2 = cdouble(0.0, 0.0);
    // exp(-j w u_k) by recurrence over the integer positions from the first known one.
    const cdouble step = std::polar(1.0, -w);
    cdouble e = std::polar(1.0, -w * u_[0]);
    std::size_t at = known_[0];
    for (std::size_t j = 0; j < known_.size(); ++j) {
      for (; at < known_[j]; ++at) e *= step;
      const cdouble t = v[j] * e;
      s += t;
      s1 += cdouble(0.0, -u_[j]) * t;
      s2 -= u_[j] * u_[j] * t;
    }
  }

  // LS single plane wave: the w maximising P(w) = |S(w)|^2, grid then Newton on P'(w) = 0 inside the bracket
  // around the grid maximum (bisection when a Newton step would leave it or P'' >= 0).
  OneWave one_wave(const cdouble* v) const {
    const std::size_t k = known_.size();
    std::size_t best = 0;
    double best_power = -1.0;
    // Grid points in order of increasing |w| (0, +1, -1, +2, ...), kept only when clearly higher: ties (one
    // known channel, grating lobes of a sparse pattern) go to the smallest |w|.
    const std::size_t zero = grid_size_ / 2;
    for (std::size_t i = 0; i <= grid_size_; ++i) {  // i = grid_size_ is g = 0 (w = -pi)
      const std::size_t g = (i % 2 == 1) ? zero + (i + 1) / 2 : zero - i / 2;
      if (g >= grid_size_) continue;
      const cdouble* e = &grid_[g * k];
      cdouble s(0.0, 0.0);
      for (std::size_t j = 0; j < k; ++j) s += v[j] * e[j];
      const double p = std::norm(s);
      if (p > best_power * (1.0 + kTieMargin)) {
        best_power = p;
        best = g;
      }
    }
    const double spacing = 2.0 * kPi / static_cast<double>(grid_size_);
    return refine(v, -kPi + spacing * static_cast<double>(best), best_power);
  }

  // Local maximum of P(w) within one grid spacing of w0 (floor_power: P at w0 if known, else negative).
  OneWave refine(const cdouble* v, double w0, double floor_power) const {
    const double spacing = 2.0 * kPi / static_cast<double>(grid_size_);
    double lo = w0 - spacing, hi = w0 + spacing, w = w0;
    cdouble s, s1, s2;
    for (int it = 0; it < 60; ++it) {
      spectrum(v, w, s, s1, s2);
      const double d1 = 2.0 * (std::conj(s) * s1).real();
      const double d2 = 2.0 * (std::norm(s1) + (std::conj(s) * s2).real());
      if (d1 == 0.0) break;
      (d1 > 0.0 ? lo : hi) = w;
      double next = d2 < 0.0 ? w - d1 / d2 : lo - 1.0;
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      const bool done = std::abs(next - w) < kFrequencyTolerance;
      w = next;
      if (done) break;
    }
    OneWave out;
    spectrum(v, w, s, s1, s2);
    out.w = w;
    out.s = s;
    out.power = std::norm(s);
    if (out.power < floor_power) {  // cannot happen for a smooth peak; keep the start point if it does
      spectrum(v, w0, s, s1, s2);
      out.w = w0;
      out.s = s;
      out.power = std::norm(s);
    }
    return out;
  }

  // Best TDM hypothesis by the one-wave LS fit: |rotation| = 1 keeps sum |y|^2 fixed, so the largest |S|^2 is
  // the smallest residual. Leaves the de-rotated data in ws.yh.
  std::pair<int, OneWave> best_hypothesis(Workspace& ws) const {
    const std::size_t k = known_.size();
    int best = 0;
    OneWave best_fit;
    for (std::size_t i = 0; i < hypotheses_.size(); ++i) {
      for (std::size_t j = 0; j < k; ++j) ws.r[j] = ws.y[j] * derotate_[i * k + j];
      const OneWave fit = one_wave(ws.r.data());
      if (fit.power > best_fit.power) {
        best_fit = fit;
        best = static_cast<int>(i);
      }
    }
    for (std::size_t j = 0; j < k; ++j) ws.yh[j] = ws.y[j] * derotate_[static_cast<std::size_t>(best) * k + j];
    return {best, best_fit};
  }

  void basis(double w, std::vector<cdouble>& e) const {
    for (std::size_t j = 0; j < known_.size(); ++j) e[j] = std::polar(1.0, w * u_[j]);
  }

  // Joint LS amplitudes of exp(j w1 u) and exp(j w2 u) (bases in ws.e1, ws.e2) on ws.yh. False if ill-posed.
  bool joint_amplitudes(Workspace& ws, cdouble& a1, cdouble& a2) const {
    const double k = static_cast<double>(known_.size());
    cdouble g(0.0, 0.0), b1(0.0, 0.0), b2(0.0, 0.0);
    for (std::size_t j = 0; j < known_.size(); ++j) {
      g += std::conj(ws.e1[j]) * ws.e2[j];
      b1 += std::conj(ws.e1[j]) * ws.yh[j];
      b2 += std::conj(ws.e2[j]) * ws.yh[j];
    }
    const double det = k * k - std::norm(g);
    if (!(det >= kMinTwoWaveConditioning * k * k)) return false;
    a1 = (k * b1 - g * b2) / det;
    a2 = (k * b2 - std::conj(g) * b1) / det;
    return true;
  }

  double two_wave_residual(Workspace& ws, cdouble a1, cdouble a2) const {
    double e = 0.0;
    for (std::size_t j = 0; j < known_.size(); ++j) e += std::norm(ws.yh[j] - a1 * ws.e1[j] - a2 * ws.e2[j]);
    return e;
  }

  WaveModel fit_waves(Workspace& ws) const {
    const std::size_t k = known_.size();
    const auto [hypothesis, first] = best_hypothesis(ws);
    WaveModel model;
    model.hypothesis = hypothesis;
    model.waves = 1;
    model.w[0] = first.w;
    model.a[0] = first.s / static_cast<double>(k);
    double energy = 0.0;
    for (std::size_t j = 0; j < k; ++j) energy += std::norm(ws.yh[j]);
    model.residual = std::max(0.0, energy - first.power / static_cast<double>(k));
    if (second_wave_level_ < 0.0 || k < 6 || model.residual <= options_.plane_wave_min_error_ratio * energy)
      return model;
    // Alternating (RELAX-style) fit: each wave is refitted to the data minus the other, amplitudes jointly. The
    // first round searches the whole grid for both waves, later rounds refine each frequency locally (the
    // other wave's estimate moves little per round). Each step is LS-optimal in its variable, so the residual
    // never grows; the rounds stop when it falls by less than kTwoWaveRelativeGain of itself.
    double w1 = first.w, w2 = 0.0;
    cdouble a1 = model.a[0], a2(0.0, 0.0);
    basis(w1, ws.e1);
    for (std::size_t j = 0; j < k; ++j) ws.r[j] = ws.yh[j] - a1 * ws.e1[j];
    w2 = one_wave(ws.r.data()).w;
    basis(w2, ws.e2);
    if (!joint_amplitudes(ws, a1, a2)) return model;
    double residual = two_wave_residual(ws, a1, a2);
    for (int round = 0; round < kMaxTwoWaveRounds; ++round) {
      const double w1_old = w1, w2_old = w2, residual_old = residual;
      const cdouble a1_old = a1, a2_old = a2;
      for (std::size_t j = 0; j < k; ++j) ws.r[j] = ws.yh[j] - a2 * ws.e2[j];
      w1 = round == 0 ? one_wave(ws.r.data()).w : refine(ws.r.data(), w1, -1.0).w;
      basis(w1, ws.e1);
      bool ok = joint_amplitudes(ws, a1, a2);
      if (ok) {
        for (std::size_t j = 0; j < k; ++j) ws.r[j] = ws.yh[j] - a1 * ws.e1[j];
        w2 = round == 0 ? one_wave(ws.r.data()).w : refine(ws.r.data(), w2, -1.0).w;
        basis(w2, ws.e2);
        ok = joint_amplitudes(ws, a1, a2);
      }
      if (ok) residual = two_wave_residual(ws, a1, a2);
      if (!ok || residual > residual_old) {  // keep the last good pair
        w1 = w1_old;
        w2 = w2_old;
        a1 = a1_old;
        a2 = a2_old;
        residual = residual_old;
        break;
      }
      if (residual_old - residual <= kTwoWaveRelativeGain * residual_old) break;
    }
    if (model.residual - residual > second_wave_level_) {
      model.waves = 2;
      model.w[0] = w1;
      model.w[1] = w2;
      model.a[0] = a1;
      model.a[1] = a2;
      model.residual = residual;
    }
    return model;
  }

  // Linear and cubic interpolation are linear in the data: missing = W * known, W built from unit vectors.
  void make_weights(bool cubic) {
    const std::size_t k = known_.size();
    std::vector<double> t(k), y(k, 0.0);
    for (std::size_t j = 0; j < k; ++j) t[j] = static_cast<double>(known_[j]);
    weights_.assign(missing_.size() * k, 0.0);
    for (std::size_t j = 0; j < k; ++j) {
      y[j] = 1.0;
      for (std::size_t i = 0; i < missing_.size(); ++i) {
        const double x = static_cast<double>(missing_[i]);
        weights_[i * k + j] = cubic ? cubic_value(t, y, x) : linear_value(t, y, x);
      }
      y[j] = 0.0;
    }
  }

  // Reads ws.x at the known channels (gathered once: the channels of one cell lie a plane apart, often a
  // multiple of 4 KiB, so they share a cache set and repeated strided reads would thrash it).
  void apply_weights(Workspace& ws) const {
    const std::size_t k = known_.size();
    for (std::size_t i = 0; i < missing_.size(); ++i) {
      const double* w = &weights_[i * k];
      double re = 0.0, im = 0.0;
      for (std::size_t j = 0; j < k; ++j) {
        re += w[j] * ws.x[known_[j]].real();
        im += w[j] * ws.x[known_[j]].imag();
      }
      ws.out[missing_[i]] = cdouble(re, im);
    }
  }

  // De-rotates ws.x by the best TDM hypothesis when Burg knows the slots, then runs Burg (or the cubic
  // fallback) into ws.out. Returns (hypothesis index, AR order used; 0 = cubic fallback).
  std::pair<int, Index> burg_with_hypothesis(Workspace& ws) const {
    int hypothesis = 0;
    if (burg_tdm_) {
      hypothesis = best_hypothesis(ws).first;
      for (std::size_t j = 0; j < known_.size(); ++j) ws.x[known_[j]] = ws.yh[j];
    }
    const Index p = order_ == 0 ? 0 : burg(ws);
    return {hypothesis, p};
  }

  int burg_fill(Workspace& ws) const {
    const auto [hypothesis, p] = burg_with_hypothesis(ws);
    if (p == 0) apply_weights(ws);
    return hypothesis;
  }

  // Burg fit and prediction into ws.out. Returns the order used, 0 (caller falls back to cubic) when the known
  // runs carry no energy. Automatic order: the criterion's minimum over the stages computed.
  Index burg(Workspace& ws) const {
    for (std::size_t c : known_) ws.f[c] = ws.b[c] = ws.x[c];
    std::fill(ws.a.begin(), ws.a.end(), cdouble(0.0, 0.0));
    ws.a[0] = 1.0;
    double first_energy = 0.0, best_score = std::numeric_limits<double>::infinity();
    const double samples = static_cast<double>(criterion_samples_);
    Index p = 0;  // order used
    for (Index m = 1; m <= order_; ++m) {
      // Stage m: f_{m-1}[n] and b_{m-1}[n-1] for n in [start + m, start + length) of every run.
      cdouble num(0.0, 0.0);
      double den = 0.0;
      Index terms = 0;
      for (const Run& r : runs_)
        for (Index n = r.start + m; n < r.start + r.length; ++n) {
          num += ws.f[static_cast<std::size_t>(n)] * std::conj(ws.b[static_cast<std::size_t>(n - 1)]);
          den += std::norm(ws.f[static_cast<std::size_t>(n)]) + std::norm(ws.b[static_cast<std::size_t>(n - 1)]);
          ++terms;
        }
      if (m == 1) {
        if (den == 0.0) return 0;
        first_energy = den;
      } else if (den <= options_.burg_min_error_ratio * first_energy) {
        break;  // the order-(m-1) model already predicts the data to rounding precision
      }
      const cdouble k = -2.0 * num / den;  // |k| <= 1 by Cauchy-Schwarz
      // Levinson update of the prediction polynomial a (a[0] = 1).
      std::copy(ws.a.begin(), ws.a.begin() + m + 1, ws.a_prev.begin());
      for (Index i = 1; i < m; ++i)
        ws.a[static_cast<std::size_t>(i)] = ws.a_prev[static_cast<std::size_t>(i)] + k * std::conj(ws.a_prev[static_cast<std::size_t>(m - i)]);
      ws.a[static_cast<std::size_t>(m)] = k;
      // Lattice update, descending n so b[n-1] is still the order-(m-1) value when read.
      for (const Run& r : runs_)
        for (Index n = r.start + r.length - 1; n >= r.start + m; --n) {
          const std::size_t u = static_cast<std::size_t>(n);
          const cdouble fo = ws.f[u], bo = ws.b[u - 1];
          ws.f[u] = fo + k * bo;
          ws.b[u] = bo + std::conj(k) * fo;
        }
      if (fixed_order_) {
        p = m;
        continue;
      }
      // Order-m error energy over the stage-m terms is den (1 - |k|^2) (Burg's k minimises it); rho_m is its
      // mean over the 2 * terms forward and backward errors.
      const double rho = den * std::max(0.0, 1.0 - std::norm(k)) / (2.0 * static_cast<double>(terms));
      const double order = static_cast<double>(m);
      double score = 0.0;
      switch (options_.burg_order_criterion) {
        case ArOrderCriterion::Fpe: score = rho * (samples + order + 1.0) / (samples - order - 1.0); break;
        case ArOrderCriterion::Mdl: score = samples * std::log(rho) + order * std::log(samples); break;
        case ArOrderCriterion::Aicc:
          score = samples * std::log(rho) + 2.0 * order + 2.0 * order * (order + 1.0) / (samples - order - 1.0);
          break;
      }
      if (score < best_score) {
        best_score = score;
        p = m;
        std::copy(ws.a.begin(), ws.a.begin() + m + 1, ws.a_best.begin());
      }
    }
    predict(ws, fixed_order_ ? ws.a.data() : ws.a_best.data(), p);
    return p;
  }

  // Forward recursion left to right and backward recursion right to left, each through known values where they
  // exist; a prediction exists where its p predecessors (successors) are known or predicted.
  void predict(Workspace& ws, const cdouble* a, Index p) const {
    const Index n = static_cast<Index>(n_);
    for (std::size_t c = 0; c < n_; ++c) ws.fwd_ok[c] = ws.bwd_ok[c] = 0;
    for (std::size_t c : known_) {
      ws.fwd[c] = ws.bwd[c] = ws.x[c];
      ws.fwd_ok[c] = ws.bwd_ok[c] = 1;
    }
    for (std::size_t c : missing_) {  // ascending
      const Index i = static_cast<Index>(c);
      if (i < p) continue;
      cdouble s(0.0, 0.0);
      bool ok = true;
      for (Index q = 1; q <= p; ++q) {
        const std::size_t j = static_cast<std::size_t>(i - q);
        if (!ws.fwd_ok[j]) {
          ok = false;
          break;
        }
        s -= a[q] * ws.fwd[j];
      }
      if (!ok) continue;
      ws.fwd[c] = s;
      ws.fwd_ok[c] = 1;
    }
    for (std::size_t idx = missing_.size(); idx-- > 0;) {  // descending
      const std::size_t c = missing_[idx];
      const Index i = static_cast<Index>(c);
      if (i + p > n - 1) continue;
      cdouble s(0.0, 0.0);
      bool ok = true;
      for (Index q = 1; q <= p; ++q) {
        const std::size_t j = static_cast<std::size_t>(i + q);
        if (!ws.bwd_ok[j]) {
          ok = false;
          break;
        }
        s -= std::conj(a[q]) * ws.bwd[j];
      }
      if (!ok) continue;
      ws.bwd[c] = s;
      ws.bwd_ok[c] = 1;
    }
    for (std::size_t c : missing_) {
      if (ws.fwd_ok[c] && ws.bwd_ok[c]) {
        // Both exist only between known channels: trust each side in proportion to its closeness.
        const double df = static_cast<double>(static_cast<Index>(c) - prev_known_[c]);
        const double db = static_cast<double>(next_known_[c] - static_cast<Index>(c));
        ws.out[c] = (db * ws.fwd[c] + df * ws.bwd[c]) / (df + db);
      } else if (ws.fwd_ok[c]) {
        ws.out[c] = ws.fwd[c];
      } else {
        ws.out[c] = ws.bwd[c];  // always exists here: the longest run (>= p + 1 channels) seeds both recursions
      }
    }
  }

  ReconstructionMethod method_;
  std::size_t n_;
  ReconstructionOptions options_;
  std::vector<std::size_t> known_, missing_;
  std::vector<Run> runs_;
  std::vector<double> weights_;  // (missing, known) row-major
  Index order_ = 0;
  bool fixed_order_ = false;
  Index criterion_samples_ = 0;  // N of the order criterion: known channels in runs of >= 2
  std::vector<Index> prev_known_, next_known_;  // nearest known channel at or before / at or after, -1 if none
  double gate_level_ = -1.0;  // known-channel energy at or below which the cell is zeroed; < 0: no gate
  double second_wave_level_ = -1.0;  // energy a second plane wave must explain to be kept; < 0: one wave only
  // TDM hypotheses tried (h values) and their phases: derotate_ (hypothesis, known index) = exp(-j 2 pi h s / N),
  // rerotate_ (hypothesis, channel) = exp(+j 2 pi h s / N). Empty for methods without a wave search.
  std::vector<int> hypotheses_;
  std::vector<cdouble> derotate_, rerotate_;
  bool burg_tdm_ = false;
  double centre_ = 0.0;             // mean known position; plane waves are referred to it (conditioning)
  std::vector<double> u_;           // known positions minus centre_
  std::size_t grid_size_ = 0;       // L
  std::vector<cdouble> grid_;       // (grid point, known index): exp(-j w_g u_k), w_g = -pi + 2 pi g / L
};

// Checked before anything is written, so a bad input leaves the data unchanged. dopplers = 0 for a vector.
void check_known_finite(const cfloat* x, std::size_t stride, std::size_t cells, std::size_t dopplers,
                        const ChannelFiller& filler) {
  for (std::size_t c : filler.known()) {
    const cfloat* p = x + c * stride;
    for (std::size_t i = 0; i < cells; ++i)
      if (!std::isfinite(p[i].real()) || !std::isfinite(p[i].imag()))
        throw Error("reconstruct: known channel " + std::to_string(c) + " holds NaN/Inf" +
                    (dopplers ? " at (range " + std::to_string(i / dopplers) + ", Doppler " +
                                    std::to_string(i % dopplers) + ")"
                              : std::string()));
  }
}

void check_known_size(const std::vector<bool>& known, std::size_t channels) {
  if (known.size() != channels)
    throw Error("reconstruct: known has " + std::to_string(known.size()) + " entries but the data has " +
                std::to_string(channels) + " channels");
}

// Whether reconstruct_channels needs sigma^2: for the gate, and for the second-wave test of PlaneWave.
bool needs_noise(ReconstructionMethod method, const ReconstructionOptions& options) {
  if (method == ReconstructionMethod::PlaneWave) return options.noise_gate || options.plane_wave_max_waves == 2;
  return method == ReconstructionMethod::Burg && options.noise_gate;
}

}  // namespace

double estimate_noise_power(const Array3<cfloat>& cube, const std::vector<bool>& known) {
  check_known_size(known, cube.dim(0));
  const std::size_t cells = cube.dim(1) * cube.dim(2);
  std::vector<float> power;
  power.reserve(cells * static_cast<std::size_t>(std::count(known.begin(), known.end(), true)));
  for (std::size_t c = 0; c < known.size(); ++c)
    if (known[c])
      for (std::size_t i = 0; i < cells; ++i) power.push_back(std::norm(cube.plane(c)[i]));
  if (power.empty()) throw Error("noise estimate: no known channel (or no cells) to estimate sigma^2 from");
  const auto mid = power.begin() + static_cast<std::ptrdiff_t>(power.size() / 2);
  std::nth_element(power.begin(), mid, power.end());
  return static_cast<double>(*mid) / std::log(2.0);
}

void reconstruct_channels(Array3<cfloat>& cube, const std::vector<bool>& known, ReconstructionMethod method,
                          const ReconstructionOptions& options) {
  check_known_size(known, cube.dim(0));
  const ChannelFiller checked(known, method, options, -1.0);  // validates before anything is read
  const std::size_t cells = cube.dim(1) * cube.dim(2);
  check_known_finite(cube.data(), cells, cells, cube.dim(2), checked);
  double noise = -1.0;
  if (needs_noise(method, options))
    noise = options.noise_power >= 0.0 ? options.noise_power : (cells > 0 ? estimate_noise_power(cube, known) : -1.0);
  const ChannelFiller filler(known, method, options, noise);
  cfloat* data = cube.data();
  parallel_for(cells, options.threads, [&](std::size_t begin, std::size_t end) {
    Workspace ws(filler.size(), filler.known_count());
    for (std::size_t cell = begin; cell < end; ++cell) filler.fill(data + cell, cells, ws);
  });
}

void reconstruct_vector(std::vector<cfloat>& x, const std::vector<bool>& known, ReconstructionMethod method,
                        const ReconstructionOptions& options) {
  check_known_size(known, x.size());
  const ChannelFiller filler(known, method, options, options.noise_power);
  check_known_finite(x.data(), 1, 1, 0, filler);
  Workspace ws(filler.size(), filler.known_count());
  filler.fill(x.data(), 1, ws);
}

int burg_model_order(const std::vector<bool>& known, const ReconstructionOptions& options) {
  return static_cast<int>(ChannelFiller(known, ReconstructionMethod::Burg, options, -1.0).burg_order());
}

int burg_selected_order(const std::vector<cfloat>& x, const std::vector<bool>& known,
                        const ReconstructionOptions& options) {
  check_known_size(known, x.size());
  const ChannelFiller filler(known, ReconstructionMethod::Burg, options, options.noise_power);
  check_known_finite(x.data(), 1, 1, 0, filler);
  Workspace ws(filler.size(), filler.known_count());
  return filler.selected_burg_order(x.data(), ws);
}

PlaneWaveFit plane_wave_fit(const std::vector<cfloat>& x, const std::vector<bool>& known,
                            const ReconstructionOptions& options) {
  check_known_size(known, x.size());
  const ChannelFiller filler(known, ReconstructionMethod::PlaneWave, options, options.noise_power);
  check_known_finite(x.data(), 1, 1, 0, filler);
  Workspace ws(filler.size(), filler.known_count());
  return filler.plane_wave(x.data(), ws);
}

}  // namespace r2s2
