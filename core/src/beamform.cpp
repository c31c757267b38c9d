// Beamforming and direction finding. Eigen stays inside this file; FFTs go through fft.h.
#include "r2s2/core/constants.h"
#include "r2s2/core/beamform.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>

#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

namespace {

// Largest angle grid or FFT length accepted; far beyond any useful resolution, it only stops absurd allocations.
constexpr int kMaxAzimuthBins = 1 << 16;
// Cells per batched FFT call in fft_beamform: big enough to amortise the call, small enough to stay in cache.
constexpr int kFftBlockCells = 512;
// Per-thread gather buffers up to this many elements (4 MiB) are kept between calls; larger ones are freed.
constexpr std::size_t kRetainedScratchElements = std::size_t{1} << 19;
// Single-cell estimators search a grid with at least this many points per array element before refining.
constexpr int kSearchPointsPerElement = 16;
// Golden-section steps: shrinks a one-grid-step bracket by 0.618^60 ~ 3e-13, below double angle noise.
constexpr int kGoldenSectionSteps = 60;
// Loading floor relative to trace / size, so a zero loading option still leaves an invertible covariance.
constexpr double kLoadingFloor = 1e-9;
// Eigenvalue floor for MDL relative to the largest one (keeps the logarithms finite).
constexpr double kEigenvalueFloor = 1e-12;
// A window is taken as symmetric when mirrored samples agree to this (relative to its peak).
constexpr double kSymmetryTolerance = 1e-6;
// Element x positions within this fraction of a grid step count as on the aperture grid (taper lookup).
constexpr double kGridFraction = 0.01;
// Samples of the continuous taper used for elements off a regular grid.
constexpr int kContinuousTaperSamples = 4096;

using Mat = Eigen::MatrixXcd;
using Vec = Eigen::VectorXcd;

// Rows [r0, r1) of the range-azimuth map: sum over Doppler of |rda|^2 (the one loop both the fused and the
// separate path run, so they give the same values).
void accumulate_range_azimuth_power(const RdaCube& rda, std::size_t r0, std::size_t r1, RangeAzimuthMap& out) {
  const std::size_t D = rda.dim(1), B = rda.dim(2);
  for (std::size_t r = r0; r < r1; ++r) {
    float* o = out.row(r);
    std::fill(o, o + B, 0.0f);
    for (std::size_t d = 0; d < D; ++d) {
      const cfloat* v = rda.row(r, d);
      for (std::size_t k = 0; k < B; ++k) o[k] += std::norm(v[k]);
    }
  }
}

std::string shape_text(std::size_t a, std::size_t b, std::size_t c) {
  return "(" + std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c) + ")";
}

void check_cube(const RangeDopplerCube& rd, const RadarConfig& radar, const char* what) {
  const std::size_t channels = static_cast<std::size_t>(radar.num_virtual_channels());
  if (rd.dim(0) != channels)
    throw Error(std::string(what) + ": range-Doppler cube has shape " + shape_text(rd.dim(0), rd.dim(1), rd.dim(2)) +
                " but radar '" + radar.name + "' has " + std::to_string(channels) + " virtual channels");
  if (rd.dim(1) == 0 || rd.dim(2) == 0)
    throw Error(std::string(what) + ": range-Doppler cube " + shape_text(rd.dim(0), rd.dim(1), rd.dim(2)) +
                " has no range or Doppler bins");
}

UniformLine require_ula(const RadarConfig& radar, const char* what) {
  UniformLine ula = radar.azimuth_ula();
  if (ula.channels.size() < 2 || !(ula.spacing_m > 0.0))
    throw Error(std::string(what) + ": radar '" + radar.name +
                "' has no azimuth ULA (needs at least 2 virtual channels on a uniform line along x)");
  return ula;
}

int resolve_subarray(const BeamformOptions& o, int ula_size) {
  if (o.subarray > 0) return o.subarray;
  return std::clamp(static_cast<int>(std::lround(2.0 * ula_size / 3.0)), 2, ula_size);
}

// Unit-mean symmetric taper of n elements. Cosine-sum windows from make_window are periodic (first sample
// zero for Hann); dropping the first sample of the n+1 periodic window gives the symmetric n-point one with
// no zero-weight element. Windows that are already symmetric are used as they are.
std::vector<double> symmetric_taper(const WindowSpec& spec, int n) {
  auto symmetric = [](const std::vector<float>& w) {
    const double peak = *std::max_element(w.begin(), w.end());
    for (std::size_t i = 0; i < w.size() / 2; ++i)
      if (std::abs(w[i] - w[w.size() - 1 - i]) > kSymmetryTolerance * peak) return false;
    return true;
  };
  std::vector<float> w = make_window(spec, n, false);
  if (n > 1 && !symmetric(w)) {
    std::vector<float> longer = make_window(spec, n + 1, false);
    std::vector<float> dropped(longer.begin() + 1, longer.end());
    if (symmetric(dropped)) w = dropped;
  }
  double mean = 0.0;
  for (float v : w) mean += v;
  mean /= n;
  if (!(mean > 0.0)) throw Error("beamform: window '" + window_name(spec) + "' has zero mean over " + std::to_string(n) + " elements");
  std::vector<double> out(n);
  for (int i = 0; i < n; ++i) out[i] = w[i] / mean;
  return out;
}

