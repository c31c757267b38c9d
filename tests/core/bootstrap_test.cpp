#include "r2s2/core/bootstrap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "r2s2/core/error.h"

namespace r2s2 {
namespace {

constexpr double kExact = 1e-12;  // double rounding of short sums
constexpr double kZ975 = 1.959963984540054;  // standard normal 97.5 % quantile

std::vector<std::string> one_frame_per_group(std::size_t n) {
  std::vector<std::string> g;
  for (std::size_t i = 0; i < n; ++i) g.push_back("g" + std::to_string(i));
  return g;
}

std::vector<double> normal_sample(unsigned seed, std::size_t n, double mean = 0.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(mean, 1.0);
  std::vector<double> v(n);
  for (auto& x : v) x = g(rng);
  return v;
}

TEST(Bootstrap, ConstantGivesADegenerateInterval) {
  const std::vector<double> v(12, 2.5);
  const BootstrapInterval ci = bootstrap_mean(v, one_frame_per_group(12));
  EXPECT_EQ(ci.mean, 2.5);
  EXPECT_NEAR(ci.lo, 2.5, kExact);
  EXPECT_NEAR(ci.hi, 2.5, kExact);
}

// For large group counts the percentile interval approaches mean +- z s / sqrt(G), s the plug-in standard
// deviation of the group values. Tolerance 8 %: the Monte Carlo error of each endpoint from 2000 resamples is
// ~6 % of s / sqrt(G), about 2 % of the width, and the skew of a 25-value resampled mean adds a little more.
constexpr double kWidthTolerance = 0.08;

TEST(Bootstrap, WidthMatchesTheNormalApproximationAndShrinksAsOneOverSqrtGroups) {
  double width25 = 0, width100 = 0;
  for (std::size_t groups : {25u, 100u}) {
    const std::vector<double> v = normal_sample(static_cast<unsigned>(groups), groups, 3.0);
    double mean = 0, var = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(groups);
    for (double x : v) var += (x - mean) * (x - mean);
    const double s = std::sqrt(var / static_cast<double>(groups));
    const BootstrapInterval ci = bootstrap_mean(v, one_frame_per_group(groups));
    EXPECT_NEAR(ci.mean, mean, kExact);
    const double expected = 2 * kZ975 * s / std::sqrt(static_cast<double>(groups));
    EXPECT_NEAR((ci.hi - ci.lo) / expected, 1.0, kWidthTolerance) << groups;
    EXPECT_LT(ci.lo, mean);
    EXPECT_GT(ci.hi, mean);
    (groups == 25 ? width25 : width100) = (ci.hi - ci.lo) / s;
  }
  // Per unit spread, 4x the groups halves the width.
  EXPECT_NEAR(width25 / width100, 2.0, 2.0 * 2 * kWidthTolerance);
}

// Groups, not frames, are the resampling unit: five identical frames per group give exactly the interval of one
// frame per group (same seed, same draws), and treating the 50 frames as independent is narrower by ~sqrt 5.
TEST(Bootstrap, ResamplesWholeGroups) {
  const std::vector<double> values = normal_sample(4, 10);
  std::vector<double> repeated;
  std::vector<std::string> groups;
  for (std::size_t g = 0; g < 10; ++g)
    for (int k = 0; k < 5; ++k) {
      repeated.push_back(values[g]);
      groups.push_back("scene" + std::to_string(g));
    }
  const BootstrapInterval single = bootstrap_mean(values, one_frame_per_group(10));
  const BootstrapInterval grouped = bootstrap_mean(repeated, groups);
  EXPECT_NEAR(grouped.lo, single.lo, kExact);
  EXPECT_NEAR(grouped.hi, single.hi, kExact);
  const BootstrapInterval frames = bootstrap_mean(repeated, one_frame_per_group(50));
  // sqrt 5 = 2.24, within the Monte Carlo and small-sample (10 groups) spread of the ratio.
  EXPECT_GT((grouped.hi - grouped.lo) / (frames.hi - frames.lo), 1.6);
}

// Coverage on normal data: 400 data sets of 40 groups from N(0, 1). The percentile interval's coverage at 40
// values is about 94 % (the t correction it lacks); 400 trials spread by 1.1 %. Tolerance 4 %: three spreads
// beyond that bias.
constexpr double kCoverageTolerance = 0.04;

TEST(Bootstrap, CoversTheTrueMeanAtAboutTheNominalRate) {
  BootstrapOptions o;
  o.resamples = 1000;  // coverage needs the interval only to the percent: fewer resamples keep the test fast
  int covered = 0;
  const int trials = 400;
  for (int t = 0; t < trials; ++t) {
    o.seed = static_cast<std::uint64_t>(t) + 100;
    const BootstrapInterval ci =
        bootstrap_mean(normal_sample(static_cast<unsigned>(t), 40), one_frame_per_group(40), o);
    covered += (ci.lo <= 0.0 && 0.0 <= ci.hi) ? 1 : 0;
  }
  EXPECT_NEAR(static_cast<double>(covered) / trials, 0.95, kCoverageTolerance);
}

TEST(Bootstrap, SeededUndefinedValuesSkippedAndBadInputRejected) {
  const std::vector<double> v = normal_sample(7, 20);
  BootstrapOptions o;
  const BootstrapInterval a = bootstrap_mean(v, one_frame_per_group(20), o);
  const BootstrapInterval b = bootstrap_mean(v, one_frame_per_group(20), o);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  o.seed = 2;
  const BootstrapInterval c = bootstrap_mean(v, one_frame_per_group(20), o);
  EXPECT_NE(a.lo, c.lo);
  // NaN frames are left out: the interval of the defined values with the NaN frames' groups still drawn.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> holes = v;
  holes[3] = holes[11] = nan;
  const BootstrapInterval h = bootstrap_mean(holes, one_frame_per_group(20));
  double mean = 0;
  for (std::size_t i = 0; i < 20; ++i) mean += (i == 3 || i == 11) ? 0.0 : v[i];
  EXPECT_NEAR(h.mean, mean / 18, kExact);
  EXPECT_LT(h.lo, h.mean);
  EXPECT_GT(h.hi, h.mean);
  // One group (a single recording): no between-group spread to measure, so no interval.
  const BootstrapInterval single = bootstrap_mean(v, std::vector<std::string>(20, "recording"));
  EXPECT_NEAR(single.mean, a.mean, kExact);
  EXPECT_TRUE(std::isnan(single.lo) && std::isnan(single.hi));
  const BootstrapInterval none = bootstrap_mean(std::vector<double>(4, nan), one_frame_per_group(4));
  EXPECT_TRUE(std::isnan(none.mean) && std::isnan(none.lo) && std::isnan(none.hi));
  // Several series share the draws: a series and its copy shifted by 1 get intervals shifted by 1.
  std::vector<double> shifted = v;
  for (auto& x : shifted) x += 1.0;
  const auto both = bootstrap_mean(std::vector<std::vector<double>>{v, shifted}, one_frame_per_group(20));
  EXPECT_NEAR(both[1].lo - both[0].lo, 1.0, kExact);
  EXPECT_NEAR(both[1].hi - both[0].hi, 1.0, kExact);
  EXPECT_THROW(bootstrap_mean(std::vector<double>{}, {}), Error);
  EXPECT_THROW(bootstrap_mean(v, one_frame_per_group(19)), Error);
  const std::vector<double> infinite{1.0, std::numeric_limits<double>::infinity()};
  EXPECT_THROW(bootstrap_mean(infinite, one_frame_per_group(2)), Error);
  BootstrapOptions bad;
  bad.resamples = 0;
  EXPECT_THROW(bootstrap_mean(v, one_frame_per_group(20), bad), Error);
  bad = {};
  bad.confidence = 1.0;
  EXPECT_THROW(bootstrap_mean(v, one_frame_per_group(20), bad), Error);
}

}  // namespace
}  // namespace r2s2
