// Procedural urban and highway scenes: the public API, scene assembly, radar materials and the recorded
// parameters. The layouts and the actors live in procedural_urban.cpp, procedural_highway.cpp and
// procedural_actors.cpp (see procedural_generator.h).
#include "r2s2/scenes/procedural_scene.h"

#include <algorithm>
#include <cmath>

#include "procedural_generator.h"
#include "r2s2/core/error.h"

namespace r2s2::scenes {

std::string scene_kind_name(SceneKind kind) { return kind == SceneKind::Urban ? "urban" : "highway"; }

SceneKind parse_scene_kind(const std::string& name) {
  if (name == "urban") return SceneKind::Urban;
  if (name == "highway") return SceneKind::Highway;
  throw Error("scene kind '" + name + "': expected 'urban' or 'highway'");
}

SceneRanges default_scene_ranges(SceneKind kind) {
  SceneRanges r;
  if (kind == SceneKind::Highway) {
    r.traffic_density_per_km = {8, 30};
    r.parking_occupancy = {0, 0};
    r.pedestrian_density_per_100m = {0, 0};
    r.cyclist_density_per_100m = {0, 0};
    r.vehicle_speed_mps = {22, 36};
    r.ego_speed_mps = {22, 33};
    r.ego_stationary_probability = 0.1;
    r.radar_height_m = {0.4, 1.0};
  } else {
    r.road_curvature_per_km = {0, 0};
  }
  return r;
}

std::uint64_t derive_scene_seed(std::uint64_t dataset_seed, const std::string& kind, int scene_index) {
  return procgen::hash_string(kind + "/" + std::to_string(scene_index), dataset_seed);
}

// Nominal values are those of scenes/reference/materials.json (ITU-R P.2040 for building materials at 77 GHz,
// published 77 GHz values for the rest); the ranges spread them for sim-to-real robustness.
const std::vector<RadarMaterialClass>& radar_material_classes() {
  static const std::vector<RadarMaterialClass> classes = {
      {"metal", {1.0, 1.0}, {1.0e6, 5.8e7}, {0.02, 0.1}, {1.0, 3.0}},
      {"concrete", {4.5, 6.0}, {0.8, 2.0}, {0.3, 0.5}, {6.0, 10.0}},
      {"brick", {3.5, 4.5}, {0.02, 0.2}, {0.4, 0.6}, {8.0, 12.0}},
      {"asphalt", {2.8, 3.6}, {0.2, 0.7}, {0.5, 0.7}, {8.0, 12.0}},
      {"glass", {6.0, 6.8}, {0.8, 1.6}, {0.01, 0.04}, {0.5, 1.5}},
      {"vegetation", {6.0, 15.0}, {10.0, 35.0}, {0.8, 1.0}, {15.0, 25.0}},
      {"human", {5.5, 7.5}, {25.0, 45.0}, {0.2, 0.4}, {8.0, 12.0}},
      {"wood", {1.8, 2.4}, {0.3, 0.7}, {0.3, 0.5}, {6.0, 10.0}},
      {"plastic", {2.3, 3.2}, {0.05, 0.25}, {0.05, 0.15}, {3.0, 5.0}},
      {"rubber", {3.0, 4.0}, {0.4, 1.0}, {0.2, 0.4}, {6.0, 10.0}},
      {"soil", {3.0, 6.0}, {0.2, 1.0}, {0.6, 0.8}, {12.0, 18.0}},
  };
  return classes;
}

ProceduralScene generate_procedural_scene(const ProceduralSceneOptions& options) {
  return procgen::Generator(options).run();
}

namespace procgen {

const RadarMaterialClass& material_class(const std::string& name) {
  for (const auto& c : radar_material_classes())
    if (name == c.name) return c;
  throw Error("procedural scene: unknown material class '" + name + "'");
}

double draw(Rng& rng, Range r) { return r.max > r.min ? rng.uniform(r.min, r.max) : r.min; }

json range_json(Range r) { return json::array({r.min, r.max}); }

void sweep(MeshBuilder& b, int material, const Centreline& cl, double s0, double s1, const Section& sec, double max_seg) {
  if (s1 <= s0) return;
  const int n = std::max(1, static_cast<int>(std::ceil((s1 - s0) / max_seg)));
  double lat_c = 0, y_c = 0;
  const double inv = 1.0 / static_cast<double>(sec.size());
  for (const auto& p : sec) lat_c += p[0] * inv, y_c += p[1] * inv;
  auto ring = [&](double s) {
    std::vector<V3> r;
    for (const auto& p : sec) r.push_back(cl.point(s, p[0], p[1]));
    return r;
  };
  std::vector<V3> prev = ring(s0);
  b.face(material, prev, cl.point(s0 + 0.01 * (s1 - s0), lat_c, y_c));
  for (int i = 1; i <= n; ++i) {
    const double sa = s0 + (s1 - s0) * (i - 1) / n, sb = s0 + (s1 - s0) * i / n;
    std::vector<V3> next = ring(sb);
    V3 inside = cl.point(0.5 * (sa + sb), lat_c, y_c);
    for (std::size_t k = 0; k < sec.size(); ++k) {
      std::size_t j = (k + 1) % sec.size();
      b.face(material, {prev[k], prev[j], next[j], next[k]}, inside);
    }
    prev = std::move(next);
  }
  b.face(material, prev, cl.point(s1 - 0.01 * (s1 - s0), lat_c, y_c));
}

Section rect(double lat0, double lat1, double y0, double y1) { return {{lat0, y0}, {lat1, y0}, {lat1, y1}, {lat0, y1}}; }

Quatd frame_rotation(V3 ax) { return heading_quat(std::atan2(ax.z, ax.x)); }

void prune_unused(SceneDescription& s) {
  std::vector<int> mesh_map(s.meshes.size(), -1), mat_map(s.materials.size(), -1);
  for (const auto& n : s.nodes)
    if (n.mesh >= 0) mesh_map[static_cast<std::size_t>(n.mesh)] = 0;
  std::vector<SceneMesh> meshes;
  for (std::size_t i = 0; i < s.meshes.size(); ++i) {
    if (mesh_map[i] < 0) continue;
    mesh_map[i] = static_cast<int>(meshes.size());
    for (const auto& p : s.meshes[i].primitives)
      if (p.material >= 0) mat_map[static_cast<std::size_t>(p.material)] = 0;
    meshes.push_back(std::move(s.meshes[i]));
  }
  std::vector<SceneMaterial> mats;
  for (std::size_t i = 0; i < s.materials.size(); ++i) {
    if (mat_map[i] < 0) continue;
    mat_map[i] = static_cast<int>(mats.size());
    mats.push_back(std::move(s.materials[i]));
  }
  for (auto& m : meshes)
    for (auto& p : m.primitives)
      if (p.material >= 0) p.material = mat_map[static_cast<std::size_t>(p.material)];
  for (auto& n : s.nodes)
    if (n.mesh >= 0) n.mesh = mesh_map[static_cast<std::size_t>(n.mesh)];
  s.meshes = std::move(meshes);
  s.materials = std::move(mats);
}

namespace {

json hardware_json(const HardwareDraw& hw) {
  return {{"noise_figure_db", hw.noise_figure_db},
          {"phase_noise_dbc_per_hz", hw.phase_noise_dbc_per_hz},
          {"phase_noise_offset_hz", 1e6},
          {"channel_gain_error_db", hw.channel_gain_error_db},
          {"channel_phase_error_deg", hw.channel_phase_error_deg},
          {"channel_error_seed", hw.channel_error_seed},
          {"iq_gain_imbalance_db", hw.iq_gain_imbalance_db},
          {"iq_phase_imbalance_deg", hw.iq_phase_imbalance_deg},
          {"dc_offset_fraction", hw.dc_offset_fraction},
          {"tx_rx_leakage_db", hw.tx_rx_leakage_db}};
}

json ranges_json(const SceneRanges& R) {
  return {{"traffic_density_per_km", range_json(R.traffic_density_per_km)},
          {"parking_occupancy", range_json(R.parking_occupancy)},
          {"pedestrian_density_per_100m", range_json(R.pedestrian_density_per_100m)},
          {"cyclist_density_per_100m", range_json(R.cyclist_density_per_100m)},
          {"clutter_density", range_json(R.clutter_density)},
          {"vehicle_speed_mps", range_json(R.vehicle_speed_mps)},
          {"ego_speed_mps", range_json(R.ego_speed_mps)},
          {"ego_stationary_probability", R.ego_stationary_probability},
          {"pedestrian_speed_mps", range_json(R.pedestrian_speed_mps)},
          {"cyclist_speed_mps", range_json(R.cyclist_speed_mps)},
          {"radar_height_m", range_json(R.radar_height_m)},
          {"radar_pitch_deg", range_json(R.radar_pitch_deg)},
          {"radar_yaw_deg", range_json(R.radar_yaw_deg)},
          {"road_curvature_per_km", range_json(R.road_curvature_per_km)},
          {"noise_figure_db", range_json(R.noise_figure_db)},
          {"phase_noise_dbc_per_hz", range_json(R.phase_noise_dbc_per_hz)},
          {"channel_gain_error_db", range_json(R.channel_gain_error_db)},
          {"channel_phase_error_deg", range_json(R.channel_phase_error_deg)},
          {"iq_gain_imbalance_db", range_json(R.iq_gain_imbalance_db)},
          {"iq_phase_imbalance_deg", range_json(R.iq_phase_imbalance_deg)},
          {"dc_offset_fraction", range_json(R.dc_offset_fraction)},
          {"tx_rx_leakage_db", range_json(R.tx_rx_leakage_db)}};
}

}  // namespace

Generator::Generator(const ProceduralSceneOptions& o) : opt_(o), rng_(hash_string(scene_kind_name(o.kind), o.seed)) {
  if (!(o.duration_s > 0) || o.duration_s > 600) throw Error("scene: duration must be in (0, 600] s");
  if (!(o.key_interval_s > 0)) throw Error("scene: key interval must be positive");
  T_ = o.duration_s;
  R_ = o.ranges ? *o.ranges : default_scene_ranges(o.kind);
  scene_.generator = "r2s2 procedural scene";
  anim_.name = "traffic";
}

// ---- scene assembly

int Generator::add_mesh(SceneMesh m) {
  scene_.meshes.push_back(std::move(m));
  return static_cast<int>(scene_.meshes.size()) - 1;
}

// Shared meshes (lamps, signs, bins) are built once per key; `make` may draw, so it runs only on a miss.
int Generator::cached_mesh(const std::string& key, const std::function<SceneMesh()>& make) {
  auto it = mesh_cache_.find(key);
  if (it != mesh_cache_.end()) return it->second;
  int i = add_mesh(make());
  mesh_cache_.emplace(key, i);
  return i;
}

int Generator::add_node(SceneNode n, bool root) {
  scene_.nodes.push_back(std::move(n));
  int i = static_cast<int>(scene_.nodes.size()) - 1;
  if (root) scene_.root_nodes.push_back(i);
  return i;
}

json Generator::object_extras(const std::string& cls, const std::string& role) {
  counts_[cls]++;
  return {{"id", next_id_++}, {"class", cls}, {"role", role}};
}

int Generator::add_static(const std::string& cls, int mesh, V3 pos, double heading, V3 scale, json extra) {
  SceneNode n;
  n.name = cls + "_" + std::to_string(next_id_);
  n.mesh = mesh;
  n.translation = {pos.x, pos.y, pos.z};
  n.rotation = heading_quat(heading);
  n.scale = {scale.x, scale.y, scale.z};
  json e = object_extras(cls, "static");
  e.update(extra);
  n.extras_json = e.dump();
  return add_node(std::move(n), true);
}

// ---- materials

int Generator::material(const std::string& name, const std::string& cls, std::array<double, 3> colour, double metallic,
                        double pbr_rough) {
  Rng r = rng_.fork("material/" + name);
  const RadarMaterialClass& c = material_class(cls);
  const double eps = draw(r, c.relative_permittivity);
  const Range cond = c.conductivity_s_per_m;
  const double sigma = cond.max > cond.min ? std::exp(r.uniform(std::log(cond.min), std::log(cond.max)))
                                           : cond.min;  // log-uniform: the range spans decades for metals
  const double rough = draw(r, c.roughness), lobe = draw(r, c.specular_lobe_deg);
  SceneMaterial m;
  m.name = name;
  m.base_color = {colour[0], colour[1], colour[2], 1.0};
  m.metallic = metallic;
  m.roughness = pbr_rough;
  m.extras_json = json{{"radar_material", cls}, {"relative_permittivity", eps}, {"conductivity_s_per_m", sigma},
                       {"roughness", rough}, {"specular_lobe_deg", lobe}}
                      .dump();
  scene_.materials.push_back(std::move(m));
  return static_cast<int>(scene_.materials.size()) - 1;
}

void Generator::make_palette() {
  Palette& p = pal_;
  p.asphalt = material("asphalt", "asphalt", {0.12, 0.12, 0.13}, 0, 0.9);
  p.asphalt_patch = material("asphalt_patch", "asphalt", {0.18, 0.18, 0.19}, 0, 0.9);
  p.road_paint = material("road_paint", "plastic", {0.9, 0.9, 0.85}, 0, 0.6);
  p.curb = material("curb", "concrete", {0.62, 0.62, 0.6}, 0, 0.85);
  p.sidewalk = material("sidewalk", "concrete", {0.55, 0.54, 0.52}, 0, 0.9);
  p.soil = material("verge", "soil", {0.3, 0.27, 0.2}, 0, 1);
  p.grass = material("grass", "vegetation", {0.2, 0.4, 0.15}, 0, 1);
  Rng r = rng_.fork("palette");
  const char* facade_names[] = {"facade_concrete_a", "facade_concrete_b", "facade_plaster", "facade_brick_a", "facade_brick_b"};
  for (int i = 0; i < 5; ++i) {
    const bool brick = i >= 3;
    std::array<double, 3> col = brick ? std::array<double, 3>{r.uniform(0.45, 0.6), r.uniform(0.22, 0.3), r.uniform(0.15, 0.2)}
                                      : std::array<double, 3>{r.uniform(0.55, 0.85), r.uniform(0.55, 0.82), r.uniform(0.5, 0.78)};
    p.facade.push_back(material(facade_names[i], brick ? "brick" : "concrete", col, 0, 0.9));
  }
  p.facade_metal = material("cladding_metal", "metal", {0.6, 0.62, 0.65}, 1, 0.4);
  p.window_glass = material("window_glass", "glass", {0.3, 0.4, 0.45}, 0, 0.05);
  p.window_frame = material("window_frame", "metal", {0.3, 0.3, 0.32}, 1, 0.4);
  p.roof = material("roof", "concrete", {0.35, 0.33, 0.32}, 0, 0.9);
  p.pole_metal = material("pole_metal", "metal", {0.25, 0.27, 0.28}, 1, 0.5);
  p.galvanised = material("galvanised_steel", "metal", {0.7, 0.72, 0.74}, 1, 0.35);
  p.sign_face = material("sign_face", "metal", {0.85, 0.85, 0.9}, 1, 0.3);
  p.barrier_concrete = material("barrier_concrete", "concrete", {0.7, 0.7, 0.68}, 0, 0.85);
  p.wall_concrete = material("wall_concrete", "concrete", {0.6, 0.6, 0.58}, 0, 0.9);
  p.wall_brick = material("wall_brick", "brick", {0.5, 0.25, 0.18}, 0, 0.9);
  const std::array<double, 3> paints[] = {{0.8, 0.8, 0.82}, {0.05, 0.05, 0.06}, {0.55, 0.05, 0.05}, {0.1, 0.2, 0.5},
                                          {0.45, 0.47, 0.5}, {0.9, 0.9, 0.9},   {0.15, 0.35, 0.2}, {0.8, 0.6, 0.1}};
  for (int i = 0; i < 8; ++i) p.car_paint.push_back(material("vehicle_paint_" + std::to_string(i), "metal", paints[i], 0.8, 0.3));
  p.vehicle_glass = material("vehicle_glass", "glass", {0.1, 0.12, 0.14}, 0, 0.05);
  p.tyre = material("tyre", "rubber", {0.03, 0.03, 0.03}, 0, 0.9);
  p.rim = material("wheel_rim", "metal", {0.7, 0.7, 0.72}, 1, 0.3);
  p.bumper = material("bumper_plastic", "plastic", {0.08, 0.08, 0.09}, 0, 0.6);
  p.lamp_glass = material("lamp_glass", "glass", {0.9, 0.9, 0.8}, 0, 0.1);
  p.tail_light = material("tail_light", "plastic", {0.7, 0.05, 0.05}, 0, 0.3);
  p.plate = material("licence_plate", "metal", {0.9, 0.9, 0.85}, 1, 0.4);
  p.chassis = material("chassis_steel", "metal", {0.15, 0.15, 0.15}, 1, 0.6);
  p.human = material("human", "human", {0.6, 0.45, 0.38}, 0, 0.7);
  p.helmet = material("helmet", "plastic", {0.1, 0.1, 0.12}, 0, 0.3);
  p.leaf = material("foliage", "vegetation", {0.15, 0.35, 0.12}, 0, 1);
  p.bark = material("bark", "wood", {0.3, 0.22, 0.15}, 0, 1);
  p.wood = material("wood", "wood", {0.5, 0.35, 0.2}, 0, 0.8);
  p.bin_plastic = material("dark_plastic", "plastic", {0.1, 0.12, 0.1}, 0, 0.6);
  p.shelter_glass = material("shelter_glass", "glass", {0.6, 0.7, 0.75}, 0, 0.05);
}

// ---- the whole scene

ProceduralScene Generator::run() {
  make_palette();
  draw_clutter_and_ego_speed();
  Rng cat = rng_.fork("catalogue");
  build_catalogue(cat);
  if (opt_.kind == SceneKind::Urban)
    build_urban();
  else
    build_highway();
  place_ego();
  add_road_nodes();
  if (!anim_.tracks.empty()) scene_.animations.push_back(anim_);
  prune_unused(scene_);
  const HardwareDraw hw = draw_hardware();
  const json params = scene_parameters(hw);
  return finish_scene(hw, params);
}

void Generator::draw_clutter_and_ego_speed() {
  Rng top = rng_.fork("top");
  draws_["clutter_density"] = opt_.clutter_density ? *opt_.clutter_density : draw(top, R_.clutter_density);
  if (!(clutter_density() > 0)) throw Error("scene: clutter density must be positive");
  // Ego speed: fixed by the caller, or stationary with some probability, else drawn.
  if (opt_.ego_speed_mps) {
    if (!(*opt_.ego_speed_mps >= 0) || *opt_.ego_speed_mps > 60) throw Error("scene: ego speed must be in [0, 60] m/s");
    ego_speed_ = *opt_.ego_speed_mps;
  } else {
    ego_speed_ = top.chance(R_.ego_stationary_probability) ? 0.0 : draw(top, R_.ego_speed_mps);
  }
  ego_stationary_ = ego_speed_ == 0.0;
  draws_["ego_speed_mps"] = ego_speed_;
}

// The road surface and the guard rails were accumulated as one mesh each; they become nodes last.
void Generator::add_road_nodes() {
  if (!road_mesh_.empty()) {
    SceneNode n;
    n.name = "road";
    n.mesh = add_mesh(road_mesh_.finish("road"));
    n.extras_json = object_extras("road", "static").dump();
    add_node(std::move(n), true);
  }
  if (!rail_mesh_.empty()) {
    SceneNode n;
    n.name = "guardrails";
    n.mesh = add_mesh(rail_mesh_.finish("guardrails"));
    n.extras_json = object_extras("guardrail", "static").dump();
    add_node(std::move(n), true);
  }
}

HardwareDraw Generator::draw_hardware() {
  Rng hr = rng_.fork("hardware");
  const SceneRanges& R = R_;
  HardwareDraw hw;
  hw.noise_figure_db = draw(hr, R.noise_figure_db);
  hw.phase_noise_dbc_per_hz = draw(hr, R.phase_noise_dbc_per_hz);
  hw.channel_gain_error_db = draw(hr, R.channel_gain_error_db);
  hw.channel_phase_error_deg = draw(hr, R.channel_phase_error_deg);
  hw.channel_error_seed = hr.next() >> 11;  // 53 bits: exact in JSON numbers
  hw.iq_gain_imbalance_db = draw(hr, R.iq_gain_imbalance_db);
  hw.iq_phase_imbalance_deg = draw(hr, R.iq_phase_imbalance_deg);
  hw.dc_offset_fraction = draw(hr, R.dc_offset_fraction);
  hw.tx_rx_leakage_db = draw(hr, R.tx_rx_leakage_db);
  return hw;
}

json Generator::options_json() const {
  json options = {{"kind", scene_kind_name(opt_.kind)}, {"duration_s", T_}, {"key_interval_s", opt_.key_interval_s},
                  {"camera", opt_.camera}, {"wheel_spin", opt_.wheel_spin}, {"limb_motion", opt_.limb_motion}};
  auto opt_num = [&](const char* key, const std::optional<double>& v) { options[key] = v ? json(*v) : json(nullptr); };
  opt_num("traffic_density_per_km", opt_.traffic_density_per_km);
  opt_num("clutter_density", opt_.clutter_density);
  opt_num("pedestrian_density_per_100m", opt_.pedestrian_density_per_100m);
  opt_num("ego_speed_mps", opt_.ego_speed_mps);
  opt_num("radar_height_m", opt_.radar_height_m);
  opt_num("radar_pitch_deg", opt_.radar_pitch_deg);
  return options;
}

// Everything needed to regenerate the scene, and what was drawn, for the asset's extras.
json Generator::scene_parameters(const HardwareDraw& hw) const {
  json material_list = json::array();
  for (const auto& m : scene_.materials) material_list.push_back({{"name", m.name}, {"radar", json::parse(m.extras_json)}});
  json counts = json::object();
  for (const auto& [k, v] : counts_) counts[k] = v;
  json radar = {{"node", "radar"}, {"camera_node", opt_.camera ? json("camera") : json(nullptr)},
                {"height_m", radar_height_}, {"pitch_deg", radar_pitch_deg_}, {"yaw_deg", radar_yaw_deg_},
                {"speed_mps", ego_speed_}, {"stationary", ego_stationary_}, {"lateral_m", ego_lateral_}};
  return {{"format", "r2s2-procedural-scene"}, {"version", 1},        {"kind", scene_kind_name(opt_.kind)},
          {"seed", opt_.seed},                  {"duration_s", T_},     {"options", options_json()},
          {"ranges", ranges_json(R_)},          {"draws", draws_},      {"hardware", hardware_json(hw)},
          {"radar", radar},                     {"object_counts", counts}, {"moving_actors", moving_},
          {"road", {{"s_min_m", s_min_}, {"s_max_m", s_max_}, {"curvature_per_km", road_.curvature * 1000.0}}},
          {"materials", material_list}};
}

ProceduralScene Generator::finish_scene(const HardwareDraw& hw, const json& params) {
  scene_.asset_extras_json = json{{"r2s2", params}}.dump();
  scene_.scene_name = scene_kind_name(opt_.kind) + "_" + std::to_string(opt_.seed);
  ProceduralScene out;
  out.summary.object_counts = counts_;
  out.summary.moving_actors = moving_;
  out.summary.parked_vehicles = parked_;
  out.summary.ego_speed_mps = ego_speed_;
  out.summary.radar_height_m = radar_height_;
  out.summary.radar_pitch_deg = radar_pitch_deg_;
  out.summary.road_length_m = s_max_ - s_min_;
  out.summary.hardware = hw;
  out.summary.parameters_json = params.dump();
  out.scene = std::move(scene_);
  out.summary.triangles = count_triangles(out.scene);
  validate_scene(out.scene);
  return out;
}

}  // namespace procgen
}  // namespace r2s2::scenes