// Taper for an arbitrary array: elements weighted by their x position across the aperture. Elements on a
// regular x grid (the usual MIMO case, where several share an x) take the grid-point weights.
std::vector<double> aperture_taper(const WindowSpec& spec, const std::vector<VirtualChannel>& va, double grid_step) {
  const std::size_t n = va.size();
  double xmin = va[0].position_m[0], xmax = xmin;
  for (const auto& v : va) xmin = std::min(xmin, v.position_m[0]), xmax = std::max(xmax, v.position_m[0]);
  std::vector<double> w(n, 1.0);
  if (!(xmax - xmin > 0.0)) return w;
  bool on_grid = grid_step > 0.0;
  int points = 0;
  if (on_grid) {
    points = static_cast<int>(std::lround((xmax - xmin) / grid_step)) + 1;
    for (const auto& v : va) {
      double idx = (v.position_m[0] - xmin) / grid_step;
      if (std::abs(idx - std::round(idx)) > kGridFraction) on_grid = false;
    }
    if (points > kMaxAzimuthBins) on_grid = false;
  }
  if (!on_grid) points = kContinuousTaperSamples;
  const std::vector<double> taper = symmetric_taper(spec, points);
  for (std::size_t i = 0; i < n; ++i) {
    double t = (va[i].position_m[0] - xmin) / (xmax - xmin);
    w[i] = taper[static_cast<std::size_t>(std::lround(t * (points - 1)))];
  }
  double mean = 0.0;
  for (double v : w) mean += v;
  mean /= static_cast<double>(n);
  for (double& v : w) v /= mean;
  return w;
}

double half_fov_rad(const RadarConfig& radar) {
  return std::min(0.5 * radar.antenna.azimuth_fov_deg, 90.0) * kPi / 180.0;
}

std::vector<double> angle_grid(const RadarConfig& radar, int points) {
  const double h = half_fov_rad(radar);
  std::vector<double> g(points, 0.0);
  for (int i = 0; i < points && points > 1; ++i) g[i] = -h + 2.0 * h * i / (points - 1);
  return g;
}

// Steering vector of arbitrary elements toward azimuth az at elevation 0: u = (sin az, 0, -cos az).
Vec steering(const std::vector<VirtualChannel>& va, double az, double lambda) {
  Vec a(static_cast<Eigen::Index>(va.size()));
  const double ux = std::sin(az), uz = -std::cos(az);
  for (std::size_t i = 0; i < va.size(); ++i) {
    const double pu = va[i].position_m[0] * ux + va[i].position_m[2] * uz;
    a(static_cast<Eigen::Index>(i)) = std::polar(1.0, -2.0 * kPi * pu / lambda);
  }
  return a;
}

// Steering of an n-element ULA of spacing d, phase reference on its first element.
Vec ula_steering(int n, double d, double az, double lambda) {
  Vec a(n);
  const double step = -2.0 * kPi * d * std::sin(az) / lambda;
  for (int i = 0; i < n; ++i) a(i) = std::polar(1.0, step * i);
  return a;
}

// Forward-backward spatially smoothed covariance (size L) from a full ULA covariance (size N).
Mat fb_smooth(const Mat& full, int L) {
  const int K = static_cast<int>(full.rows()) - L + 1;
  Mat f = Mat::Zero(L, L);
  for (int k = 0; k < K; ++k) f += full.block(k, k, L, L);
  f /= static_cast<double>(K);
  Mat b(L, L);
  for (int i = 0; i < L; ++i)
    for (int j = 0; j < L; ++j) b(i, j) = std::conj(f(L - 1 - i, L - 1 - j));
  return 0.5 * (f + b);
}

void add_loading(Mat& r, double relative) {
  const double trace = r.diagonal().real().sum();
  const double delta = std::max(relative, kLoadingFloor) * trace / static_cast<double>(r.rows());
  r.diagonal().array() += delta;
}

struct Subspaces {
  Mat noise;   // columns: eigenvectors of the L - M smallest eigenvalues
  Mat signal;  // columns: eigenvectors of the M largest eigenvalues
  int order = 0;
};

