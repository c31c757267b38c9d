// 2-D CA and OS CFAR (cfar.h) with thresholds designed for the exact false-alarm probability.
#include "r2s2/core/cfar.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <tuple>
#include <vector>

#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

namespace {

// ln Gamma(x) for x > 0. lgamma_r, not std::lgamma: glibc's lgamma writes the global signgam, a data race
// when thresholds are designed in parallel (found by TSan). Same value, bit for bit.
double log_gamma(double x) {
  int sign = 0;
  return ::lgamma_r(x, &sign);
}

constexpr double kNegInf = -std::numeric_limits<double>::infinity();
constexpr int kMaxContinuedFractionTerms = 200000;  // a ~ 4e5 (N L of big windows) needs ~sqrt(a) terms
constexpr double kContinuedFractionEpsilon = 1e-15;
constexpr double kLentzTiny = 1e-300;               // keeps Lentz's recurrences away from division by zero
constexpr int kSimpsonIntervals = 1024;             // OS quadrature: factors agree with 16384 intervals to 13 digits
constexpr double kSupportLogCut = 120.0;            // OS quadrature: drop where f_k < e^-120 of its peak
constexpr double kBisectionRelTol = 1e-13;
constexpr std::size_t kCaCellsPerThread = 1u << 18;  // below this a CA pass is faster than starting a thread

std::string cell_text(std::size_t r, std::size_t d) {
  return "(range " + std::to_string(r) + ", Doppler " + std::to_string(d) + ")";
}

// Modified Lentz evaluation of the continued fraction of I_x(a, b) (converges fast for x < (a+1)/(a+b+2)).
double beta_continued_fraction(double a, double b, double x) {
  auto away_from_zero = [](double v) { return std::abs(v) < kLentzTiny ? kLentzTiny : v; };
  double c = 1.0;
  double d = 1.0 / away_from_zero(1.0 - (a + b) * x / (a + 1.0));
  double h = d;
  for (int m = 1; m <= kMaxContinuedFractionTerms; ++m) {
    const double two_m = 2.0 * m;
    const double even = m * (b - m) * x / ((a + two_m - 1.0) * (a + two_m));
    d = 1.0 / away_from_zero(1.0 + even * d);
    c = away_from_zero(1.0 + even / c);
    h *= d * c;
    const double odd = -(a + m) * (a + b + m) * x / ((a + two_m) * (a + two_m + 1.0));
    d = 1.0 / away_from_zero(1.0 + odd * d);
    c = away_from_zero(1.0 + odd / c);
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1.0) < kContinuedFractionEpsilon) return h;
  }
  throw Error("incomplete beta: continued fraction did not converge for a = " + std::to_string(a) +
              ", b = " + std::to_string(b) + ", x = " + std::to_string(x));
}

// log P(n, x) and log Q(n, x) of the integer-shape gamma distribution, each accurate where it is small.
struct GammaTails {
  double log_p, log_q;
};
GammaTails gamma_tails(int n, double x) {
  if (x <= 0.0) return {kNegInf, 0.0};
  if (x < n) {
    // P = e^-x x^n / n! * sum_m x^m / ((n+1)...(n+m)); terms shrink since x < n + m.
    double term = 1.0, sum = 1.0;
    for (int m = 1; m < 1000000; ++m) {
      term *= x / (n + m);
      sum += term;
      if (term < sum * 1e-17) break;
    }
    const double log_p = -x + n * std::log(x) - log_gamma(n + 1.0) + std::log(sum);
    return {log_p, std::log1p(-std::exp(log_p))};
  }
  // Q = e^-x sum_{j<n} x^j / j!, summed downward from the largest term j = n - 1.
  double term = 1.0, sum = 1.0;
  for (int j = n - 1; j >= 1; --j) {
    term *= j / x;
    sum += term;
    if (term < sum * 1e-17) break;
  }
  const double log_q = -x + (n - 1) * std::log(x) - log_gamma(static_cast<double>(n)) + std::log(sum);
  return {std::log1p(-std::exp(log_q)), log_q};
}

