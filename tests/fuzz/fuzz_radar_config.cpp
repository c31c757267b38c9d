// Fuzz target: the radar config JSON reader (radar_config_from_json), its writer's round trip and the
// derived quantities every consumer calls on an accepted config.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "r2s2/core/radar_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  return r2s2::fuzz::run_input([&] {
    const r2s2::RadarConfig radar = r2s2::radar_config_from_json(text, "fuzz radar");
    // What save_radar_config writes for an accepted config must load again, unchanged.
    const std::string written = r2s2::radar_config_to_json(radar);
    const r2s2::RadarConfig again = r2s2::fuzz::must_succeed(
        "re-reading a written radar config", [&] { return r2s2::radar_config_from_json(written, "rewritten"); });
    r2s2::fuzz::check(r2s2::radar_config_to_json(again) == written, "radar config JSON round trip is not stable");

    const r2s2::UniformLine ula = radar.azimuth_ula();
    for (int c : ula.channels)
      r2s2::fuzz::check(c >= 0 && c < radar.num_virtual_channels(), "azimuth_ula names a channel that does not exist");
    const auto channels = radar.virtual_array();
    r2s2::fuzz::check(static_cast<int>(channels.size()) == radar.num_virtual_channels(),
                      "virtual_array size differs from num_virtual_channels");
    // A validated config has a finite, positive resolution grid (divisions by zero would show here).
    r2s2::fuzz::check(std::isfinite(radar.range_resolution_m()) && radar.range_resolution_m() > 0,
                      "range resolution of a validated config is not positive and finite");
    r2s2::fuzz::check(std::isfinite(radar.velocity_resolution_mps()) && radar.velocity_resolution_mps() > 0,
                      "velocity resolution of a validated config is not positive and finite");
    (void)radar.max_range_m();
    (void)radar.max_velocity_mps();
    (void)radar.element_pattern(0.1, -0.05);
  });
}