// Eigen-split of a loaded FB covariance. order_option 0 = MDL with `snapshots`, at least min_order. Callers
// count forward and backward subarray snapshots (2 K per data snapshot), the usual FB convention.
Subspaces split_subspaces(const Mat& r, int order_option, double snapshots, int min_order) {
  Eigen::SelfAdjointEigenSolver<Mat> eig(r);
  if (eig.info() != Eigen::Success) throw Error("beamform: covariance eigen-decomposition did not converge");
  const int L = static_cast<int>(r.rows());
  int m = order_option;
  if (m == 0) {
    const Eigen::VectorXd ev = eig.eigenvalues();
    m = std::max(min_order, mdl_source_count(std::vector<double>(ev.data(), ev.data() + ev.size()), snapshots));
  }
  m = std::min(m, L - 1);
  Subspaces s;
  s.order = m;
  s.noise = eig.eigenvectors().leftCols(L - m);  // eigenvalues are ascending
  s.signal = eig.eigenvectors().rightCols(m);
  return s;
}

double music_pseudospectrum(const Mat& noise, const Vec& a) {
  const double denom = (noise.adjoint() * a).squaredNorm();
  const double norm = a.squaredNorm();
  return norm / std::max(denom, norm * 1e-14);
}

// Interior local maxima of f on grid, each refined by golden-section search between its neighbours.
// Returns (angle, value), largest value first.
std::vector<std::pair<double, double>> refined_peaks(const std::function<double(double)>& f,
                                                     const std::vector<double>& grid) {
  std::vector<double> v(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) v[i] = f(grid[i]);
  std::vector<std::pair<double, double>> peaks;
  const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
  for (std::size_t i = 1; i + 1 < grid.size(); ++i) {
    if (!(v[i] > v[i - 1] && v[i] >= v[i + 1])) continue;
    double a = grid[i - 1], b = grid[i + 1];
    double c = b - gr * (b - a), d = a + gr * (b - a);
    double fc = f(c), fd = f(d);
    for (int it = 0; it < kGoldenSectionSteps; ++it) {
      if (fc > fd) {
        b = d, d = c, fd = fc;
        c = b - gr * (b - a), fc = f(c);
      } else {
        a = c, c = d, fc = fd;
        d = a + gr * (b - a), fd = f(d);
      }
    }
    double x = 0.5 * (a + b), fx = f(x);
    if (v[i] > fx) x = grid[i], fx = v[i];
    peaks.emplace_back(x, fx);
  }
  std::stable_sort(peaks.begin(), peaks.end(), [](const auto& p, const auto& q) { return p.second > q.second; });
  return peaks;
}

// Orders angles by their least-squares fitted power in the ULA snapshot x (strongest first).
std::vector<double> order_by_fitted_power(std::vector<double> az, const Vec& x, double d, double lambda) {
  if (az.size() < 2) return az;
  const int n = static_cast<int>(x.size());
  Mat A(n, static_cast<Eigen::Index>(az.size()));
  for (std::size_t i = 0; i < az.size(); ++i) A.col(static_cast<Eigen::Index>(i)) = ula_steering(n, d, az[i], lambda);
  const Vec s = A.completeOrthogonalDecomposition().solve(x);
  std::vector<std::size_t> idx(az.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t p, std::size_t q) {
    return std::norm(s(static_cast<Eigen::Index>(p))) > std::norm(s(static_cast<Eigen::Index>(q)));
  });
  std::vector<double> out;
  for (std::size_t i : idx) out.push_back(az[i]);
  return out;
}

int search_points(const BeamformOptions& o, int elements) {
  return std::min(kMaxAzimuthBins, std::max(o.azimuth_bins, kSearchPointsPerElement * elements));
}

Vec ula_values(const std::vector<cfloat>& cell, const UniformLine& ula) {
  Vec x(static_cast<Eigen::Index>(ula.channels.size()));
  for (std::size_t i = 0; i < ula.channels.size(); ++i)
    x(static_cast<Eigen::Index>(i)) = cdouble(cell[static_cast<std::size_t>(ula.channels[i])]);
  return x;
}

