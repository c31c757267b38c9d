// Prints a preset's range resolution through the installed library; exits non-zero on any mismatch.
#include <r2s2/core/radar_config.h>

#include <cmath>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  r2s2::RadarConfig c = r2s2::load_radar_config(argv[1]);
  const double expected = r2s2::kSpeedOfLight / (2.0 * c.sampled_bandwidth_hz());
  std::cout << c.name << " range resolution " << c.range_resolution_m() << " m\n";
  return std::abs(c.range_resolution_m() - expected) < 1e-12 ? 0 : 1;
}
