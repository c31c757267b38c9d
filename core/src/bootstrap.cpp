// Group bootstrap confidence intervals (bootstrap.h): scenes, not frames, are the resampled unit.
#include "r2s2/core/bootstrap.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "r2s2/core/error.h"

namespace r2s2 {

namespace {

// Linear interpolation between order statistics of sorted values (the usual "type 7" quantile).
double quantile_sorted(const std::vector<double>& sorted, double q) {
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  if (i + 1 >= sorted.size()) return sorted.back();
  const double t = pos - static_cast<double>(i);
  return sorted[i] + t * (sorted[i + 1] - sorted[i]);
}

}  // namespace

std::vector<BootstrapInterval> bootstrap_mean(const std::vector<std::vector<double>>& series,
                                              const std::vector<std::string>& groups,
                                              const BootstrapOptions& o) {
  if (o.resamples < 1) throw Error("bootstrap: resamples must be >= 1, got " + std::to_string(o.resamples));
  if (!(o.confidence > 0.0 && o.confidence < 1.0))
    throw Error("bootstrap: confidence must be in (0, 1), got " + std::to_string(o.confidence));
  const std::size_t frames = groups.size();
  if (frames == 0) throw Error("bootstrap: no frames");
  // Groups in order of first appearance, so the draws do not depend on how names sort.
  std::map<std::string, std::size_t> index;
  std::vector<std::size_t> group_of(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const auto it = index.emplace(groups[f], index.size()).first;
    group_of[f] = it->second;
  }
  const std::size_t G = index.size(), S = series.size();
  // Per group and series: sum and count of the defined values.
  std::vector<double> sum(G * S, 0.0), count(G * S, 0.0);
  for (std::size_t s = 0; s < S; ++s) {
    if (series[s].size() != frames)
      throw Error("bootstrap: series " + std::to_string(s) + " has " + std::to_string(series[s].size()) +
                  " values for " + std::to_string(frames) + " frames");
    for (std::size_t f = 0; f < frames; ++f) {
      const double v = series[s][f];
      if (std::isnan(v)) continue;
      if (!std::isfinite(v))
        throw Error("bootstrap: series " + std::to_string(s) + " holds an infinite value at frame " +
                    std::to_string(f));
      sum[group_of[f] * S + s] += v;
      count[group_of[f] * S + s] += 1.0;
    }
  }
  std::vector<BootstrapInterval> out(S);
  for (std::size_t s = 0; s < S; ++s) {
    double a = 0, n = 0;
    for (std::size_t g = 0; g < G; ++g) a += sum[g * S + s], n += count[g * S + s];
    if (n > 0) out[s].mean = a / n;
  }
  if (G < 2) return out;  // one group: the interval is undefined (see bootstrap.h)
  std::mt19937_64 rng(o.seed);
  std::vector<std::vector<double>> stats(S);
  for (auto& v : stats) v.reserve(static_cast<std::size_t>(o.resamples));
  std::vector<double> a(S), n(S);
  for (int r = 0; r < o.resamples; ++r) {
    std::fill(a.begin(), a.end(), 0.0);
    std::fill(n.begin(), n.end(), 0.0);
    for (std::size_t k = 0; k < G; ++k) {
      // Modulo bias is below 2^-40 for any realistic group count; the draw is portable, unlike
      // std::uniform_int_distribution's.
      const std::size_t g = static_cast<std::size_t>(rng() % G);
      for (std::size_t s = 0; s < S; ++s) a[s] += sum[g * S + s], n[s] += count[g * S + s];
    }
    for (std::size_t s = 0; s < S; ++s)
      if (n[s] > 0) stats[s].push_back(a[s] / n[s]);
  }
  const double tail = 0.5 * (1.0 - o.confidence);
  for (std::size_t s = 0; s < S; ++s) {
    if (stats[s].empty()) continue;
    std::sort(stats[s].begin(), stats[s].end());
    out[s].lo = quantile_sorted(stats[s], tail);
    out[s].hi = quantile_sorted(stats[s], 1.0 - tail);
  }
  return out;
}

BootstrapInterval bootstrap_mean(const std::vector<double>& values, const std::vector<std::string>& groups,
                                 const BootstrapOptions& options) {
  return bootstrap_mean(std::vector<std::vector<double>>{values}, groups, options).front();
}

}  // namespace r2s2