std::vector<double> estimate_fft(const std::vector<cfloat>& cell, const RadarConfig& radar, const BeamformOptions& o,
                                  int max_targets) {
  const UniformLine ula = require_ula(radar, "estimate_azimuths");
  const int n = static_cast<int>(ula.channels.size());
  const int bins = fft_azimuth_bins(radar, o);
  const std::vector<double> taper = symmetric_taper(o.window, n);
  std::vector<cfloat, AlignedAllocator<cfloat>> buf(static_cast<std::size_t>(bins), cfloat(0, 0));
  const int h = bins / 2;
  for (int i = 0; i < n; ++i) {
    const cdouble w = taper[i] * std::polar(1.0, -2.0 * kPi * h * i / bins);
    buf[i] = cell[static_cast<std::size_t>(ula.channels[i])] * cfloat(w);
  }
  FftLayout l;
  l.n = bins;
  l.in_dist = l.out_dist = bins;
  fft_c2c(buf.data(), buf.data(), l, true);
  std::vector<double> p(static_cast<std::size_t>(bins));
  double pmax = 0.0;
  for (int k = 0; k < bins; ++k) pmax = std::max(pmax, p[k] = std::norm(cdouble(buf[k])));
  if (!(pmax > 0.0)) return {};
  auto logp = [&](int k) { return std::log(p[static_cast<std::size_t>((k + bins) % bins)] + 1e-30 * pmax); };
  const double lambda = radar.wavelength_m(), period = lambda / ula.spacing_m;  // sine span of the bins
  std::vector<std::pair<double, double>> peaks;  // (sine, power)
  for (int k = 0; k < bins && bins >= 3; ++k) {
    const double l0 = logp(k), lm = logp(k - 1), lp = logp(k + 1);
    if (!(p[k] > p[(k + bins - 1) % bins] && p[k] >= p[(k + 1) % bins])) continue;
    const double curv = lm - 2.0 * l0 + lp;
    const double delta = curv < 0.0 ? std::clamp(0.5 * (lm - lp) / curv, -0.5, 0.5) : 0.0;
    double s = (k + delta - h) * period / bins;
    if (s >= 0.5 * period) s -= period;
    if (s < -0.5 * period) s += period;
    peaks.emplace_back(s, p[k]);
  }
  std::stable_sort(peaks.begin(), peaks.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::vector<double> out;
  for (const auto& pk : peaks) {
    if (static_cast<int>(out.size()) == max_targets) break;
    if (std::abs(pk.first) <= 1.0) out.push_back(std::asin(pk.first));
  }
  return out;
}

}  // namespace

BeamformerKind parse_beamformer(const std::string& text) {
  if (text == "fft") return BeamformerKind::Fft;
  if (text == "bartlett") return BeamformerKind::Bartlett;
  if (text == "capon") return BeamformerKind::Capon;
  if (text == "music") return BeamformerKind::Music;
  if (text == "esprit") return BeamformerKind::Esprit;
  throw Error("beamformer: unknown kind '" + text + "' (expected fft, bartlett, capon, music or esprit)");
}

std::string beamformer_name(BeamformerKind kind) {
  switch (kind) {
    case BeamformerKind::Fft: return "fft";
    case BeamformerKind::Bartlett: return "bartlett";
    case BeamformerKind::Capon: return "capon";
    case BeamformerKind::Music: return "music";
    case BeamformerKind::Esprit: return "esprit";
  }
  return "unknown";
}

void validate_beamform_options(const BeamformOptions& o, const RadarConfig& radar, BeamformerKind kind) {
  auto bad = [](const std::string& key, const std::string& why) {
    throw Error("beamform options: '" + key + "' " + why);
  };
  if (o.azimuth_bins < 1 || o.azimuth_bins > kMaxAzimuthBins)
    bad("azimuth_bins", "is " + std::to_string(o.azimuth_bins) + ", must be 1.." + std::to_string(kMaxAzimuthBins));
  if (!std::isfinite(o.diagonal_loading) || o.diagonal_loading < 0.0)
    bad("diagonal_loading", "is " + std::to_string(o.diagonal_loading) + ", must be finite and >= 0");
  if (o.threads < 0) bad("threads", "is " + std::to_string(o.threads) + ", must be >= 0 (0 = all cores)");
  if (o.subarray < 0) bad("subarray", "is " + std::to_string(o.subarray) + ", must be >= 0 (0 = automatic)");
  if (o.sources < 0) bad("sources", "is " + std::to_string(o.sources) + ", must be >= 0 (0 = MDL)");
  if (!std::isfinite(o.window.sidelobe_db) || o.window.sidelobe_db < 0.0)
    bad("window.sidelobe_db", "is " + std::to_string(o.window.sidelobe_db) + ", must be finite and >= 0");
  if (o.window.kind == WindowKind::Taylor && o.window.taylor_nbar < 2)
    bad("window.taylor_nbar", "is " + std::to_string(o.window.taylor_nbar) + ", must be >= 2");
  if (kind == BeamformerKind::Fft || kind == BeamformerKind::Music || kind == BeamformerKind::Esprit) {
    const UniformLine ula = require_ula(radar, "beamform");
    const int n = static_cast<int>(ula.channels.size());
    if (kind != BeamformerKind::Fft) {
      if (o.subarray != 0 && (o.subarray < 2 || o.subarray > n))
        bad("subarray", "is " + std::to_string(o.subarray) + ", must be 2.." + std::to_string(n) +
                            " (the ULA of radar '" + radar.name + "' has " + std::to_string(n) + " elements)");
      const int L = resolve_subarray(o, n);
      if (o.sources >= L)
        bad("sources", "is " + std::to_string(o.sources) + ", must be below the subarray length " + std::to_string(L));
    }
  }
}

