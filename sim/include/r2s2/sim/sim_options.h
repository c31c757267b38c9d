#pragma once
// Every simulator setting in one struct, read from a JSON file (r2s2 sim --options FILE). Keys match the
// field names; any key may be left out (its default stays); an unknown key, a wrong type or a bad value
// is an r2s2::Error naming the key. Schema and defaults: docs/sim.md, "Options".
#include <string>

#include "r2s2/sim/synthesis.h"
#include "r2s2/sim/trace.h"

namespace r2s2::sim {

struct OutputOptions {
  bool paths = false;   // write frames/NNNNNN.paths.json (the merged scatterers and paths); default off
  bool camera = false;  // render the camera (RGB, depth, object id) per frame; default off
  CameraOptions camera_options;
};

struct SimOptions {
  TraceOptions trace;
  SynthesisOptions synthesis;
  HardwareOptions hardware;
  // Use the hardware draws a scene generator stored in asset.extras.r2s2.hardware (noise figure, phase noise,
  // channel errors, I/Q imbalance, DC offset, leakage) in place of the hardware options above; default on.
  bool scene_hardware = true;
  // With scene_hardware: also take the scene's per-channel gain/phase error draws (channel_gain_error_db,
  // channel_phase_error_deg, channel_error_seed). `r2s2 dataset` turns it off to give every scene the
  // dataset's one device (hardware.channel_gains_db / channel_phases_deg); default on.
  bool scene_channel_errors = true;
  // dB, the synthesis truncation error stays this far below the thermal noise even after coherent integration
  // over samples, chirps and virtual channels (SynthesisOptions::absolute_tolerance_v is set from it); default 10.
  double noise_margin_db = 10.0;
  OutputOptions output;
};

SimOptions sim_options_from_json(const std::string& json_text, const std::string& source);
SimOptions load_sim_options(const std::string& path);
std::string sim_options_to_json(const SimOptions& options);  // every key, for provenance

}  // namespace r2s2::sim