// Quadrature nodes and weights (density included, normalised) for the k-th smallest of N Gamma(L) variables.
struct OrderStatisticQuadrature {
  std::vector<double> y, w;
};
OrderStatisticQuadrature order_statistic_quadrature(int N, int k, int L) {
  const double log_norm = log_gamma(N + 1.0) - log_gamma(static_cast<double>(k)) - log_gamma(N - k + 1.0) -
                          log_gamma(static_cast<double>(L));
  auto log_density = [&](double y) {
    if (y <= 0.0) return (L == 1 && k == 1) ? std::log(static_cast<double>(N)) : kNegInf;
    const GammaTails t = gamma_tails(L, y);
    return log_norm + (k - 1) * t.log_p + (N - k) * t.log_q + (L - 1) * std::log(y) - y;
  };
  // Beyond y_top even N times the parent density underflows.
  double y_top = L + 10.0;
  while ((L - 1) * std::log(y_top) - y_top - log_gamma(static_cast<double>(L)) + std::log(static_cast<double>(N)) > -800.0)
    y_top *= 1.5;
  // The parent is log-concave, so f_k is unimodal: golden-section search for its mode.
  const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
  double lo = 0.0, hi = y_top;
  for (int it = 0; it < 200 && hi - lo > 1e-12 * y_top; ++it) {
    const double m1 = hi - golden * (hi - lo), m2 = lo + golden * (hi - lo);
    if (log_density(m1) < log_density(m2)) lo = m1;
    else hi = m2;
  }
  const double mode = 0.5 * (lo + hi);
  const double cut = log_density(mode) - kSupportLogCut;
  auto edge = [&](double inside, double outside) {
    if (log_density(outside) >= cut) return outside;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (inside + outside);
      (log_density(mid) >= cut ? inside : outside) = mid;
    }
    return outside;
  };
  const double y_lo = edge(mode, 0.0), y_hi = edge(mode, y_top);
  OrderStatisticQuadrature q;
  q.y.resize(kSimpsonIntervals + 1);
  q.w.resize(kSimpsonIntervals + 1);
  const double h = (y_hi - y_lo) / kSimpsonIntervals;
  double total = 0.0;
  for (int i = 0; i <= kSimpsonIntervals; ++i) {
    const double y = y_lo + i * h;
    const double simpson = (i == 0 || i == kSimpsonIntervals) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    q.y[i] = y;
    q.w[i] = simpson * h / 3.0 * std::exp(log_density(y));
    total += q.w[i];
  }
  for (double& w : q.w) w /= total;  // removes the (tiny) truncation and quadrature error of the mass
  return q;
}

double os_pfa_numeric(const OrderStatisticQuadrature& q, int L, double alpha) {
  double p = 0.0;
  for (std::size_t i = 0; i < q.y.size(); ++i)
    if (q.w[i] > 0.0) p += q.w[i] * std::exp(gamma_tails(L, alpha * q.y[i]).log_q);
  return p;
}

void check_design(CfarKind kind, int training_cells, int os_rank, int looks) {
  if (training_cells < 1) throw Error("CFAR: training cell count must be >= 1, got " + std::to_string(training_cells));
  if (looks < 1) throw Error("CFAR: looks must be >= 1, got " + std::to_string(looks));
  if (kind == CfarKind::OrderedStatistic && (os_rank < 1 || os_rank > training_cells))
    throw Error("CFAR: OS rank " + std::to_string(os_rank) + " is outside [1, " + std::to_string(training_cells) + "]");
}