int fft_azimuth_bins(const RadarConfig& radar, const BeamformOptions& options) {
  const UniformLine ula = require_ula(radar, "fft beamform");
  return std::max(options.azimuth_bins, static_cast<int>(ula.channels.size()));
}

std::vector<double> fft_sine_axis(const RadarConfig& radar, int bins) {
  if (bins < 1) throw Error("fft_sine_axis: bins is " + std::to_string(bins) + ", must be >= 1");
  const UniformLine ula = require_ula(radar, "fft_sine_axis");
  const double scale = radar.wavelength_m() / (bins * ula.spacing_m);
  std::vector<double> s(static_cast<std::size_t>(bins));
  for (int k = 0; k < bins; ++k) s[k] = (k - bins / 2) * scale;
  return s;
}

std::vector<double> azimuth_axis_rad(const RadarConfig& radar, BeamformerKind kind, const BeamformOptions& o) {
  validate_beamform_options(o, radar, kind == BeamformerKind::Esprit ? BeamformerKind::Fft : kind);
  if (kind == BeamformerKind::Fft || kind == BeamformerKind::Esprit) {
    std::vector<double> az = fft_sine_axis(radar, fft_azimuth_bins(radar, o));
    for (double& v : az) v = std::abs(v) <= 1.0 ? std::asin(v) : std::numeric_limits<double>::quiet_NaN();
    return az;
  }
  return angle_grid(radar, o.azimuth_bins);
}

RangeDopplerCube extract_ula(const RangeDopplerCube& rd, const RadarConfig& radar) {
  check_cube(rd, radar, "extract_ula");
  const UniformLine ula = require_ula(radar, "extract_ula");
  RangeDopplerCube out(ula.channels.size(), rd.dim(1), rd.dim(2));
  const std::size_t plane = rd.dim(1) * rd.dim(2);
  for (std::size_t i = 0; i < ula.channels.size(); ++i)
    std::copy(rd.plane(static_cast<std::size_t>(ula.channels[i])),
              rd.plane(static_cast<std::size_t>(ula.channels[i])) + plane, out.plane(i));
  return out;
}

RdaCube fft_beamform(const RangeDopplerCube& rd, const RadarConfig& radar, const BeamformOptions& options) {
  RdaCube out;
  fft_beamform_into(rd, radar, options, out);
  return out;
}

void fft_beamform_into(const RangeDopplerCube& rd, const RadarConfig& radar, const BeamformOptions& o, RdaCube& out,
                       RangeAzimuthMap* range_azimuth) {
  validate_beamform_options(o, radar, BeamformerKind::Fft);
  check_cube(rd, radar, "fft beamform");
  const UniformLine ula = require_ula(radar, "fft beamform");
  const int n = static_cast<int>(ula.channels.size());
  const int bins = fft_azimuth_bins(radar, o);
  const std::size_t R = rd.dim(1), D = rd.dim(2), B = static_cast<std::size_t>(bins);
  if (out.dim(0) != R || out.dim(1) != D || out.dim(2) != B) out = RdaCube(R, D, B);
  if (range_azimuth && (range_azimuth->rows() != R || range_azimuth->cols() != B))
    *range_azimuth = RangeAzimuthMap(R, B);

  // Taper times exp(-j 2 pi h i / bins): shifts the spectrum by h = bins/2 so broadside lands at bin h.
  // The inverse (e^{+j}) transform is the forward one with its bins reversed: with the steering sign
  // exp(-j 2 pi p.u / lambda), bin k then reads sin(az) = (k - h) lambda / (bins d), increasing in k.
  const std::vector<double> taper = symmetric_taper(o.window, n);
  std::vector<cfloat> weight(static_cast<std::size_t>(n));
  const int h = bins / 2;
  for (int i = 0; i < n; ++i) weight[i] = cfloat(taper[i] * std::polar(1.0, -2.0 * kPi * h * i / bins));

  // Blocks of whole range bins at fixed global boundaries: every block is transformed by the same plan
  // whatever the thread count, so results do not depend on it.
  const std::size_t block = std::max<std::size_t>(1, kFftBlockCells / D);
  const std::size_t blocks = (R + block - 1) / block;
  const std::size_t scratch_size = block * D * B;
  parallel_for(blocks, o.threads, [&](std::size_t b0, std::size_t b1) {
    // Zero-padded gather buffer, kept per thread: only the first n entries of each cell are ever written,
    // so the padding is zeroed once per thread rather than once per block.
    thread_local std::vector<cfloat, AlignedAllocator<cfloat>> scratch;
    thread_local std::size_t scratch_stride = 0;
    if (scratch.size() != scratch_size || scratch_stride != B) {
      scratch.assign(scratch_size, cfloat(0, 0));
      scratch_stride = B;
    }
    for (std::size_t b = b0; b < b1; ++b) {
      const std::size_t r0 = b * block, r1 = std::min(R, r0 + block);
      const std::size_t cells = (r1 - r0) * D;
      for (int i = 0; i < n; ++i) {
        const cfloat w = weight[i];
        for (std::size_t r = r0; r < r1; ++r) {
          const cfloat* src = rd.row(static_cast<std::size_t>(ula.channels[i]), r);
          cfloat* col = scratch.data() + (r - r0) * D * B + i;
          for (std::size_t d = 0; d < D; ++d) col[d * B] = src[d] * w;
        }
      }
      FftLayout l;
      l.n = bins;
      l.howmany = static_cast<int>(cells);
      l.in_dist = l.out_dist = bins;
      cfloat* dst = out.row(r0, 0);
      fft_c2c(scratch.data(), dst, l, true);
      if (range_azimuth)  // fused while the block is in cache: saves a second pass over the whole cube
        accumulate_range_azimuth_power(out, r0, r1, *range_azimuth);
    }
    if (scratch.size() > kRetainedScratchElements) {
      scratch.clear();
      scratch.shrink_to_fit();
      scratch_stride = 0;
    }
  });
}

