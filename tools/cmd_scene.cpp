// `r2s2 scene`: writes a procedural urban or highway glTF scene (.glb or .gltf) for the simulator.
#include <iomanip>
#include <iostream>
#include <memory>

#include "command.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/scenes/procedural_scene.h"

namespace r2s2::tools {
namespace {

struct SceneArgs {
  std::string kind = "urban";
  std::uint64_t seed = 0;
  std::string out;
  double duration = 10.0;
  double key_interval = 0.5;
  double traffic = -1, clutter = -1, pedestrians = -1, ego_speed = -1, radar_height = -1, radar_pitch = 1e9;
  bool no_camera = false, no_wheel_spin = false, no_limb_motion = false, embed = false;
  std::string params_out;
};

void add_scene(CLI::App& app) {
  auto* cmd = app.add_subcommand("scene", "Write a procedural urban or highway glTF scene (radar node, traffic, materials)");
  auto a = std::make_shared<SceneArgs>();
  cmd->add_option("--kind", a->kind, "Scene kind")->check(CLI::IsMember({"urban", "highway"}))->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed; every random draw derives from it")->capture_default_str();
  cmd->add_option("--out", a->out, "Output scene, .glb or .gltf")->required();
  cmd->add_option("--duration", a->duration, "Animation length (s)")->check(CLI::Range(0.01, 600.0))->capture_default_str();
  cmd->add_option("--key-interval", a->key_interval, "Key spacing of curved trajectories (s)")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--traffic-density", a->traffic, "Moving vehicles per km per lane (default: drawn)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--clutter-density", a->clutter, "Multiplier on roadside objects (default: drawn)")->check(CLI::PositiveNumber);
  cmd->add_option("--pedestrian-density", a->pedestrians, "Pedestrians per 100 m of sidewalk (default: drawn)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--ego-speed", a->ego_speed, "Ego speed (m/s), 0 = stationary (default: drawn)")->check(CLI::Range(0.0, 60.0));
  cmd->add_option("--radar-height", a->radar_height, "Radar mounting height (m) (default: drawn)")->check(CLI::PositiveNumber);
  cmd->add_option("--radar-pitch", a->radar_pitch, "Radar pitch (deg), positive up (default: drawn)")->check(CLI::Range(-30.0, 30.0));
  cmd->add_flag("--no-camera", a->no_camera, "Leave out the camera node");
  cmd->add_flag("--no-wheel-spin", a->no_wheel_spin, "Do not animate wheel rotation (smaller files)");
  cmd->add_flag("--no-limb-motion", a->no_limb_motion, "Do not swing pedestrians' limbs");
  cmd->add_flag("--embed", a->embed, ".gltf only: embed the buffer as a data URI instead of a .bin beside it");
  cmd->add_option("--params-out", a->params_out, "Also write the scene parameters (asset.extras.r2s2) to this JSON file");
  cmd->callback([a] {
    scenes::ProceduralSceneOptions o;
    o.kind = scenes::parse_scene_kind(a->kind);
    o.seed = a->seed;
    o.duration_s = a->duration;
    o.key_interval_s = a->key_interval;
    if (a->traffic >= 0) o.traffic_density_per_km = a->traffic;
    if (a->clutter > 0) o.clutter_density = a->clutter;
    if (a->pedestrians >= 0) o.pedestrian_density_per_100m = a->pedestrians;
    if (a->ego_speed >= 0) o.ego_speed_mps = a->ego_speed;
    if (a->radar_height > 0) o.radar_height_m = a->radar_height;
    if (a->radar_pitch < 1e8) o.radar_pitch_deg = a->radar_pitch;
    o.camera = !a->no_camera;
    o.wheel_spin = !a->no_wheel_spin;
    o.limb_motion = !a->no_limb_motion;
    scenes::ProceduralScene s = scenes::generate_procedural_scene(o);
    scenes::GltfWriteOptions w;
    w.embed_buffer = a->embed;
    scenes::write_gltf_scene(s.scene, a->out, w);
    if (!a->params_out.empty()) write_text_atomic(a->params_out, s.summary.parameters_json + "\n");
    const auto& m = s.summary;
    std::cout << "scene " << a->out << ": " << a->kind << ", seed " << a->seed << ", " << a->duration << " s\n"
              << "  road " << m.road_length_m << " m, " << m.triangles << " triangles, " << s.scene.nodes.size()
              << " nodes, " << s.scene.meshes.size() << " meshes\n"
              << "  ego " << m.ego_speed_mps << " m/s, radar at " << m.radar_height_m << " m, pitch "
              << m.radar_pitch_deg << " deg\n"
              << "  " << m.moving_actors << " moving actors, " << m.parked_vehicles << " parked vehicles\n  objects:";
    for (const auto& [cls, n] : m.object_counts) std::cout << " " << cls << "=" << n;
    std::cout << "\n  hardware: NF " << m.hardware.noise_figure_db << " dB, phase noise " << m.hardware.phase_noise_dbc_per_hz
              << " dBc/Hz, channel errors " << m.hardware.channel_gain_error_db << " dB / "
              << m.hardware.channel_phase_error_deg << " deg\n";
  });
}

RegisterCommand reg("scene", add_scene);

}  // namespace
}  // namespace r2s2::tools