// Smallest alpha with pfa_of(alpha) <= target, for a decreasing pfa_of with pfa_of(0) = 1.
template <class F>
double solve_decreasing(const F& pfa_of, double target) {
  double lo = 0.0, hi = 1.0;
  for (int doubling = 0; pfa_of(hi) > target; ++doubling) {
    if (doubling > 1000) throw Error("CFAR: threshold factor search diverged");
    lo = hi;
    hi *= 2.0;
  }
  for (int it = 0; it < 300 && hi - lo > kBisectionRelTol * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (pfa_of(mid) > target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Process-wide cache: (what, kind, N, k, L, pfa) -> value. Factors are costly for OS with L > 1.
using CacheKey = std::tuple<int, int, int, int, int, double>;
std::mutex g_cache_mutex;
std::map<CacheKey, double>& cache() {
  static std::map<CacheKey, double> values;
  return values;
}
template <class F>
double cached(const CacheKey& key, const F& compute) {
  {
    std::lock_guard<std::mutex> lock(g_cache_mutex);
    auto it = cache().find(key);
    if (it != cache().end()) return it->second;
  }
  const double value = compute();
  std::lock_guard<std::mutex> lock(g_cache_mutex);
  cache().emplace(key, value);
  return value;
}

void validate_options(const CfarOptions& o) {
  auto nonneg = [](int v, const char* name) {
    if (v < 0) throw Error(std::string("CFAR: ") + name + " must be >= 0, got " + std::to_string(v));
  };
  nonneg(o.guard_range, "guard_range");
  nonneg(o.guard_doppler, "guard_doppler");
  nonneg(o.train_range, "train_range");
  nonneg(o.train_doppler, "train_doppler");
  if (o.train_range == 0 && o.train_doppler == 0)
    throw Error("CFAR: no training cells (train_range and train_doppler are both 0)");
  if (!(o.pfa > 0.0 && o.pfa < 1.0)) throw Error("CFAR: pfa must lie in (0, 1), got " + std::to_string(o.pfa));
  if (o.kind == CfarKind::OrderedStatistic && !(o.os_rank_fraction > 0.0 && o.os_rank_fraction <= 1.0))
    throw Error("CFAR: os_rank_fraction must lie in (0, 1], got " + std::to_string(o.os_rank_fraction));
  if (o.looks < 1) throw Error("CFAR: looks must be >= 1, got " + std::to_string(o.looks));
}

}  // namespace

CfarKind parse_cfar(const std::string& name) {
  if (name == "ca") return CfarKind::CellAveraging;
  if (name == "os") return CfarKind::OrderedStatistic;
  throw Error("unknown CFAR kind '" + name + "' (expected 'ca' or 'os')");
}

std::string cfar_name(CfarKind kind) { return kind == CfarKind::CellAveraging ? "ca" : "os"; }

double regularized_incomplete_beta(double a, double b, double x) {
  if (!(a > 0.0) || !(b > 0.0) || !std::isfinite(a) || !std::isfinite(b))
    throw Error("incomplete beta: a and b must be finite and > 0");
  if (!(x >= 0.0 && x <= 1.0)) throw Error("incomplete beta: x must lie in [0, 1], got " + std::to_string(x));
  if (x == 0.0 || x == 1.0) return x;
  const double log_front = a * std::log(x) + b * std::log1p(-x) -
                           (log_gamma(a) + log_gamma(b) - log_gamma(a + b));
  if (x < (a + 1.0) / (a + b + 2.0)) return std::exp(log_front) * beta_continued_fraction(a, b, x) / a;
  // Symmetry I_x(a, b) = 1 - I_{1-x}(b, a) keeps the continued fraction in its fast region.
  return 1.0 - std::exp(log_front) * beta_continued_fraction(b, a, 1.0 - x) / b;
}

double regularized_upper_gamma(int n, double x) {
  if (n < 1) throw Error("upper incomplete gamma: n must be >= 1, got " + std::to_string(n));
  if (!(x >= 0.0)) throw Error("upper incomplete gamma: x must be >= 0, got " + std::to_string(x));
  if (std::isinf(x)) return 0.0;
  return std::exp(gamma_tails(n, x).log_q);
}

int cfar_os_rank(int training_cells, double os_rank_fraction) {
  const long k = std::lround(os_rank_fraction * training_cells);
  return static_cast<int>(std::clamp<long>(k, 1, std::max(1, training_cells)));
}

double cfar_false_alarm_probability(CfarKind kind, int training_cells, int os_rank, int looks, double alpha) {
  check_design(kind, training_cells, os_rank, looks);
  if (!(alpha >= 0.0)) throw Error("CFAR: threshold factor must be >= 0, got " + std::to_string(alpha));
  const int N = training_cells, L = looks;
  if (kind == CfarKind::CellAveraging)
    return regularized_incomplete_beta(static_cast<double>(N) * L, L, 1.0 / (1.0 + alpha / N));
  if (L == 1) {
    double log_p = 0.0;
    for (int i = 0; i < os_rank; ++i) log_p += std::log((N - i) / (N - i + alpha));
    return std::exp(log_p);
  }
  return os_pfa_numeric(order_statistic_quadrature(N, os_rank, L), L, alpha);
}

double cfar_threshold_factor(CfarKind kind, int training_cells, int os_rank, int looks, double pfa) {
  check_design(kind, training_cells, os_rank, looks);
  if (!(pfa > 0.0 && pfa < 1.0)) throw Error("CFAR: pfa must lie in (0, 1), got " + std::to_string(pfa));
  const int N = training_cells, L = looks;
  const int k = kind == CfarKind::OrderedStatistic ? os_rank : 0;
  return cached(CacheKey{0, static_cast<int>(kind), N, k, L, pfa}, [&] {
    if (kind == CfarKind::CellAveraging && L == 1) return N * (std::pow(pfa, -1.0 / N) - 1.0);  // closed form
    if (kind == CfarKind::OrderedStatistic && L > 1) {
      const OrderStatisticQuadrature q = order_statistic_quadrature(N, k, L);
      return solve_decreasing([&](double a) { return os_pfa_numeric(q, L, a); }, pfa);
    }
    return solve_decreasing([&](double a) { return cfar_false_alarm_probability(kind, N, k, L, a); }, pfa);
  });
}

double cfar_os_noise_scale(int training_cells, int os_rank, int looks) {
  check_design(CfarKind::OrderedStatistic, training_cells, os_rank, looks);
  const int N = training_cells, k = os_rank, L = looks;
  return cached(CacheKey{1, 1, N, k, L, 0.0}, [&] {
    if (L == 1) {  // E[k-th smallest of N unit exponentials] = sum_{i<k} 1 / (N - i)
      double s = 0.0;
      for (int i = 0; i < k; ++i) s += 1.0 / (N - i);
      return s;
    }
    const OrderStatisticQuadrature q = order_statistic_quadrature(N, k, L);
    double mean = 0.0;
    for (std::size_t i = 0; i < q.y.size(); ++i) mean += q.w[i] * q.y[i];
    return mean / L;
  });
}

Array2<float> range_doppler_power(const RangeDopplerCube& rd, int threads) {
  if (rd.empty()) throw Error("range-Doppler power: the cube is empty");
  const std::size_t C = rd.dim(0), R = rd.dim(1), D = rd.dim(2);
  Array2<float> out(R, D, 0.0f);
  parallel_for(R, threads, [&](std::size_t r0, std::size_t r1) {
    for (std::size_t r = r0; r < r1; ++r) {
      float* dst = out.row(r);
      for (std::size_t ch = 0; ch < C; ++ch) {
        const cfloat* src = rd.row(ch, r);
        for (std::size_t d = 0; d < D; ++d) dst[d] += std::norm(src[d]);
      }
    }
  });
  return out;
}

namespace {

// The window geometry of a CFAR run (cells around the cell under test, per axis).
struct CfarWindow {
  int R = 0, D = 0;                      // map size
  int wr = 0, wd = 0;                    // half-extent of the outer window (guard + training), range and Doppler
  int outer_width = 0, guard_width = 0;  // Doppler widths of the outer and guard windows
};

CfarWindow cfar_window(const Array2<float>& power, const CfarOptions& o) {
  CfarWindow w;
  w.R = static_cast<int>(power.rows()), w.D = static_cast<int>(power.cols());
  if (w.R == 0 || w.D == 0) throw Error("CFAR: the power map is empty");
  w.wr = o.guard_range + o.train_range, w.wd = o.guard_doppler + o.train_doppler;
  w.outer_width = 2 * w.wd + 1, w.guard_width = 2 * o.guard_doppler + 1;
  if (w.outer_width > w.D)
    throw Error("CFAR: the Doppler window (2 * (guard_doppler + train_doppler) + 1 = " + std::to_string(w.outer_width) +
                " cells) is wider than the map's " + std::to_string(w.D) + " Doppler bins");
  for (std::size_t r = 0; r < power.rows(); ++r) {
    const float* row = power.row(r);
    for (std::size_t d = 0; d < power.cols(); ++d)
      if (!std::isfinite(row[d]) || row[d] < 0.0f)
        throw Error("CFAR: power map value " + std::to_string(row[d]) + " at " + cell_text(r, d) +
                    " is not finite and non-negative");
  }
  return w;
}

// Per range bin: training-cell count, OS rank, threshold factor and OS noise scale (they vary only near the
// range edges).
struct CfarDesign {
  std::vector<int> n_train, rank;
  std::vector<double> alpha, os_scale;
};

// The distinct counts are solved in parallel: OS factors for L > 1 take milliseconds each on first use.
CfarDesign cfar_design(const CfarWindow& w, const CfarOptions& o) {
  CfarDesign g;
  g.n_train.resize(w.R), g.rank.resize(w.R);
  std::vector<int> distinct;
  for (int r = 0; r < w.R; ++r) {
    const int outer_rows = std::min(w.R - 1, r + w.wr) - std::max(0, r - w.wr) + 1;
    const int guard_rows = std::min(w.R - 1, r + o.guard_range) - std::max(0, r - o.guard_range) + 1;
    g.n_train[r] = outer_rows * w.outer_width - guard_rows * w.guard_width;
    if (g.n_train[r] <= 0)
      throw Error("CFAR: range bin " + std::to_string(r) + " has no training cells (map has " + std::to_string(w.R) +
                  " range bins; raise train_doppler or train_range)");
    g.rank[r] = o.kind == CfarKind::OrderedStatistic ? cfar_os_rank(g.n_train[r], o.os_rank_fraction) : 0;
    if (std::find(distinct.begin(), distinct.end(), g.n_train[r]) == distinct.end()) distinct.push_back(g.n_train[r]);
  }
  std::vector<double> distinct_alpha(distinct.size()), distinct_scale(distinct.size(), 1.0);
  parallel_for(distinct.size(), o.threads, [&](std::size_t i0, std::size_t i1) {
    for (std::size_t i = i0; i < i1; ++i) {
      const int N = distinct[i];
      const int k = o.kind == CfarKind::OrderedStatistic ? cfar_os_rank(N, o.os_rank_fraction) : 0;
      distinct_alpha[i] = cfar_threshold_factor(o.kind, N, k, o.looks, o.pfa);
      if (o.kind == CfarKind::OrderedStatistic) distinct_scale[i] = cfar_os_noise_scale(N, k, o.looks);
    }
  });
  g.alpha.resize(w.R), g.os_scale.resize(w.R);
  for (int r = 0; r < w.R; ++r) {
    const std::size_t i = static_cast<std::size_t>(std::find(distinct.begin(), distinct.end(), g.n_train[r]) - distinct.begin());
    g.alpha[r] = distinct_alpha[i];
    g.os_scale[r] = distinct_scale[i];
  }
  return g;
}

// Cell averaging by a summed-area table: circular Doppler box sums per row, then prefix sums down the range
// axis, in double (a window sum is a difference of two column prefixes: rounding stays ~1e-16 of the
// column's total power, far below the noise for any float map). The work is a few operations per cell, so
// maps below kCaCellsPerThread cells per thread do not start threads.
void cell_averaging_thresholds(const Array2<float>& power, const CfarOptions& o, const CfarWindow& w,
                               const CfarDesign& g, CfarResult& res) {
  const int R = w.R, D = w.D, wr = w.wr, wd = w.wd;
  const std::size_t Ds = power.cols();
  const std::size_t useful = std::max<std::size_t>(1, power.size() / kCaCellsPerThread);
  const int ca_threads = static_cast<int>(std::min<std::size_t>(
      useful, static_cast<std::size_t>(o.threads > 0 ? o.threads : default_thread_count())));
  Array2<double> prefix_outer(power.rows() + 1, Ds, 0.0), prefix_guard(power.rows() + 1, Ds, 0.0);
  parallel_for(power.rows(), ca_threads, [&](std::size_t r0, std::size_t r1) {
    std::vector<double> ext(Ds + 2 * static_cast<std::size_t>(wd) + 1);
    for (std::size_t r = r0; r < r1; ++r) {
      const float* row = power.row(r);
      ext[0] = 0.0;
      for (int e = 0; e < D + 2 * wd; ++e) ext[e + 1] = ext[e] + row[((e - wd) % D + D) % D];
      double* out_o = prefix_outer.row(r + 1);
      double* out_g = prefix_guard.row(r + 1);
      for (int d = 0; d < D; ++d) {
        out_o[d] = ext[d + 2 * wd + 1] - ext[d];
        out_g[d] = ext[d + wd + o.guard_doppler + 1] - ext[d + wd - o.guard_doppler];
      }
    }
  });
  for (std::size_t r = 1; r <= power.rows(); ++r) {
    const double* prev_o = prefix_outer.row(r - 1);
    const double* prev_g = prefix_guard.row(r - 1);
    double* cur_o = prefix_outer.row(r);
    double* cur_g = prefix_guard.row(r);
    for (std::size_t d = 0; d < Ds; ++d) cur_o[d] += prev_o[d], cur_g[d] += prev_g[d];
  }
  parallel_for(power.rows(), ca_threads, [&](std::size_t r0, std::size_t r1) {
    for (std::size_t r = r0; r < r1; ++r) {
      const int ri = static_cast<int>(r);
      const std::size_t o0 = static_cast<std::size_t>(std::max(0, ri - wr));
      const std::size_t o1 = static_cast<std::size_t>(std::min(R - 1, ri + wr)) + 1;
      const std::size_t g0 = static_cast<std::size_t>(std::max(0, ri - o.guard_range));
      const std::size_t g1 = static_cast<std::size_t>(std::min(R - 1, ri + o.guard_range)) + 1;
      const double inv_n = 1.0 / g.n_train[r];
      for (std::size_t d = 0; d < Ds; ++d) {
        const double outer = prefix_outer(o1, d) - prefix_outer(o0, d);
        const double guard = prefix_guard(g1, d) - prefix_guard(g0, d);
        const double mean = std::max(0.0, (outer - guard) * inv_n);  // rounding can dip below zero
        res.noise(r, d) = static_cast<float>(mean);
        res.threshold(r, d) = static_cast<float>(g.alpha[r] * mean);
      }
    }
  });
}

// Ordered statistic: copy the training cells of each CUT into a reused buffer (contiguous runs of a
// Doppler-padded copy of the map, so the wrap costs nothing) and partially sort it.
void ordered_statistic_thresholds(const Array2<float>& power, const CfarOptions& o, const CfarWindow& w,
                                  const CfarDesign& g, CfarResult& res) {
  const int R = w.R, wr = w.wr;
  const std::size_t Ds = power.cols();
  const std::size_t pad = static_cast<std::size_t>(w.wd), W = Ds + 2 * pad;
  Array2<float> padded(power.rows(), W);
  for (std::size_t r = 0; r < power.rows(); ++r)
    for (std::size_t e = 0; e < W; ++e) padded(r, e) = power(r, (e + Ds - pad) % Ds);  // pad < Ds: the window fits the map
  const std::size_t side = static_cast<std::size_t>(o.train_doppler);
  const std::size_t full = static_cast<std::size_t>(w.outer_width);
  const std::size_t skip = static_cast<std::size_t>(w.guard_width);
  parallel_for(power.rows(), o.threads, [&](std::size_t r0, std::size_t r1) {
    std::vector<float> buffer(static_cast<std::size_t>(*std::max_element(g.n_train.begin(), g.n_train.end())));
    for (std::size_t r = r0; r < r1; ++r) {
      const int ri = static_cast<int>(r);
      const int first = std::max(0, ri - wr), last = std::min(R - 1, ri + wr);
      const auto kth = buffer.begin() + (g.rank[r] - 1);
      const auto end = buffer.begin() + g.n_train[r];
      for (std::size_t d = 0; d < Ds; ++d) {
        float* out = buffer.data();
        for (int tr = first; tr <= last; ++tr) {
          const float* window = padded.row(static_cast<std::size_t>(tr)) + d;  // padded column d = offset -wd
          if (std::abs(tr - ri) > o.guard_range) {
            out = std::copy(window, window + full, out);
          } else {
            out = std::copy(window, window + side, out);
            out = std::copy(window + side + skip, window + full, out);
          }
        }
        std::nth_element(buffer.begin(), kth, end);
        const double stat = *kth;
        res.noise(r, d) = static_cast<float>(stat / g.os_scale[r]);
        res.threshold(r, d) = static_cast<float>(g.alpha[r] * stat);
      }
    }
  });
}

}  // namespace

CfarResult cfar_2d(const Array2<float>& power, const CfarOptions& o) {
  validate_options(o);
  const CfarWindow w = cfar_window(power, o);
  const CfarDesign g = cfar_design(w, o);
  CfarResult res;
  res.detected = Array2<std::uint8_t>(power.rows(), power.cols(), 0);
  res.threshold = Array2<float>(power.rows(), power.cols(), 0.0f);
  res.noise = Array2<float>(power.rows(), power.cols(), 0.0f);
  if (o.kind == CfarKind::CellAveraging) cell_averaging_thresholds(power, o, w, g, res);
  else ordered_statistic_thresholds(power, o, w, g, res);
  for (std::size_t i = 0; i < power.size(); ++i) {
    const bool hit = power.data()[i] > res.threshold.data()[i];
    res.detected.data()[i] = hit ? 1 : 0;
    res.count += hit ? 1 : 0;
  }
  return res;
}

}  // namespace r2s2