RangeAzimuthMap range_azimuth_power(const RdaCube& rda, int threads) {
  if (threads < 0) throw Error("range_azimuth_power: threads is " + std::to_string(threads) + ", must be >= 0");
  const std::size_t R = rda.dim(0), B = rda.dim(2);
  RangeAzimuthMap out(R, B, 0.0f);
  parallel_for(R, threads, [&](std::size_t r0, std::size_t r1) { accumulate_range_azimuth_power(rda, r0, r1, out); });
  return out;
}

RangeAzimuthMap range_azimuth_map(const RangeDopplerCube& rd, const RadarConfig& radar, BeamformerKind kind,
                                  const BeamformOptions& o) {
  if (kind == BeamformerKind::Fft || kind == BeamformerKind::Esprit) {
    RdaCube beams;
    RangeAzimuthMap map;
    fft_beamform_into(rd, radar, o, beams, &map);
    return map;
  }
  validate_beamform_options(o, radar, kind);
  check_cube(rd, radar, "range_azimuth_map");
  const std::size_t R = rd.dim(1), D = rd.dim(2);
  const std::vector<double> grid = angle_grid(radar, o.azimuth_bins);
  const Eigen::Index A = static_cast<Eigen::Index>(grid.size());
  const double lambda = radar.wavelength_m();
  RangeAzimuthMap out(R, grid.size(), 0.0f);

  if (kind == BeamformerKind::Bartlett || kind == BeamformerKind::Capon) {
    const std::vector<VirtualChannel> va = radar.virtual_array();
    const Eigen::Index N = static_cast<Eigen::Index>(va.size());
    Mat S(N, A);
    for (Eigen::Index a = 0; a < A; ++a) S.col(a) = steering(va, grid[static_cast<std::size_t>(a)], lambda);
    if (kind == BeamformerKind::Bartlett) {
      const std::vector<double> w = aperture_taper(o.window, va, radar.azimuth_ula().spacing_m);
      for (Eigen::Index i = 0; i < N; ++i) S.row(i) *= w[static_cast<std::size_t>(i)];
    }
    parallel_for(R, o.threads, [&](std::size_t r0, std::size_t r1) {
      Mat X(N, static_cast<Eigen::Index>(D));
      for (std::size_t r = r0; r < r1; ++r) {
        for (Eigen::Index i = 0; i < N; ++i) {
          const cfloat* src = rd.row(static_cast<std::size_t>(i), r);
          for (std::size_t d = 0; d < D; ++d) X(i, static_cast<Eigen::Index>(d)) = cdouble(src[d]);
        }
        float* dst = out.row(r);
        if (kind == BeamformerKind::Bartlett) {
          const Mat Y = S.adjoint() * X;
          for (Eigen::Index a = 0; a < A; ++a) dst[a] = static_cast<float>(Y.row(a).squaredNorm());
          continue;
        }
        Mat cov = X * X.adjoint() / static_cast<double>(D);
        if (!(cov.diagonal().real().sum() > 0.0)) continue;  // empty range bin: zero power
        add_loading(cov, o.diagonal_loading);
        const Eigen::LLT<Mat> llt(cov);
        if (llt.info() != Eigen::Success) throw Error("range_azimuth_map: Capon covariance is not positive definite");
        const Mat Z = llt.solve(S);
        const double scale = static_cast<double>(D) * static_cast<double>(N * N);
        for (Eigen::Index a = 0; a < A; ++a) dst[a] = static_cast<float>(scale / S.col(a).dot(Z.col(a)).real());
      }
    });
    return out;
  }

  // MUSIC over the ULA.
  const UniformLine ula = require_ula(radar, "range_azimuth_map");
  const int n = static_cast<int>(ula.channels.size()), L = resolve_subarray(o, n), K = n - L + 1;
  Mat S(L, A);
  for (Eigen::Index a = 0; a < A; ++a) S.col(a) = ula_steering(L, ula.spacing_m, grid[static_cast<std::size_t>(a)], lambda);
  parallel_for(R, o.threads, [&](std::size_t r0, std::size_t r1) {
    Mat X(n, static_cast<Eigen::Index>(D));
    for (std::size_t r = r0; r < r1; ++r) {
      for (int i = 0; i < n; ++i) {
        const cfloat* src = rd.row(static_cast<std::size_t>(ula.channels[i]), r);
        for (std::size_t d = 0; d < D; ++d) X(i, static_cast<Eigen::Index>(d)) = cdouble(src[d]);
      }
      const Mat full = X * X.adjoint() / static_cast<double>(D);
      const double element_power = full.diagonal().real().sum() / n;
      if (!(element_power > 0.0)) continue;
      Mat cov = fb_smooth(full, L);
      add_loading(cov, o.diagonal_loading);
      const Subspaces sub = split_subspaces(cov, o.sources, 2.0 * K * static_cast<double>(D), 0);
      const double scale = element_power * static_cast<double>(D);
      float* dst = out.row(r);
      for (Eigen::Index a = 0; a < A; ++a)
        dst[a] = static_cast<float>(scale * music_pseudospectrum(sub.noise, S.col(a)));
    }
  });
  return out;
}

