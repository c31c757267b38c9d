// `r2s2 info`: prints the build's version and a radar config's derived quantities.
#include <iostream>

#include "command.h"
#include "r2s2/core/radar_config.h"

namespace r2s2::tools {
namespace {

void add_info(CLI::App& app) {
  auto* cmd = app.add_subcommand("info", "Print a radar config's derived quantities (range/velocity resolution, ULA)");
  auto radar = std::make_shared<std::string>();
  cmd->add_option("--radar", *radar, "Radar config JSON")->required()->check(CLI::ExistingFile);
  cmd->callback([radar] {
    RadarConfig c = load_radar_config(*radar);
    UniformLine ula = c.azimuth_ula();
    std::cout << "radar " << c.name << "\n"
              << "  virtual channels       " << c.num_virtual_channels() << " (" << c.num_tx_in_order() << " Tx x "
              << c.num_rx() << " Rx)\n"
              << "  wavelength             " << c.wavelength_m() * 1e3 << " mm\n"
              << "  range resolution       " << c.range_resolution_m() << " m, max " << c.max_range_m() << " m ("
              << c.range_bins() << " bins)\n"
              << "  velocity resolution    " << c.velocity_resolution_mps() << " m/s, max +-" << c.max_velocity_mps()
              << " m/s\n"
              << "  azimuth ULA            " << ula.channels.size() << " channels, spacing "
              << ula.spacing_m / c.wavelength_m() << " lambda\n";
  });
}

RegisterCommand reg("info", add_info);

}  // namespace
}  // namespace r2s2::tools
