#include "r2s2/core/window.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "r2s2/core/error.h"

namespace r2s2 {
namespace {

// Theory gives peak sidelobe levels for long windows; at n = 256 the measured level differs by a few tenths
// of a dB from the asymptotic value.
constexpr double kSidelobeTolDb = 1.0;
// Taylor windows only approximate their design level (the first nbar sidelobes sit near it).
constexpr double kTaylorTolDb = 1.5;

TEST(Window, PeakSidelobesMatchTheory) {
  struct Case {
    const char* name;
    double theory_db;
  } cases[] = {{"rect", -13.26}, {"hann", -31.47}, {"hamming", -42.68}, {"blackman", -58.11},
               {"blackman-harris", -92.0}, {"chebyshev:60", -60.0}, {"chebyshev:80", -80.0}};
  for (const auto& c : cases) {
    double level = measured_peak_sidelobe_db(make_window(parse_window(c.name), 256));
    EXPECT_NEAR(level, c.theory_db, kSidelobeTolDb) << c.name;
  }
  EXPECT_NEAR(measured_peak_sidelobe_db(make_window(parse_window("taylor:35:5"), 256)), -35.0, kTaylorTolDb);
  EXPECT_NEAR(measured_peak_sidelobe_db(make_window(parse_window("taylor:45:6"), 256)), -45.0, kTaylorTolDb);
}

TEST(Window, CoherentGainNormalisedToUnitMean) {
  constexpr double kMeanTol = 1e-5;  // float storage of the weights
  for (const char* name : {"rect", "hann", "hamming", "blackman", "blackman-harris", "taylor", "chebyshev"})
    for (int n : {8, 33, 256}) {
      auto w = make_window(parse_window(name), n);
      double mean = std::accumulate(w.begin(), w.end(), 0.0) / n;
      EXPECT_NEAR(mean, 1.0, kMeanTol) << name << " n=" << n;
    }
}

TEST(Window, BadNamesAndParametersAreErrors) {
  EXPECT_THROW(parse_window("kaiser"), Error);
  EXPECT_THROW(parse_window("hann:30"), Error);
  EXPECT_THROW(parse_window("taylor:-3"), Error);
  EXPECT_THROW(parse_window("chebyshev:abc"), Error);
  EXPECT_THROW(make_window(parse_window("hann"), 0), Error);
  EXPECT_EQ(window_name(parse_window("taylor:40:5")), "taylor:40:5");
}

}  // namespace
}  // namespace r2s2