std::vector<double> estimate_azimuths(const std::vector<cfloat>& cell, const RadarConfig& radar, BeamformerKind kind,
                                      const BeamformOptions& o, int max_targets) {
  validate_beamform_options(o, radar, kind);
  if (max_targets < 1) throw Error("estimate_azimuths: max_targets is " + std::to_string(max_targets) + ", must be >= 1");
  const std::size_t channels = static_cast<std::size_t>(radar.num_virtual_channels());
  if (cell.size() != channels)
    throw Error("estimate_azimuths: cell has " + std::to_string(cell.size()) + " values but radar '" + radar.name +
                "' has " + std::to_string(channels) + " virtual channels");
  for (std::size_t i = 0; i < cell.size(); ++i)
    if (!std::isfinite(cell[i].real()) || !std::isfinite(cell[i].imag()))
      throw Error("estimate_azimuths: channel " + std::to_string(i) + " is not finite");

  if (kind == BeamformerKind::Fft) return estimate_fft(cell, radar, o, max_targets);
  const double lambda = radar.wavelength_m();

  std::vector<double> out;
  if (kind == BeamformerKind::Bartlett || kind == BeamformerKind::Capon) {
    const std::vector<VirtualChannel> va = radar.virtual_array();
    const int N = static_cast<int>(va.size());
    Vec x(N);
    for (int i = 0; i < N; ++i) x(i) = cdouble(cell[static_cast<std::size_t>(i)]);
    if (!(x.squaredNorm() > 0.0)) return {};
    std::function<double(double)> f;
    Eigen::VectorXd w;
    Mat cov_inv;
    if (kind == BeamformerKind::Bartlett) {
      const std::vector<double> taper = aperture_taper(o.window, va, radar.azimuth_ula().spacing_m);
      w = Eigen::Map<const Eigen::VectorXd>(taper.data(), N);
      f = [&](double az) { return std::norm(steering(va, az, lambda).cwiseProduct(w).dot(x)); };
    } else {
      Mat cov = x * x.adjoint();
      add_loading(cov, o.diagonal_loading);
      cov_inv = cov.llt().solve(Mat::Identity(N, N));
      f = [&](double az) {
        const Vec a = steering(va, az, lambda);
        return static_cast<double>(N) * N / a.dot(cov_inv * a).real();
      };
    }
    for (const auto& pk : refined_peaks(f, angle_grid(radar, search_points(o, N)))) {
      if (static_cast<int>(out.size()) == max_targets) break;
      out.push_back(pk.first);
    }
    return out;
  }

  // MUSIC and ESPRIT: one snapshot, forward-backward smoothed over subarrays of the ULA.
  const UniformLine ula = require_ula(radar, "estimate_azimuths");
  const int n = static_cast<int>(ula.channels.size()), L = resolve_subarray(o, n), K = n - L + 1;
  const Vec x = ula_values(cell, ula);
  if (!(x.squaredNorm() > 0.0)) return {};
  Mat cov = fb_smooth(x * x.adjoint(), L);
  add_loading(cov, o.diagonal_loading);
  const Subspaces sub = split_subspaces(cov, o.sources, 2.0 * K, 1);
  std::vector<double> found;
  if (kind == BeamformerKind::Music) {
    auto f = [&](double az) { return music_pseudospectrum(sub.noise, ula_steering(L, ula.spacing_m, az, lambda)); };
    for (const auto& pk : refined_peaks(f, angle_grid(radar, search_points(o, n)))) {
      if (static_cast<int>(found.size()) == sub.order) break;
      found.push_back(pk.first);
    }
  } else {
    // TLS ESPRIT: the two overlapping (L-1)-element subarrays differ by diag(z), z = exp(-j 2 pi d sin / lambda).
    const int m = sub.order;
    Mat C(L - 1, 2 * m);
    C << sub.signal.topRows(L - 1), sub.signal.bottomRows(L - 1);
    const Eigen::JacobiSVD<Mat> svd(C, Eigen::ComputeFullV);
    const Mat V = svd.matrixV();
    const Mat psi = -V.topRightCorner(m, m) * V.bottomRightCorner(m, m).inverse();
    if (!psi.allFinite()) return {};  // degenerate subspace (e.g. a rank-deficient cell): no estimate
    const Eigen::ComplexEigenSolver<Mat> ces(psi, false);
    if (ces.info() != Eigen::Success) throw Error("estimate_azimuths: ESPRIT eigenvalues did not converge");
    for (Eigen::Index i = 0; i < m; ++i) {
      const double s = -std::arg(ces.eigenvalues()(i)) * lambda / (2.0 * kPi * ula.spacing_m);
      if (std::abs(s) <= 1.0) found.push_back(std::asin(s));
    }
  }
  found = order_by_fitted_power(found, x, ula.spacing_m, lambda);
  if (static_cast<int>(found.size()) > max_targets) found.resize(static_cast<std::size_t>(max_targets));
  return found;
}

