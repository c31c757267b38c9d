#pragma once
// Procedural urban and highway scenes for the simulator: roads with lanes, curbs, sidewalks and medians;
// buildings with windows; parked and moving traffic, cyclists and pedestrians; street furniture and
// vegetation; the animated ego `radar` node (and an optional `camera` node). Materials carry radar
// `extras`. Every random draw comes from the seed, and the seed, the options and every draw are written to
// asset.extras.r2s2. Layout, extras schema and the documented ranges: scenes/reference/README.md.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "r2s2/scenes/scene_description.h"

namespace r2s2::scenes {

enum class SceneKind { Urban, Highway };
std::string scene_kind_name(SceneKind kind);         // "urban", "highway"
SceneKind parse_scene_kind(const std::string& name);  // throws r2s2::Error on anything else

struct Range {
  double min = 0.0;
  double max = 0.0;
};

// The ranges every scene parameter is drawn from (uniformly unless said otherwise). Defaults depend on the
// kind: default_scene_ranges(kind). Each is recorded in asset.extras.r2s2.ranges.
struct SceneRanges {
  Range traffic_density_per_km{20, 60};     // moving vehicles per km per lane
  Range parking_occupancy{0.4, 0.95};       // fraction of parking spots taken (urban)
  Range pedestrian_density_per_100m{2, 8};  // pedestrians per 100 m of sidewalk (urban)
  Range cyclist_density_per_100m{0.3, 2};   // cyclists per 100 m of road, both directions (urban)
  Range clutter_density{0.6, 1.4};          // multiplier on the number of poles, signs, trees, bushes, bins
  Range vehicle_speed_mps{7, 14};           // m/s, lane speed of moving vehicles
  Range ego_speed_mps{5, 14};               // m/s, ego speed when moving
  double ego_stationary_probability = 0.3;  // chance that the ego stands still for the whole scene
  Range pedestrian_speed_mps{0.8, 1.8};     // m/s, walking; a few jog at 2.5-3.5 m/s, some stand
  Range cyclist_speed_mps{3.5, 7.0};        // m/s
  Range radar_height_m{0.35, 0.9};          // m, radar mounting height above the road
  Range radar_pitch_deg{-3, 3};             // deg, positive tilts the boresight up
  Range radar_yaw_deg{-1.5, 1.5};           // deg, mounting misalignment, positive toward +X (right)
  Range road_curvature_per_km{-1.2, 1.2};   // 1/km, highway only (1/curvature = radius)
  // Hardware-model draws, recorded for the simulator (asset.extras.r2s2.hardware).
  Range noise_figure_db{10, 16};                // dB
  Range phase_noise_dbc_per_hz{-100, -85};      // dBc/Hz at 1 MHz offset
  Range channel_gain_error_db{0.0, 1.0};        // dB, standard deviation of per-channel gain errors
  Range channel_phase_error_deg{0.0, 12.0};     // deg, standard deviation of per-channel phase errors
  Range iq_gain_imbalance_db{0.0, 0.5};         // dB
  Range iq_phase_imbalance_deg{0.0, 4.0};       // deg
  Range dc_offset_fraction{0.0, 0.01};          // of ADC full scale
  Range tx_rx_leakage_db{-60, -35};             // dB relative to a 0 dBsm target at 1 m
};
SceneRanges default_scene_ranges(SceneKind kind);

struct ProceduralSceneOptions {
  SceneKind kind = SceneKind::Urban;
  std::uint64_t seed = 0;              // every random draw derives from it
  double duration_s = 10.0;            // s, animation length; every actor stays on the road for all of it
  double key_interval_s = 0.5;         // s, key spacing of curved trajectories (straight ones need two keys)
  std::optional<SceneRanges> ranges;   // unset = default_scene_ranges(kind)
  // Fixed values instead of draws (all unset by default).
  std::optional<double> traffic_density_per_km;
  std::optional<double> clutter_density;
  std::optional<double> pedestrian_density_per_100m;
  std::optional<double> ego_speed_mps;  // 0 = stationary ego
  std::optional<double> radar_height_m;
  std::optional<double> radar_pitch_deg;
  bool camera = true;       // add a `camera` node beside the radar (glTF camera, same axes as the radar)
  bool wheel_spin = true;   // animate wheel rotation (micro-Doppler); costs file size
  bool limb_motion = true;  // swing pedestrians' legs and arms (micro-Doppler)
};

// A radar material class (the names of scenes/reference/materials.json) and the ranges its parameters are drawn
// from, per material of a scene; each range brackets the table's nominal value. Written to every
// material's extras in the simulator's schema (scenes/reference/README.md).
struct RadarMaterialClass {
  std::string name;             // metal, concrete, brick, asphalt, glass, vegetation, human, wood, plastic, rubber, soil
  Range relative_permittivity;  // real part at 76-81 GHz
  Range conductivity_s_per_m;   // S/m (drawn log-uniformly)
  Range roughness;              // fraction of the reflected power scattered diffusely, [0, 1]
  Range specular_lobe_deg;      // deg, 1-sigma spread of the specular part
};
const std::vector<RadarMaterialClass>& radar_material_classes();

// Hardware-model parameters drawn for this scene (see SceneRanges for units). Per-channel errors are
// drawn by the consumer from the two standard deviations and channel_error_seed.
struct HardwareDraw {
  double noise_figure_db = 0.0;
  double phase_noise_dbc_per_hz = 0.0;
  double channel_gain_error_db = 0.0;
  double channel_phase_error_deg = 0.0;
  std::uint64_t channel_error_seed = 0;
  double iq_gain_imbalance_db = 0.0;
  double iq_phase_imbalance_deg = 0.0;
  double dc_offset_fraction = 0.0;
  double tx_rx_leakage_db = 0.0;
};

struct ProceduralSceneSummary {
  std::map<std::string, int> object_counts;  // by class: car, van, truck, bus, motorbike, bicycle, ...
  int moving_actors = 0;
  int parked_vehicles = 0;
  double ego_speed_mps = 0.0;      // m/s, 0 when stationary
  double radar_height_m = 0.0;     // m
  double radar_pitch_deg = 0.0;    // deg
  double road_length_m = 0.0;      // m
  std::size_t triangles = 0;       // instanced, the count the ray tracer sees
  HardwareDraw hardware;
  std::string parameters_json;     // the asset.extras.r2s2 object: seed, options, ranges and every draw
};

struct ProceduralScene {
  SceneDescription scene;
  ProceduralSceneSummary summary;
};

// Generates a scene; the same options give the same scene, bit for bit.
ProceduralScene generate_procedural_scene(const ProceduralSceneOptions& options);

// Scene seed of the i-th scene of a dataset with seed `dataset_seed` (a hash, so neighbouring datasets do
// not share scenes).
std::uint64_t derive_scene_seed(std::uint64_t dataset_seed, const std::string& kind, int scene_index);

}  // namespace r2s2::scenes
