#pragma once
// Cluster (group) bootstrap of a mean: confidence intervals of per-frame figures when frames come in
// correlated groups (the frames of one scene or recording). Groups, not frames, are drawn with replacement,
// so the interval reflects how many independent scenes were measured, not how many frames.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace r2s2 {

struct BootstrapOptions {
  // Number of resamples. Default 2000: the Monte Carlo error of a 95 % percentile endpoint is then about
  // 6 % of the standard error of the mean, well below the interval's own width. >= 1.
  int resamples = 2000;
  // Seed of the resampling draws (std::mt19937_64); record it beside the intervals. Default 1.
  std::uint64_t seed = 1;
  // Two-sided confidence level in (0, 1). Default 0.95.
  double confidence = 0.95;
};

struct BootstrapInterval {
  double mean = std::numeric_limits<double>::quiet_NaN();  // mean over the defined (non-NaN) values
  double lo = std::numeric_limits<double>::quiet_NaN();    // lower percentile of the resampled means
  double hi = std::numeric_limits<double>::quiet_NaN();    // upper percentile
};

// For each series (one value per frame; series[s][f] belongs to frame f), the mean over frames and its
// percentile bootstrap interval. groups[f] names frame f's group. Each resample draws as many groups as there
// are, uniformly with replacement, and takes the mean over all defined values of the frames of the drawn groups
// (a frame-weighted mean, like the point estimate); the same draws serve every series. NaN marks a frame where
// a figure is undefined: it is left out of that series' means (a series with no defined value gives NaN
// throughout; resamples without a defined value are left out of the percentiles). Percentiles interpolate
// linearly between order statistics. With a single group there is no spread between groups to resample:
// lo and hi are NaN (undefined), not a falsely certain [mean, mean]. Throws r2s2::Error on no frames, a series
// whose length differs from groups, an infinite value or options out of range.
std::vector<BootstrapInterval> bootstrap_mean(const std::vector<std::vector<double>>& series,
                                              const std::vector<std::string>& groups,
                                              const BootstrapOptions& options = {});

// One series.
BootstrapInterval bootstrap_mean(const std::vector<double>& values, const std::vector<std::string>& groups,
                                 const BootstrapOptions& options = {});

}  // namespace r2s2
