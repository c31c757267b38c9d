#include "r2s2/core/cfar.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "r2s2/core/error.h"

namespace r2s2 {
namespace {

// Closed forms and the library agree to rounding; bisection stops at 1e-13 relative.
constexpr double kMathTolerance = 1e-9;  // relative
// SAT sums (double prefix sums of float cells) against direct float-by-float sums of the same cells.
constexpr double kBruteForceTolerance = 1e-5;  // relative to the noise level
// Statistical margin on false-alarm counts: 4 standard deviations (a seeded test, so this is about a
// 6e-5 chance that a correct CFAR would be flagged were the seed changed).
constexpr double kSigmas = 4.0;
// The correlation allowance is a first-order (delta-method) estimate; doubling it covers the higher orders.
constexpr double kCorrelationSafety = 2.0;
// sqrt(N L) times the relative std of one noise estimate: 1 for CA, 1.25 for OS at q = 0.75 and L = 1
// (q (1 - q) / (x_q f(x_q))^2 = 1.56), less for more looks.
constexpr double kNoiseRelStdBound = 1.5;
// Negative-binomial sum against the incomplete beta: the bisection leaves 1e-13 in alpha, which moves Pfa by
// about (elasticity ~ 10-30) times that; lgamma of arguments near 2000 costs another few 1e-13 per term.
constexpr double kSeriesTolerance = 1e-7;  // relative

// Q(L, x) = e^-x sum_{j<L} x^j / j!: the chance that a sum of L unit exponentials exceeds x.
double upper_gamma_sum(int L, double x) {
  double term = std::exp(-x), sum = 0.0;
  for (int j = 0; j < L; ++j) {
    sum += term;
    term *= x / (j + 1);
  }
  return sum;
}
double gamma_density(int L, double x) { return std::exp((L - 1) * std::log(x) - x - std::lgamma(static_cast<double>(L))); }

// x with Q(L, x) = 1 - q (bisection on the finite sum).
double gamma_quantile(int L, double q) {
  double lo = 0.0, hi = 10.0 * L + 50.0;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (1.0 - upper_gamma_sum(L, mid) < q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Map of (R, D) cells, each the sum of L unit-mean exponentials.
Array2<float> exponential_noise(std::size_t R, std::size_t D, int L, std::mt19937_64& rng) {
  std::exponential_distribution<double> e(1.0);
  Array2<float> map(R, D);
  for (std::size_t i = 0; i < map.size(); ++i) {
    double s = 0.0;
    for (int l = 0; l < L; ++l) s += e(rng);
    map.data()[i] = static_cast<float>(s);
  }
  return map;
}

TEST(Cfar, ParsesKinds) {
  EXPECT_EQ(parse_cfar("ca"), CfarKind::CellAveraging);
  EXPECT_EQ(parse_cfar("os"), CfarKind::OrderedStatistic);
  EXPECT_EQ(cfar_name(parse_cfar("os")), "os");
  EXPECT_THROW(parse_cfar("CA-CFAR"), Error);
  EXPECT_THROW(parse_cfar(""), Error);
}

TEST(Cfar, IncompleteBetaMatchesClosedForms) {
  for (double x : {0.01, 0.3, 0.5, 0.77, 0.999}) {
    for (double a : {0.5, 1.0, 3.0, 40.0}) {
      EXPECT_NEAR(regularized_incomplete_beta(a, 1.0, x), std::pow(x, a), kMathTolerance * std::pow(x, a)) << a << " " << x;
      EXPECT_NEAR(regularized_incomplete_beta(1.0, a, x), 1.0 - std::pow(1.0 - x, a), kMathTolerance) << a << " " << x;
      // Symmetry I_x(a, b) = 1 - I_{1-x}(b, a).
      EXPECT_NEAR(regularized_incomplete_beta(a, 2.5, x) + regularized_incomplete_beta(2.5, a, 1.0 - x), 1.0, kMathTolerance);
    }
  }
  for (double a : {0.5, 2.0, 17.0, 500.0}) EXPECT_NEAR(regularized_incomplete_beta(a, a, 0.5), 0.5, kMathTolerance);
  EXPECT_THROW(regularized_incomplete_beta(0.0, 1.0, 0.5), Error);
  EXPECT_THROW(regularized_incomplete_beta(1.0, 1.0, 1.5), Error);
}

TEST(Cfar, UpperGammaMatchesFiniteSum) {
  for (int n : {1, 2, 5, 16, 64})
    for (double x : {0.1, 1.0, 4.0, 15.0, 40.0, 90.0}) {
      const double want = upper_gamma_sum(n, x);
      EXPECT_NEAR(regularized_upper_gamma(n, x), want, kMathTolerance * want) << n << " " << x;
    }
  EXPECT_DOUBLE_EQ(regularized_upper_gamma(3, 0.0), 1.0);
}

TEST(Cfar, CellAveragingOneLookMatchesClosedForm) {
  for (int N : {4, 24, 248})
    for (double pfa : {1e-2, 1e-4, 1e-7}) {
      const double alpha = N * (std::pow(pfa, -1.0 / N) - 1.0);
      // The incomplete-beta route (used for every L) reproduces the closed form at L = 1 ...
      EXPECT_NEAR(cfar_false_alarm_probability(CfarKind::CellAveraging, N, 0, 1, alpha), pfa, kMathTolerance * pfa);
      // ... and the solved factor is the closed form.
      EXPECT_NEAR(cfar_threshold_factor(CfarKind::CellAveraging, N, 0, 1, pfa), alpha, kMathTolerance * alpha);
    }
}

TEST(Cfar, CellAveragingSeveralLooksMatchesNegativeBinomialSum) {
  // X ~ Gamma(L), Y ~ Gamma(M = N L): P(X > t Y) = E[Q(L, tY)] = sum_{j<L} C(M+j-1, j) t^j / (1+t)^(M+j).
  for (int L : {2, 4, 16})
    for (int N : {8, 120}) {
      const int M = N * L;
      for (double pfa : {1e-3, 1e-6}) {
        const double alpha = cfar_threshold_factor(CfarKind::CellAveraging, N, 0, L, pfa);
        const double t = alpha / N;
        double sum = 0.0;
        for (int j = 0; j < L; ++j)
          sum += std::exp(std::lgamma(M + j + 0.0) - std::lgamma(j + 1.0) - std::lgamma(M + 0.0) + j * std::log(t) -
                          (M + j) * std::log1p(t));
        EXPECT_NEAR(sum, pfa, kSeriesTolerance * pfa) << "L " << L << " N " << N;
      }
    }
}

TEST(Cfar, OrderedStatisticOneLookMatchesProductFormula) {
  for (int N : {16, 248})
    for (double fraction : {0.5, 0.75, 1.0})
      for (double pfa : {1e-3, 1e-6}) {
        const int k = cfar_os_rank(N, fraction);
        const double alpha = cfar_threshold_factor(CfarKind::OrderedStatistic, N, k, 1, pfa);
        double prod = 1.0, harmonic = 0.0;
        for (int i = 0; i < k; ++i) prod *= (N - i) / (N - i + alpha), harmonic += 1.0 / (N - i);
        EXPECT_NEAR(prod, pfa, kMathTolerance * pfa);
        EXPECT_NEAR(cfar_os_noise_scale(N, k, 1), harmonic, kMathTolerance * harmonic);
      }
  EXPECT_EQ(cfar_os_rank(248, 0.75), 186);
  EXPECT_EQ(cfar_os_rank(10, 0.01), 1);
}

TEST(Cfar, OrderedStatisticQuadratureMatchesMonteCarlo) {
  // The L > 1 quadrature must be monotone, reach the design value, and agree with a Monte-Carlo draw of the
  // order statistic: E[Q(L, alpha Y_(k))] estimated from 4e4 draws of N = 24 Gamma(L) cells.
  constexpr int kDraws = 40000;
  constexpr double kMonteCarloSigmas = 5.0;  // standard errors of the Monte-Carlo means (seeded draw)
  const int N = 24, L = 4, k = cfar_os_rank(N, 0.75);
  const double pfa = 1e-2;
  const double alpha = cfar_threshold_factor(CfarKind::OrderedStatistic, N, k, L, pfa);
  EXPECT_NEAR(cfar_false_alarm_probability(CfarKind::OrderedStatistic, N, k, L, alpha), pfa, kMathTolerance);
  EXPECT_GT(cfar_false_alarm_probability(CfarKind::OrderedStatistic, N, k, L, 0.9 * alpha), pfa);
  std::mt19937_64 rng(7);
  std::gamma_distribution<double> g(L, 1.0);
  std::vector<double> cells(N), p(kDraws);
  double mean_stat = 0.0;
  for (int i = 0; i < kDraws; ++i) {
    for (double& c : cells) c = g(rng);
    std::nth_element(cells.begin(), cells.begin() + (k - 1), cells.end());
    p[i] = upper_gamma_sum(L, alpha * cells[k - 1]);
    mean_stat += cells[k - 1] / kDraws;
  }
  double mean = 0.0, var = 0.0;
  for (double v : p) mean += v / kDraws;
  for (double v : p) var += (v - mean) * (v - mean) / (kDraws - 1);
  EXPECT_NEAR(mean, pfa, kMonteCarloSigmas * std::sqrt(var / kDraws));
  // Order statistic mean: one draw of Y_(k) / L has a std of about sqrt(q (1 - q) / N) / (L f(x_q)) = 0.16 here.
  constexpr double kOrderStatisticStdBound = 0.25;
  EXPECT_NEAR(mean_stat / L, cfar_os_noise_scale(N, k, L),
              kMonteCarloSigmas * kOrderStatisticStdBound / std::sqrt(static_cast<double>(kDraws)));
}

// Counts false alarms of cfar_2d on seeded Gamma(L) noise and checks them against n * Pfa.
//
// Tolerance: the count C = sum_i I_i over n cells has mean n p exactly (every cell has the design Pfa,
// edges included). Were the cells' decisions independent, Var C = n p (1 - p). They are not: cells whose
// windows overlap share training cells, so their conditional false-alarm chances p_i move together. With
// K = (2 W_r - 1)(2 W_d - 1) CUT positions whose window overlaps a given one (W = full window widths),
// Cov(I_i, I_j) <= Var(p_i) and Var C <= n p (1 + kappa) with kappa = (K - 1) Var(p_i) / p. To first order,
// p_i = p exp(s z) with z standard normal and s^2 = (d ln Q(L, t) / d ln t)^2 Var(ln Z) at the threshold t
// and noise statistic Z, giving Var(p_i) = p^2 s^2: CA has Var(ln Z) = 1 / (N L); OS (k-th of N with
// q = k / (N + 1) and quantile x_q) has Var(ln Z) = q (1 - q) / (N (x_q f(x_q))^2).
void check_false_alarm_rate(CfarKind kind, int looks, std::size_t R, std::size_t D, int maps, unsigned seed,
                            const CfarOptions& base) {
  CfarOptions o = base;
  o.kind = kind;
  o.looks = looks;
  std::mt19937_64 rng(seed);
  std::size_t count = 0, cells = 0;
  double noise_sum = 0.0;
  for (int m = 0; m < maps; ++m) {
    const Array2<float> map = exponential_noise(R, D, looks, rng);
    const CfarResult res = cfar_2d(map, o);
    std::size_t recount = 0;
    for (std::size_t i = 0; i < map.size(); ++i) {
      recount += res.detected.data()[i];
      noise_sum += res.noise.data()[i];
      ASSERT_EQ(res.detected.data()[i] != 0, map.data()[i] > res.threshold.data()[i]);
    }
    ASSERT_EQ(recount, res.count);
    count += res.count;
    cells += map.size();
  }
  // The fewest training cells of any row (edge rows have fewer) gives the largest threshold spread.
  int N = std::numeric_limits<int>::max();
  for (int r = 0; r < static_cast<int>(R); ++r) {
    const int last = static_cast<int>(R) - 1;
    const int outer = std::min(last, r + o.guard_range + o.train_range) - std::max(0, r - o.guard_range - o.train_range) + 1;
    const int guard = std::min(last, r + o.guard_range) - std::max(0, r - o.guard_range) + 1;
    N = std::min(N, outer * (2 * (o.guard_doppler + o.train_doppler) + 1) - guard * (2 * o.guard_doppler + 1));
  }
  const int Wr = 2 * (o.guard_range + o.train_range) + 1, Wd = 2 * (o.guard_doppler + o.train_doppler) + 1;
  const double K = static_cast<double>(std::min<std::size_t>(2 * Wr - 1, 2 * R - 1) * std::min<std::size_t>(2 * Wd - 1, D));
  const double p = o.pfa;
  double var_log_z = 0.0, t = 0.0;
  if (kind == CfarKind::CellAveraging) {
    var_log_z = 1.0 / (N * looks);
    t = cfar_threshold_factor(kind, N, 0, looks, p) * looks;
  } else {
    const int k = cfar_os_rank(N, o.os_rank_fraction);
    const double q = k / (N + 1.0), xq = gamma_quantile(looks, q);
    var_log_z = q * (1 - q) / (N * std::pow(xq * gamma_density(looks, xq), 2));
    t = cfar_threshold_factor(kind, N, k, looks, p) * xq;
  }
  const double elasticity = t * gamma_density(looks, t) / upper_gamma_sum(looks, t);
  const double kappa = kCorrelationSafety * (K - 1) * p * elasticity * elasticity * var_log_z;
  const double expected = static_cast<double>(cells) * p;
  const double tolerance = kSigmas * std::sqrt(expected * (1 - p) * (1 + kappa));
  EXPECT_NEAR(static_cast<double>(count), expected, tolerance)
      << cfar_name(kind) << " L=" << looks << " (" << R << " x " << D << "), kappa " << kappa;
  // The noise estimate is unbiased: its mean over the maps is L (unit-mean looks). Each estimate has a
  // relative std below 1.5 / sqrt(N L), and at most K of them share any one cell.
  const double noise_tolerance = kSigmas * kNoiseRelStdBound / std::sqrt(static_cast<double>(N) * looks) * std::sqrt(K / static_cast<double>(cells)) * looks;
  EXPECT_NEAR(noise_sum / static_cast<double>(cells), looks, noise_tolerance) << cfar_name(kind) << " L=" << looks;
  std::printf("[ measure  ] %s L=%d %zux%zu: %zu false alarms, expected %.1f +- %.1f (kappa %.3f)\n",
              cfar_name(kind).c_str(), looks, R, D, count, expected, tolerance, kappa);
}

TEST(Cfar, FalseAlarmRateMatchesDesign) {
  CfarOptions o;  // default window: guard 2/2, training 8/4, N = 248 inside
  o.pfa = 1e-3;
  for (CfarKind kind : {CfarKind::CellAveraging, CfarKind::OrderedStatistic})
    for (int looks : {1, 4}) check_false_alarm_rate(kind, looks, 256, 64, 40, 11u + static_cast<unsigned>(looks), o);
}

TEST(Cfar, FalseAlarmRateHoldsWhereRangeTrainingIsTruncated) {
  // 12 range bins with a 19-bin range window: every row loses training cells to the edges (28 to 33 of the
  // 54 a full window holds), which moves the factor by 6 %: using the full-window factor would fail here.
  CfarOptions o;
  o.guard_range = 1, o.train_range = 8, o.guard_doppler = 0, o.train_doppler = 1;
  o.pfa = 1e-3;
  for (CfarKind kind : {CfarKind::CellAveraging, CfarKind::OrderedStatistic})
    for (int looks : {1, 3}) check_false_alarm_rate(kind, looks, 12, 2048, 16, 21u + static_cast<unsigned>(looks), o);
}

// Direct evaluation of every CUT's training cells.
void brute_force(const Array2<float>& map, const CfarOptions& o, std::size_t r, std::size_t d, std::vector<float>& cells) {
  cells.clear();
  const int R = static_cast<int>(map.rows()), D = static_cast<int>(map.cols());
  const int wr = o.guard_range + o.train_range, wd = o.guard_doppler + o.train_doppler;
  for (int dr = -wr; dr <= wr; ++dr)
    for (int dd = -wd; dd <= wd; ++dd) {
      if (std::abs(dr) <= o.guard_range && std::abs(dd) <= o.guard_doppler) continue;
      const int rr = static_cast<int>(r) + dr;
      if (rr < 0 || rr >= R) continue;
      cells.push_back(map(static_cast<std::size_t>(rr), static_cast<std::size_t>(((static_cast<int>(d) + dd) % D + D) % D)));
    }
}

TEST(Cfar, ThresholdsMatchBruteForceEverywhere) {
  std::mt19937_64 rng(3);
  const Array2<float> map = exponential_noise(30, 20, 2, rng);
  CfarOptions o;
  o.guard_range = 1, o.guard_doppler = 2, o.train_range = 5, o.train_doppler = 3;
  o.looks = 2;
  std::vector<float> cells;
  for (CfarKind kind : {CfarKind::CellAveraging, CfarKind::OrderedStatistic}) {
    o.kind = kind;
    const CfarResult res = cfar_2d(map, o);
    for (std::size_t r = 0; r < map.rows(); ++r)
      for (std::size_t d = 0; d < map.cols(); ++d) {
        brute_force(map, o, r, d, cells);
        const int N = static_cast<int>(cells.size());
        double stat = 0.0, noise = 0.0;
        if (kind == CfarKind::CellAveraging) {
          for (float c : cells) stat += c;
          stat /= N;
          noise = stat;
          stat *= cfar_threshold_factor(kind, N, 0, o.looks, o.pfa);
        } else {
          const int k = cfar_os_rank(N, o.os_rank_fraction);
          std::sort(cells.begin(), cells.end());
          noise = cells[k - 1] / cfar_os_noise_scale(N, k, o.looks);
          stat = cells[k - 1] * cfar_threshold_factor(kind, N, k, o.looks, o.pfa);
        }
        EXPECT_NEAR(res.threshold(r, d), stat, kBruteForceTolerance * stat) << r << " " << d;
        EXPECT_NEAR(res.noise(r, d), noise, kBruteForceTolerance * noise) << r << " " << d;
      }
  }
}

TEST(Cfar, ResultsDoNotDependOnThreadCount) {
  std::mt19937_64 rng(5);
  const Array2<float> map = exponential_noise(100, 32, 1, rng);
  for (CfarKind kind : {CfarKind::CellAveraging, CfarKind::OrderedStatistic}) {
    CfarOptions o;
    o.kind = kind;
    o.pfa = 1e-2;
    o.threads = 1;
    const CfarResult one = cfar_2d(map, o);
    o.threads = 3;
    const CfarResult three = cfar_2d(map, o);
    EXPECT_EQ(one.count, three.count);
    for (std::size_t i = 0; i < map.size(); ++i) {
      ASSERT_EQ(one.threshold.data()[i], three.threshold.data()[i]);
      ASSERT_EQ(one.detected.data()[i], three.detected.data()[i]);
    }
  }
}

TEST(Cfar, DetectsABrightCellAgainstNoise) {
  std::mt19937_64 rng(9);
  Array2<float> map = exponential_noise(64, 32, 1, rng);
  map(40, 3) = 1e4f;  // 40 dB above the unit noise mean; Doppler bin 3 puts the wrap inside its window
  for (CfarKind kind : {CfarKind::CellAveraging, CfarKind::OrderedStatistic}) {
    CfarOptions o;
    o.kind = kind;
    o.pfa = 1e-6;
    const CfarResult res = cfar_2d(map, o);
    EXPECT_EQ(res.detected(40, 3), 1);
    // 248 unit exponentials: relative std 0.064 (CA) .. 0.08 (OS) of the estimate; 0.3 is about 4 sigma.
    constexpr double kNoiseEstimateTolerance = 0.3;
    EXPECT_NEAR(res.noise(40, 3), 1.0, kNoiseEstimateTolerance);
  }
}

TEST(RangeDopplerPower, SumsSquaredMagnitudesOverChannels) {
  RangeDopplerCube rd(3, 4, 5);
  for (std::size_t c = 0; c < 3; ++c)
    for (std::size_t r = 0; r < 4; ++r)
      for (std::size_t d = 0; d < 5; ++d) rd(c, r, d) = cfloat(static_cast<float>(c + 1), static_cast<float>(r) - static_cast<float>(d));
  const Array2<float> p = range_doppler_power(rd);
  ASSERT_EQ(p.rows(), 4u);
  ASSERT_EQ(p.cols(), 5u);
  for (std::size_t r = 0; r < 4; ++r)
    for (std::size_t d = 0; d < 5; ++d) {
      const double diff = static_cast<double>(r) - static_cast<double>(d);
      EXPECT_DOUBLE_EQ(p(r, d), 1 + 4 + 9 + 3 * diff * diff);
    }
  EXPECT_THROW(range_doppler_power(RangeDopplerCube()), Error);
}

TEST(Cfar, RejectsBadInput) {
  const Array2<float> map(32, 32, 1.0f);
  auto with = [](auto edit) {
    CfarOptions o;
    edit(o);
    return o;
  };
  for (double pfa : {0.0, 1.0, -0.1, 1.5, std::numeric_limits<double>::quiet_NaN()})
    EXPECT_THROW(cfar_2d(map, with([&](CfarOptions& o) { o.pfa = pfa; })), Error) << pfa;
  EXPECT_THROW(cfar_2d(map, with([](CfarOptions& o) { o.train_range = 0, o.train_doppler = 0; })), Error);
  EXPECT_THROW(cfar_2d(map, with([](CfarOptions& o) { o.guard_range = -1; })), Error);
  EXPECT_THROW(cfar_2d(map, with([](CfarOptions& o) { o.looks = 0; })), Error);
  for (double f : {0.0, 1.5})
    EXPECT_THROW(cfar_2d(map, with([&](CfarOptions& o) { o.kind = CfarKind::OrderedStatistic, o.os_rank_fraction = f; })),
                 Error);
  // Doppler window wider than the map.
  EXPECT_THROW(cfar_2d(Array2<float>(32, 12, 1.0f), CfarOptions{}), Error);
  // Range-only training on a map too short to hold any: no training cells in some row.
  EXPECT_THROW(cfar_2d(Array2<float>(5, 32, 1.0f), with([](CfarOptions& o) { o.train_doppler = 0; })), Error);
  EXPECT_THROW(cfar_2d(Array2<float>(), CfarOptions{}), Error);
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), -1.0f}) {
    Array2<float> m = map;
    m(7, 9) = bad;
    EXPECT_THROW(cfar_2d(m, CfarOptions{}), Error);
  }
  EXPECT_THROW(cfar_threshold_factor(CfarKind::OrderedStatistic, 10, 11, 1, 1e-3), Error);
  EXPECT_THROW(cfar_threshold_factor(CfarKind::CellAveraging, 0, 0, 1, 1e-3), Error);
}

}  // namespace
}  // namespace r2s2