int mdl_source_count(std::vector<double> ev, double snapshots) {
  if (ev.empty()) throw Error("mdl_source_count: no eigenvalues");
  if (!(snapshots >= 1.0)) throw Error("mdl_source_count: snapshots is " + std::to_string(snapshots) + ", must be >= 1");
  std::sort(ev.begin(), ev.end(), std::greater<double>());
  for (double v : ev)
    if (!std::isfinite(v)) throw Error("mdl_source_count: eigenvalue is not finite");
  const double floor = std::max(ev.front(), 0.0) * kEigenvalueFloor + std::numeric_limits<double>::min();
  for (double& v : ev) v = std::max(v, floor);
  const int p = static_cast<int>(ev.size());
  int best = 0;
  double best_mdl = std::numeric_limits<double>::infinity();
  for (int k = 0; k < p; ++k) {
    double mean = 0.0, mean_log = 0.0;
    for (int i = k; i < p; ++i) mean += ev[i], mean_log += std::log(ev[i]);
    mean /= p - k;
    mean_log /= p - k;
    const double mdl = -snapshots * (p - k) * (mean_log - std::log(mean)) + 0.5 * k * (2.0 * p - k) * std::log(snapshots);
    if (mdl < best_mdl) best_mdl = mdl, best = k;
  }
  return best;
}

Array3<cfloat> channel_fft(const Array3<cfloat>& in, int nfft, int threads) {
  if (nfft < 0) throw Error("channel_fft: nfft is " + std::to_string(nfft) + ", must be >= 0");
  if (threads < 0) throw Error("channel_fft: threads is " + std::to_string(threads) + ", must be >= 0");
  if (in.empty()) throw Error("channel_fft: input " + shape_text(in.dim(0), in.dim(1), in.dim(2)) + " is empty");
  if (nfft > kMaxAzimuthBins) throw Error("channel_fft: nfft is " + std::to_string(nfft) + ", above " + std::to_string(kMaxAzimuthBins));
  const std::size_t C = in.dim(0), R = in.dim(1), D = in.dim(2);
  const int bins = std::max(static_cast<int>(C), nfft);
  Array3<cfloat> out(static_cast<std::size_t>(bins), R, D, cfloat(0, 0));
  const int h = bins / 2;
  std::vector<cfloat> phase(C);
  for (std::size_t c = 0; c < C; ++c) phase[c] = cfloat(std::polar(1.0, -2.0 * kPi * h * static_cast<double>(c) / bins));
  parallel_for(R, threads, [&](std::size_t r0, std::size_t r1) {
    for (std::size_t r = r0; r < r1; ++r) {
      for (std::size_t c = 0; c < C; ++c) {
        const cfloat* src = in.row(c, r);
        cfloat* dst = out.row(c, r);
        for (std::size_t d = 0; d < D; ++d) dst[d] = src[d] * phase[c];
      }
      // Strided in-place transform over the channel axis, one per Doppler bin of this range bin.
      FftLayout l;
      l.n = bins;
      l.howmany = static_cast<int>(D);
      l.in_stride = l.out_stride = static_cast<int>(R * D);
      l.in_dist = l.out_dist = 1;
      fft_c2c(out.row(0, r), out.row(0, r), l, true);
    }
  });
  return out;
}

}  // namespace r2s2
