// Procedural urban and highway scenes: layout (roads, buildings, roadside), traffic with collision-free
// constant-speed lanes, people, the ego radar, radar materials and the recorded parameters.
#include "r2s2/scenes/procedural_scene.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>

#include "procedural_models.h"
#include "r2s2/core/error.h"

namespace r2s2::scenes {

using namespace procgen;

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
  return hash_string(kind + "/" + std::to_string(scene_index), dataset_seed);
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

namespace {

using nlohmann::json;

using MaterialClass = RadarMaterialClass;

constexpr double kEgoLength = 4.8;      // m, the ego car's slot in its lane
constexpr double kBikeRackPitch = 1.9;  // m, hoop spacing: one bicycle length and a little

const MaterialClass& material_class(const std::string& name) {
  for (const auto& c : radar_material_classes())
    if (name == c.name) return c;
  throw Error("procedural scene: unknown material class '" + name + "'");
}

double draw(Rng& rng, Range r) { return r.max > r.min ? rng.uniform(r.min, r.max) : r.min; }

json range_json(Range r) { return json::array({r.min, r.max}); }

// Road centreline: arc length s from the origin, heading 0 along -Z, positive curvature turning toward +X.
// Lateral offsets are positive to the right of the direction of growing s.
struct Centreline {
  V3 origin{0, 0, 0};
  double heading0 = 0.0;
  double curvature = 0.0;  // 1/m
  double heading(double s) const { return heading0 + curvature * s; }
  V3 point(double s, double lateral, double y = 0.0) const {
    const double psi = heading(s);
    V3 base;
    if (std::abs(curvature) < 1e-12) {
      base = origin + V3{std::sin(heading0) * s, 0, -std::cos(heading0) * s};
    } else {
      base = origin + V3{(std::cos(heading0) - std::cos(psi)) / curvature, 0, (std::sin(heading0) - std::sin(psi)) / curvature};
    }
    return base + V3{std::cos(psi) * lateral, y, std::sin(psi) * lateral};
  }
  // Path length along a lane at this lateral offset per unit of s.
  double lane_stretch(double lateral) const { return 1.0 - curvature * lateral; }
};

using Section = std::vector<std::array<double, 2>>;  // (lateral, y), convex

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

// One actor's lane trajectory: constant path speed along a lateral offset of a centreline.
struct LanePath {
  const Centreline* cl = nullptr;
  double lateral = 0;
  int dir = 1;        // +1 along growing s, -1 against
  double s0 = 0;      // s at t = 0
  double speed = 0;   // m/s along the lane
  double y = 0;       // m, height of the actor's origin
  double s_at(double t) const { return s0 + dir * speed * t / cl->lane_stretch(lateral); }
  V3 position(double t) const { return cl->point(s_at(t), lateral, y); }
  double heading(double t) const { return cl->heading(s_at(t)) + (dir < 0 ? kPi : 0.0); }
};

Quatd frame_rotation(V3 ax) { return heading_quat(std::atan2(ax.z, ax.x)); }

struct CatalogueEntry {
  VehicleModel model;
  int body_mesh = -1;
  int wheel_mesh = -1;
};

struct LaneInfo {
  double lateral = 0;
  int dir = 1;
  double width = 3.5;
  bool rightmost = false;   // kerb-side lane of its direction (buses, trucks, bicycles)
  bool ego_lane = false;
  double speed = 0;         // lane speed, m/s
};

// Drops meshes no node uses and materials no kept mesh uses, renumbering the rest.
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

class Generator {
 public:
  explicit Generator(const ProceduralSceneOptions& o) : opt_(o), rng_(hash_string(scene_kind_name(o.kind), o.seed)) {
    if (!(o.duration_s > 0) || o.duration_s > 600) throw Error("scene: duration must be in (0, 600] s");
    if (!(o.key_interval_s > 0)) throw Error("scene: key interval must be positive");
    T_ = o.duration_s;
    R_ = o.ranges ? *o.ranges : default_scene_ranges(o.kind);
    scene_.generator = "r2s2 procedural scene";
    anim_.name = "traffic";
  }

  ProceduralScene run();

 private:
  // ---- scene assembly
  int add_mesh(SceneMesh m) {
    scene_.meshes.push_back(std::move(m));
    return static_cast<int>(scene_.meshes.size()) - 1;
  }
  int cached_mesh(const std::string& key, const std::function<SceneMesh()>& make) {
    auto it = mesh_cache_.find(key);
    if (it != mesh_cache_.end()) return it->second;
    int i = add_mesh(make());
    mesh_cache_.emplace(key, i);
    return i;
  }
  int add_node(SceneNode n, bool root) {
    scene_.nodes.push_back(std::move(n));
    int i = static_cast<int>(scene_.nodes.size()) - 1;
    if (root) scene_.root_nodes.push_back(i);
    return i;
  }
  json object_extras(const std::string& cls, const std::string& role) {
    counts_[cls]++;
    return {{"id", next_id_++}, {"class", cls}, {"role", role}};
  }
  int add_static(const std::string& cls, int mesh, V3 pos, double heading, V3 scale = {1, 1, 1}, json extra = json::object()) {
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
  int material(const std::string& name, const std::string& cls, std::array<double, 3> colour, double metallic, double pbr_rough);
  void make_palette();

  // ---- actors
  void key_times(const LanePath& p, std::vector<double>& times) const;
  int place_vehicle(const CatalogueEntry& v, const LanePath& p, const std::string& role, int lane_index);
  int place_person(const LanePath& p, double height, const std::string& role);
  void spin_wheel(int node, double omega);
  void swing_limb(int node, double freq, double amplitude, double phase);
  void build_catalogue(Rng& rng);
  const CatalogueEntry& pick_vehicle(Rng& rng, bool moving, bool rightmost, bool highway);
  void fill_lane(Rng& rng, const LaneInfo& lane, int lane_index, double density_per_km);

  // ---- layout
  void build_urban();
  void build_highway();
  void place_ego();
  void building_row(Rng& rng, V3 start, V3 along, double length, bool downtown);
  void sidewalk_furniture(Rng& rng, int side, double s0, double s1, bool tree_pits);

  ProceduralSceneOptions opt_;
  SceneRanges R_;
  Rng rng_;
  double T_ = 10;
  SceneDescription scene_;
  SceneAnimation anim_;
  Palette pal_;
  std::map<std::string, int> mesh_cache_;
  std::map<std::string, int> counts_;
  int next_id_ = 1;
  int moving_ = 0, parked_ = 0;
  json draws_ = json::object();

  Centreline road_;
  double s_min_ = -60, s_max_ = 200;
  std::vector<LaneInfo> lanes_;
  double ego_speed_ = 0, ego_lateral_ = 0, radar_height_ = 0.5, radar_pitch_deg_ = 0, radar_yaw_deg_ = 0;
  bool ego_stationary_ = false;
  double kerb_height_ = 0.15;
  double intersection_s_ = 0, intersection_half_ = 0;
  bool has_intersection_ = false;
  std::vector<CatalogueEntry> cars_, vans_, trucks_, semis_, buses_, motorbikes_, bicycles_, cyclists_;
  HumanModel human_;
  int human_body_ = -1, human_leg_ = -1, human_arm_ = -1;
  std::vector<int> tree_meshes_, bush_meshes_;
  MeshBuilder road_mesh_, rail_mesh_;
};

int Generator::material(const std::string& name, const std::string& cls, std::array<double, 3> colour, double metallic,
                        double pbr_rough) {
  Rng r = rng_.fork("material/" + name);
  const MaterialClass& c = material_class(cls);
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

void Generator::key_times(const LanePath& p, std::vector<double>& times) const {
  times.clear();
  if (std::abs(p.cl->curvature) < 1e-12 || p.speed == 0) {
    times = {0.0, T_};
    return;
  }
  const int n = std::max(1, static_cast<int>(std::ceil(T_ / opt_.key_interval_s)));
  for (int i = 0; i <= n; ++i) times.push_back(T_ * i / n);
}

void Generator::spin_wheel(int node, double omega) {
  // Keys every 120 degrees of rotation: LINEAR slerp takes the short arc, so steps must stay under 180.
  const double step = 2.0 * kPi / 3.0;
  const double dt = step / omega;
  AnimationTrack t;
  t.node = node;
  t.path = AnimationPath::Rotation;
  const int n = static_cast<int>(std::ceil(T_ / dt));
  for (int i = 0; i <= n; ++i) {
    const double time = std::min(T_, i * dt);
    if (!t.times.empty() && static_cast<float>(time) <= static_cast<float>(t.times.back())) continue;
    t.times.push_back(time);
    // Rolling forward (local -Z) turns the wheel negatively about +X.
    Quatd q = axis_angle({1, 0, 0}, -omega * time);
    t.values.insert(t.values.end(), q.begin(), q.end());
  }
  anim_.tracks.push_back(std::move(t));
}

void Generator::swing_limb(int node, double freq, double amplitude, double phase) {
  AnimationTrack t;
  t.node = node;
  t.path = AnimationPath::Rotation;
  const int per_cycle = 8;
  const int n = std::max(2, static_cast<int>(std::ceil(T_ * freq * per_cycle)));
  for (int i = 0; i <= n; ++i) {
    const double time = T_ * i / n;
    Quatd q = axis_angle({1, 0, 0}, amplitude * std::sin(2 * kPi * freq * time + phase));
    t.times.push_back(time);
    t.values.insert(t.values.end(), q.begin(), q.end());
  }
  anim_.tracks.push_back(std::move(t));
}

// Translation (and, if `rotate`, heading) keys along a lane path; `local` (optional) is a fixed rotation
// applied after the heading, as for a sensor mounted at a yaw and pitch.
void add_path_tracks(SceneAnimation& anim, int node, const LanePath& p, const std::vector<double>& times, bool rotate,
                     const Quatd* local = nullptr) {
  AnimationTrack tr, rot;
  tr.node = rot.node = node;
  tr.path = AnimationPath::Translation;
  rot.path = AnimationPath::Rotation;
  tr.times = rot.times = times;
  for (double t : times) {
    V3 x = p.position(t);
    tr.values.insert(tr.values.end(), {x.x, x.y, x.z});
    const Quatd heading = heading_quat(p.heading(t));
    const Quatd q = local ? quat_multiply(heading, *local) : heading;
    rot.values.insert(rot.values.end(), q.begin(), q.end());
  }
  anim.tracks.push_back(std::move(tr));
  if (rotate) anim.tracks.push_back(std::move(rot));
}

int Generator::place_vehicle(const CatalogueEntry& v, const LanePath& p, const std::string& role, int lane_index) {
  const bool moving = role == "moving";
  SceneNode n;
  n.name = v.model.cls + "_" + std::to_string(next_id_);
  n.mesh = v.body_mesh;
  V3 x0 = p.position(0);
  n.translation = {x0.x, x0.y, x0.z};
  n.rotation = heading_quat(p.heading(0));
  json e = object_extras(v.model.cls, role);
  e["size_m"] = {v.model.width, v.model.height, v.model.length};
  e["speed_mps"] = moving ? p.speed : 0.0;
  e["wheel_radius_m"] = v.model.wheel_radius;
  if (lane_index >= 0) e["lane"] = lane_index;
  n.extras_json = e.dump();
  const int node = add_node(std::move(n), true);
  for (std::size_t i = 0; i < v.model.wheels.size(); ++i) {
    SceneNode w;
    w.name = scene_.nodes[static_cast<std::size_t>(node)].name + "_wheel" + std::to_string(i);
    w.mesh = v.wheel_mesh;
    w.translation = {v.model.wheels[i].x, v.model.wheels[i].y, v.model.wheels[i].z};
    w.scale = {v.model.wheel_width_scale[i], 1, 1};
    const int wi = add_node(std::move(w), false);
    scene_.nodes[static_cast<std::size_t>(node)].children.push_back(wi);
    if (moving && opt_.wheel_spin && p.speed > 0) spin_wheel(wi, p.speed / v.model.wheel_radius);
  }
  if (moving && p.speed > 0) {
    std::vector<double> times;
    key_times(p, times);
    add_path_tracks(anim_, node, p, times, std::abs(p.cl->curvature) > 1e-12);
    ++moving_;
  } else if (role == "parked") {
    ++parked_;
  }
  return node;
}

int Generator::place_person(const LanePath& p, double height, const std::string& role) {
  const bool moving = role == "moving" && p.speed > 0;
  const double scale = height / 1.75;
  SceneNode n;
  n.name = "pedestrian_" + std::to_string(next_id_);
  n.mesh = human_body_;
  V3 x0 = p.position(0);
  n.translation = {x0.x, x0.y, x0.z};
  n.rotation = heading_quat(p.heading(0));
  n.scale = {scale, scale, scale};
  json e = object_extras("pedestrian", moving ? "moving" : "static");
  e["size_m"] = {0.5 * scale, height, 0.35 * scale};
  e["speed_mps"] = moving ? p.speed : 0.0;
  n.extras_json = e.dump();
  const int node = add_node(std::move(n), true);
  const double stride = height * std::clamp(0.8 + 0.25 * (p.speed - 1.4), 0.7, 1.3);  // m per gait cycle
  const double freq = p.speed / stride;
  const double amp = (p.speed > 2.2 ? 35.0 : 25.0) * kPi / 180.0;
  const double phase = rng_.fork("gait/" + std::to_string(node)).uniform(0, 2 * kPi);
  struct Limb {
    V3 pivot;
    int mesh;
    double amp;
    double phase;
  };
  const Limb limbs[] = {{human_.hip_left, human_leg_, amp, phase},
                        {human_.hip_right, human_leg_, amp, phase + kPi},
                        {human_.shoulder_left, human_arm_, 0.7 * amp, phase + kPi},
                        {human_.shoulder_right, human_arm_, 0.7 * amp, phase}};
  const char* names[] = {"_leg_l", "_leg_r", "_arm_l", "_arm_r"};
  for (int i = 0; i < 4; ++i) {
    SceneNode l;
    l.name = scene_.nodes[static_cast<std::size_t>(node)].name + names[i];
    l.mesh = limbs[i].mesh;
    l.translation = {limbs[i].pivot.x, limbs[i].pivot.y, limbs[i].pivot.z};
    const int li = add_node(std::move(l), false);
    scene_.nodes[static_cast<std::size_t>(node)].children.push_back(li);
    if (moving && opt_.limb_motion) swing_limb(li, freq, limbs[i].amp, limbs[i].phase);
  }
  if (moving) {
    std::vector<double> times;
    key_times(p, times);
    add_path_tracks(anim_, node, p, times, std::abs(p.cl->curvature) > 1e-12);
    ++moving_;
  }
  return node;
}

void Generator::build_catalogue(Rng& rng) {
  auto add = [&](VehicleModel m, std::vector<CatalogueEntry>& list) {
    const std::string suffix = "_" + std::to_string(list.size());
    m.body.name += suffix;
    m.wheel.name += suffix;
    CatalogueEntry e;
    e.body_mesh = add_mesh(m.body);
    e.wheel_mesh = add_mesh(m.wheel);
    e.model = std::move(m);
    list.push_back(std::move(e));
  };
  const bool hw = opt_.kind == SceneKind::Highway;
  auto paint = [&]() { return rng.pick(pal_.car_paint); };
  for (int i = 0; i < 6; ++i)
    add(make_car(rng, pal_, i % 3 == 0 ? CarStyle::Sedan : (i % 3 == 1 ? CarStyle::Hatchback : CarStyle::Suv), paint()), cars_);
  for (int i = 0; i < 2; ++i) add(make_van(rng, pal_, paint()), vans_);
  for (int i = 0; i < 2; ++i) add(make_truck(rng, pal_, paint(), false), trucks_);
  if (hw) add(make_truck(rng, pal_, paint(), true), semis_);
  add(make_bus(rng, pal_, paint()), buses_);
  for (int i = 0; i < 2; ++i) add(make_motorbike(rng, pal_, paint(), true), motorbikes_);
  if (!hw) {
    add(make_motorbike(rng, pal_, paint(), false), motorbikes_);  // parked: index 2
    for (int i = 0; i < 2; ++i) add(make_bicycle(rng, pal_, paint(), false), bicycles_);
    for (int i = 0; i < 2; ++i) add(make_bicycle(rng, pal_, paint(), true), cyclists_);
    human_ = make_human(pal_);
    human_body_ = add_mesh(human_.body);
    human_leg_ = add_mesh(human_.leg);
    human_arm_ = add_mesh(human_.arm);
  }
  for (int i = 0; i < 4; ++i) tree_meshes_.push_back(add_mesh(make_tree(rng, pal_, "tree_" + std::to_string(i))));
  for (int i = 0; i < 3; ++i) bush_meshes_.push_back(add_mesh(make_bush(rng, pal_, "bush_" + std::to_string(i))));
}

// Vehicle mix by class (cumulative shares); heavy vehicles keep to the kerb-side lane.
const CatalogueEntry& Generator::pick_vehicle(Rng& rng, bool moving, bool rightmost, bool highway) {
  const double u = rng.uniform();
  const auto& bike = motorbikes_[static_cast<std::size_t>(rng.integer(0, 1))];
  if (highway) {
    if (rightmost) {
      if (u < 0.12) return rng.pick(semis_);
      if (u < 0.24) return rng.pick(trucks_);
      if (u < 0.27) return rng.pick(buses_);
      if (u < 0.29) return bike;
      if (u < 0.40) return rng.pick(vans_);
      return rng.pick(cars_);
    }
    if (u < 0.04) return rng.pick(trucks_);
    if (u < 0.05) return rng.pick(buses_);
    if (u < 0.08) return bike;
    if (u < 0.18) return rng.pick(vans_);
    return rng.pick(cars_);
  }
  if (!moving) {
    if (u < 0.12) return rng.pick(vans_);
    if (u < 0.14) return rng.pick(trucks_);
    if (u < 0.18) return motorbikes_.back();
    return rng.pick(cars_);
  }
  if (rightmost) {
    if (u < 0.06) return rng.pick(buses_);
    if (u < 0.11) return rng.pick(trucks_);
    if (u < 0.16) return bike;
    if (u < 0.28) return rng.pick(vans_);
    return rng.pick(cars_);
  }
  if (u < 0.02) return rng.pick(trucks_);
  if (u < 0.08) return bike;
  if (u < 0.20) return rng.pick(vans_);
  return rng.pick(cars_);
}

// Fills one lane with a traffic stream: spacing from the density, speeds around the lane speed, then
// followers are slowed so that no one closes on the vehicle ahead within the scene.
void Generator::fill_lane(Rng& rng, const LaneInfo& lane, int lane_index, double density) {
  const bool hw = opt_.kind == SceneKind::Highway;
  struct Car {
    const CatalogueEntry* e;
    double s;  // centre at t = 0
    double v;
    bool ego;
  };
  std::vector<Car> cars;
  const double v_max = lane.speed * 1.1 + 1;
  const double lo = s_min_ - v_max * T_ - 20, hi = s_max_ + v_max * T_ + 20;
  const double mean_spacing = 1000.0 / std::max(density, 1e-3);
  const bool stopped_lane = lane.ego_lane && ego_stationary_;
  double front = (stopped_lane ? s_min_ : lo) + rng.uniform(0, stopped_lane ? 3.0 : mean_spacing);
  // A stopped ego lane is a queue up to the intersection stop line (or a short way past the ego).
  const double end = stopped_lane ? (has_intersection_ ? intersection_s_ - intersection_half_ - 1.5 : rng.uniform(15, 60)) : hi;
  while (true) {
    const CatalogueEntry& e = pick_vehicle(rng, true, lane.rightmost, hw);
    if (front + e.model.length > end) break;
    double v = lane.speed * rng.uniform(0.9, 1.1);
    if (e.model.cls == "bus") v = std::min(v, hw ? 26.0 : 11.0);
    if (e.model.cls == "truck") v = std::min(v, hw ? 25.0 : 12.0);
    cars.push_back({&e, front + 0.5 * e.model.length, stopped_lane ? 0.0 : v, false});
    const double min_gap = stopped_lane ? rng.uniform(1.5, 3.5) : 2.0 + 0.9 * lane.speed;
    const double gap = stopped_lane ? min_gap : min_gap + mean_spacing * (-std::log(std::max(1e-9, 1.0 - rng.uniform())));
    front += e.model.length + gap;
  }
  // Travel order: leaders first.
  std::sort(cars.begin(), cars.end(), [&](const Car& a, const Car& b) { return a.s * lane.dir > b.s * lane.dir; });
  if (lane.ego_lane) {
    // Clear a slot around the ego (s = 0), keep it as a fixed-speed member of the lane.
    const double ego_half = 0.5 * kEgoLength, clear = stopped_lane ? 2.0 : 4.0 + 0.9 * ego_speed_;
    cars.erase(std::remove_if(cars.begin(), cars.end(),
                              [&](const Car& c) {
                                return std::abs(c.s) < ego_half + 0.5 * c.e->model.length + clear;
                              }),
               cars.end());
    for (auto& c : cars)
      if (c.s * lane.dir > 0 && !stopped_lane) c.v = std::max(c.v, ego_speed_ * rng.uniform(1.0, 1.12));
    Car ego{nullptr, 0.0, ego_speed_, true};
    auto pos = std::find_if(cars.begin(), cars.end(), [&](const Car& c) { return c.s * lane.dir < 0; });
    cars.insert(pos, ego);
  }
  const double stretch = road_.lane_stretch(lane.lateral);
  for (std::size_t i = 1; i < cars.size(); ++i) {
    Car& f = cars[i];
    const Car& l = cars[i - 1];
    if (f.ego) continue;
    const double lf = f.e->model.length, ll = l.ego ? kEgoLength : l.e->model.length;
    const double gap0 = std::abs(l.s - f.s) * stretch - 0.5 * (lf + ll);
    const double slack = (gap0 - 2.0) / T_;
    f.v = std::max(0.0, std::min(f.v, l.v + slack));
  }
  for (const auto& c : cars) {
    if (c.ego) continue;
    LanePath p{&road_, lane.lateral, lane.dir, c.s, c.v, 0.0};
    // Keep only vehicles that are on the modelled road at some time of the scene.
    const double sa = p.s_at(0), sb = p.s_at(T_);
    if (std::max(sa, sb) < s_min_ || std::min(sa, sb) > s_max_) continue;
    place_vehicle(*c.e, p, c.v > 0 ? "moving" : "stopped", lane_index);
  }
}

void Generator::place_ego() {
  Rng r = rng_.fork("ego/mount");
  radar_height_ = opt_.radar_height_m ? *opt_.radar_height_m : draw(r, R_.radar_height_m);
  radar_pitch_deg_ = opt_.radar_pitch_deg ? *opt_.radar_pitch_deg : draw(r, R_.radar_pitch_deg);
  radar_yaw_deg_ = draw(r, R_.radar_yaw_deg);
  if (!(radar_height_ > 0)) throw Error("scene: radar height must be positive");
  LanePath p{&road_, ego_lateral_, 1, 0.0, ego_speed_, radar_height_};
  const bool curved = std::abs(road_.curvature) > 1e-12 && ego_speed_ > 0;
  const Quatd mount = quat_multiply(axis_angle({0, 1, 0}, -radar_yaw_deg_ * kPi / 180),
                                    axis_angle({1, 0, 0}, radar_pitch_deg_ * kPi / 180));
  auto add_sensor = [&](const std::string& name, double height, const Quatd& local, int camera, const json& extras) {
    LanePath q = p;
    q.y = height;
    SceneNode n;
    n.name = name;
    n.camera = camera;
    V3 x0 = q.position(0);
    n.translation = {x0.x, x0.y, x0.z};
    n.rotation = quat_multiply(heading_quat(q.heading(0)), local);
    n.extras_json = extras.dump();
    const int node = add_node(std::move(n), true);
    if (ego_speed_ > 0) {
      std::vector<double> times;
      key_times(q, times);
      add_path_tracks(anim_, node, q, times, curved, &local);
    }
  };
  // The ego occupies a car-sized slot of its lane around the radar (lane -1: on the shoulder).
  int ego_lane = -1;
  for (std::size_t i = 0; i < lanes_.size(); ++i)
    if (lanes_[i].ego_lane) ego_lane = static_cast<int>(i);
  json radar = {{"sensor", "radar"}, {"role", ego_speed_ > 0 ? "moving" : "static"}, {"speed_mps", ego_speed_},
                {"height_m", radar_height_}, {"pitch_deg", radar_pitch_deg_}, {"yaw_deg", radar_yaw_deg_},
                {"lane", ego_lane}, {"size_m", {1.9, 1.5, kEgoLength}}};
  add_sensor("radar", radar_height_, mount, -1, radar);
  if (opt_.camera) {
    SceneCamera cam;
    cam.name = "camera";
    cam.yfov_rad = 50.0 * kPi / 180.0;
    cam.aspect_ratio = 16.0 / 9.0;
    cam.znear_m = 0.1;
    cam.zfar_m = 500.0;
    scene_.cameras.push_back(cam);
    json c = {{"sensor", "camera"}, {"role", ego_speed_ > 0 ? "moving" : "static"}, {"speed_mps", ego_speed_}, {"height_m", 1.4}};
    add_sensor("camera", 1.4, axis_angle({1, 0, 0}, -2.0 * kPi / 180), 0, c);
  }
}

void Generator::building_row(Rng& rng, V3 start, V3 along, double length, bool downtown) {
  double x = rng.uniform(0, 3);
  int i = 0;
  while (x < length - 6) {
    const double w = std::min(length - x, rng.uniform(8, 28));
    if (w < 6) break;
    BuildingParams bp = draw_building(rng, pal_, w, downtown);
    const std::string name = "building_" + std::to_string(next_id_);
    const int mesh = add_mesh(make_building(rng, pal_, bp, name));
    const double H = bp.ground_floor_height + (bp.floors - 1) * bp.floor_height;
    V3 pos = start + along * x;
    SceneNode n;
    n.name = name;
    n.mesh = mesh;
    n.translation = {pos.x, pos.y, pos.z};
    n.rotation = frame_rotation(along);
    json e = object_extras("building", "static");
    e["size_m"] = {bp.width, H, bp.depth};
    e["floors"] = bp.floors;
    e["curtain_wall"] = bp.curtain_wall;
    n.extras_json = e.dump();
    add_node(std::move(n), true);
    x += w + (rng.chance(0.3) ? rng.uniform(1.0, 5.0) : 0.0);
    ++i;
  }
}

void Generator::sidewalk_furniture(Rng& rng, int side, double s0, double s1, bool tree_pits) {
  // side: +1 right of the road (x > 0 at s = 0), -1 left. Furniture faces the road.
  const double kerb = side > 0 ? draws_["urban"]["kerb_right"].get<double>() : draws_["urban"]["kerb_left"].get<double>();
  const double walk = draws_["urban"]["sidewalk_width"].get<double>();
  const double clutter = draws_["clutter_density"].get<double>();
  const double y = kerb_height_;
  auto at = [&](double s, double off) { return road_.point(s, side * (kerb + off), y); };
  // Street lamps at the kerb, arms over the road.
  const double lamp_pitch = rng.uniform(25, 40) / clutter;
  for (double s = s0 + rng.uniform(2, lamp_pitch); s < s1 - 2; s += lamp_pitch) {
    const int mesh = cached_mesh("lamp", [&] { return make_street_lamp(rng, pal_, 1.8); });
    add_static("street_lamp", mesh, at(s, 0.5), side > 0 ? 0.0 : kPi);
  }
  // Trees in pits at the kerb when the sidewalk is wide enough.
  if (tree_pits) {
    const double pitch = rng.uniform(8, 16) / clutter;
    for (double s = s0 + rng.uniform(3, pitch); s < s1 - 3; s += pitch * rng.uniform(0.8, 1.2)) {
      const double sc = rng.uniform(0.8, 1.2);
      add_static("tree", rng.pick(tree_meshes_), at(s, 1.2), rng.uniform(0, 2 * kPi), {sc, rng.uniform(0.85, 1.15), sc});
    }
  }
  // Signs, bins, hydrants, bollards, benches.
  const int n_items = static_cast<int>(std::round((s1 - s0) / 12.0 * clutter));
  for (int i = 0; i < n_items; ++i) {
    const double s = rng.uniform(s0 + 1, s1 - 1);
    const double u = rng.uniform();
    if (u < 0.3) {
      const auto shape = static_cast<SignShape>(rng.integer(0, 3));
      const std::string key = "sign" + std::to_string(static_cast<int>(shape));
      const int mesh = cached_mesh(key, [&] { return make_sign(pal_, shape, 0.7, 2.6); });
      // Signs face oncoming traffic of their side: right side faces +Z (toward the ego).
      add_static("sign", mesh, at(s, 0.4), side > 0 ? 0.0 : kPi);
    } else if (u < 0.5) {
      add_static("bin", cached_mesh("bin", [&] { return make_bin(pal_); }), at(s, walk - 0.5), 0);
    } else if (u < 0.6) {
      add_static("hydrant", cached_mesh("hydrant", [&] { return make_hydrant(pal_); }), at(s, 0.6), 0);
    } else if (u < 0.8) {
      const int mesh = cached_mesh("bollard", [&] { return make_bollard(pal_, false); });
      for (int k = 0; k < 3; ++k) add_static("bollard", mesh, at(s + 1.5 * k, 0.35), 0);
    } else if (u < 0.9) {
      // The sitter looks along local -Z: toward the road.
      add_static("bench", cached_mesh("bench", [&] { return make_bench(pal_); }), at(s, walk - 0.6), side > 0 ? -kPi / 2 : kPi / 2);
    } else {
      // Bike rack with a few parked bicycles.
      const int hoops = rng.integer(2, 5);
      const int rack = cached_mesh("rack" + std::to_string(hoops), [&] { return make_bike_rack(pal_, hoops, kBikeRackPitch); });
      // A rail of hoops along the road by the buildings, bicycles parked beside it, out of the walkers' way.
      add_static("bike_rack", rack, at(s, walk - 0.7), -kPi / 2);
      for (int k = 0; k < hoops; ++k) {
        if (!rng.chance(0.7)) continue;
        const CatalogueEntry& b = rng.pick(bicycles_);
        LanePath p{&road_, side * (kerb + walk - 0.3), rng.chance(0.5) ? 1 : -1, s + kBikeRackPitch * k, 0.0, y};
        place_vehicle(b, p, "parked", -1);
      }
    }
  }
}

void Generator::build_urban() {
  Rng r = rng_.fork("layout");
  json u;
  const double lane_w = r.uniform(3.0, 3.5);
  const int lanes_per_dir = r.chance(0.4) ? 1 : 2;
  const bool raised_median = r.chance(0.35);
  const double median = raised_median ? r.uniform(1.5, 4.0) : 0.3;
  const bool bike_lane = r.chance(0.45);
  const bool parking_right = r.chance(0.85), parking_left = r.chance(0.75);
  const double park_w = r.uniform(2.1, 2.5), bike_w = 1.5;
  kerb_height_ = r.uniform(0.11, 0.16);
  const double walk = r.uniform(2.5, 5.0);
  const double setback_r = r.chance(0.5) ? 0.0 : r.uniform(1.0, 4.0), setback_l = r.chance(0.5) ? 0.0 : r.uniform(1.0, 4.0);
  const double hm = 0.5 * median;
  const double kerb_r = hm + lanes_per_dir * lane_w + (bike_lane ? bike_w : 0) + (parking_right ? park_w : 0);
  const double kerb_l = hm + lanes_per_dir * lane_w + (bike_lane ? bike_w : 0) + (parking_left ? park_w : 0);
  u["lane_width"] = lane_w, u["lanes_per_direction"] = lanes_per_dir, u["raised_median"] = raised_median;
  u["median_width"] = median, u["bike_lane"] = bike_lane, u["parking_right"] = parking_right;
  u["parking_left"] = parking_left, u["kerb_height"] = kerb_height_, u["sidewalk_width"] = walk;
  u["kerb_right"] = kerb_r, u["kerb_left"] = kerb_l, u["setback_right"] = setback_r, u["setback_left"] = setback_l;
  const bool downtown = r.chance(0.5);
  u["downtown"] = downtown;
  // Trees in pits at the kerb need a wide sidewalk.
  const bool trees_right = walk >= 3.5 && r.chance(0.7), trees_left = walk >= 3.5 && r.chance(0.7);
  u["kerb_trees_right"] = trees_right, u["kerb_trees_left"] = trees_left;
  draws_["urban"] = u;

  // Lanes: index 0.. from the centre outward on the right (ego direction), then the left.
  for (int i = 0; i < lanes_per_dir; ++i)
    lanes_.push_back({hm + (i + 0.5) * lane_w, 1, lane_w, i == lanes_per_dir - 1, false, 0});
  for (int i = 0; i < lanes_per_dir; ++i)
    lanes_.push_back({-(hm + (i + 0.5) * lane_w), -1, lane_w, i == lanes_per_dir - 1, false, 0});
  const int ego_lane = lanes_per_dir - 1;  // kerb-side lane
  lanes_[static_cast<std::size_t>(ego_lane)].ego_lane = true;
  ego_lateral_ = lanes_[static_cast<std::size_t>(ego_lane)].lateral;

  // Road extent: behind the ego, and well past the farthest the ego sees at the end of the scene.
  s_min_ = -60;
  s_max_ = ego_speed_ * T_ + 140;
  has_intersection_ = r.chance(0.75);
  const double side_w = r.uniform(7, 10);
  intersection_half_ = 0.5 * side_w + walk + 0.3;
  intersection_s_ = r.uniform(25, std::max(30.0, ego_speed_ * T_ + 60));
  draws_["intersection"] = has_intersection_ ? json{{"s", intersection_s_}, {"side_road_width", side_w}} : json(nullptr);

  // Carriageway, markings, median, kerbs, sidewalks.
  MeshBuilder& b = road_mesh_;
  sweep(b, pal_.asphalt, road_, s_min_, s_max_, rect(-kerb_l, kerb_r, -0.25, 0.0), 10);
  auto dashed = [&](double lat, double on, double off) {
    for (double s = s_min_; s < s_max_ - on; s += on + off) {
      if (has_intersection_ && std::abs(s - intersection_s_) < intersection_half_ + on) continue;
      sweep(b, pal_.road_paint, road_, s, s + on, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
    }
  };
  auto solid = [&](double lat) {
    if (!has_intersection_) {
      sweep(b, pal_.road_paint, road_, s_min_, s_max_, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
      return;
    }
    sweep(b, pal_.road_paint, road_, s_min_, intersection_s_ - intersection_half_, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
    sweep(b, pal_.road_paint, road_, intersection_s_ + intersection_half_, s_max_, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
  };
  for (int i = 1; i < lanes_per_dir; ++i) {
    dashed(hm + i * lane_w, 3, 6);
    dashed(-(hm + i * lane_w), 3, 6);
  }
  if (bike_lane) {
    solid(hm + lanes_per_dir * lane_w);
    solid(-(hm + lanes_per_dir * lane_w));
  }
  auto median_pieces = [&](double a, double c) {
    if (raised_median) {
      sweep(b, pal_.curb, road_, a, c, rect(-hm, -hm + 0.15, 0.0, kerb_height_), 10);
      sweep(b, pal_.curb, road_, a, c, rect(hm - 0.15, hm, 0.0, kerb_height_), 10);
      sweep(b, pal_.grass, road_, a, c, rect(-hm + 0.15, hm - 0.15, 0.0, kerb_height_ - 0.02), 10);
    } else {
      sweep(b, pal_.road_paint, road_, a, c, rect(-0.16, -0.04, 0.0, 0.004), 10);
      sweep(b, pal_.road_paint, road_, a, c, rect(0.04, 0.16, 0.0, 0.004), 10);
    }
  };
  std::vector<std::pair<double, double>> blocks;
  if (has_intersection_) {
    blocks = {{s_min_, intersection_s_ - intersection_half_}, {intersection_s_ + intersection_half_, s_max_}};
  } else {
    blocks = {{s_min_, s_max_}};
  }
  for (auto [a, c] : blocks) {
    median_pieces(a + (has_intersection_ && a > s_min_ ? 2.0 : 0.0), c - (has_intersection_ && c < s_max_ ? 2.0 : 0.0));
    for (int side : {1, -1}) {
      const double k = side > 0 ? kerb_r : kerb_l;
      const double setback = side > 0 ? setback_r : setback_l;
      const double s0 = side > 0 ? k : -(k + 0.15);
      sweep(b, pal_.curb, road_, a, c, rect(s0, s0 + 0.15, -0.1, kerb_height_), 10);
      const double w0 = side > 0 ? k + 0.15 : -(k + 0.15 + walk);
      sweep(b, pal_.sidewalk, road_, a, c, rect(w0, w0 + walk, -0.1, kerb_height_), 10);
      if (setback > 0.3) {
        const double g0 = side > 0 ? k + 0.15 + walk : -(k + 0.15 + walk + setback);
        sweep(b, pal_.grass, road_, a, c, rect(g0, g0 + setback, -0.1, kerb_height_ + 0.02), 10);
        // Front boundary: low wall, fence or hedge along the sidewalk.
        const double line = side * (k + 0.15 + walk + 0.15);
        const double u2 = r.uniform();
        if (u2 < 0.35) {
          sweep(b, r.chance(0.5) ? pal_.wall_brick : pal_.wall_concrete, road_, a + 1, c - 1,
                rect(line - 0.12, line + 0.12, kerb_height_, kerb_height_ + r.uniform(0.5, 1.3)), 10);
        } else if (u2 < 0.65) {
          const double h = r.uniform(0.9, 1.6);
          for (double s = a + 1; s < c - 1; s += 2.5)
            b.beam(pal_.galvanised, road_.point(s, line, kerb_height_), road_.point(s, line, kerb_height_ + h), 0.05, 0.05, {1, 0, 0});
          for (double hh : {0.15, h - 0.1})
            sweep(b, pal_.galvanised, road_, a + 1, c - 1, rect(line - 0.02, line + 0.02, kerb_height_ + hh - 0.03, kerb_height_ + hh), 10);
        } else {
          sweep(b, pal_.leaf, road_, a + 1, c - 1, rect(line - 0.4, line + 0.4, kerb_height_, kerb_height_ + r.uniform(0.8, 1.6)), 10);
        }
        for (double s = a + r.uniform(2, 8); s < c - 2; s += r.uniform(6, 15))
          add_static("bush", r.pick(bush_meshes_), road_.point(s, side * (k + 0.15 + walk + 0.5 * setback + 0.3), kerb_height_),
                     r.uniform(0, 2 * kPi));
      }
      // Buildings behind the sidewalk and front yard; the facade faces the road.
      const double line = k + 0.15 + walk + setback;
      if (side > 0)
        building_row(r, road_.point(a, line, kerb_height_), {0, 0, -1}, c - a, downtown);
      else
        building_row(r, road_.point(c, -line, kerb_height_), {0, 0, 1}, c - a, downtown);
      sidewalk_furniture(r, side, a, c, side > 0 ? trees_right : trees_left);
    }
    if (raised_median) {
      const double pitch = r.uniform(10, 20) / draws_["clutter_density"].get<double>();
      for (double s = a + r.uniform(3, 8); s < c - 3; s += pitch) {
        if (r.chance(0.5))
          add_static("tree", r.pick(tree_meshes_), road_.point(s, 0, kerb_height_), r.uniform(0, 2 * kPi));
        else
          add_static("bush", r.pick(bush_meshes_), road_.point(s, 0, kerb_height_), r.uniform(0, 2 * kPi), {0.7, 0.7, 0.7});
      }
    }
  }

  if (has_intersection_) {
    const double si = intersection_s_;
    const double hw = 0.5 * side_w;
    for (int side : {1, -1}) {
      const double k = side > 0 ? kerb_r : kerb_l;
      const double arm = 60;
      // Side road arm along +-X from the main road's kerb line.
      Centreline arm_cl;
      arm_cl.origin = road_.point(si, side * k);
      arm_cl.heading0 = side > 0 ? kPi / 2 : -kPi / 2;
      sweep(b, pal_.asphalt, arm_cl, 0, arm, rect(-hw, hw, -0.25, 0.0), 10);
      for (int e : {1, -1}) {
        const double l0 = e > 0 ? hw : -(hw + 0.15);
        sweep(b, pal_.curb, arm_cl, 0.15 + walk, arm, rect(l0, l0 + 0.15, -0.1, kerb_height_), 10);
        const double w0 = e > 0 ? hw + 0.15 : -(hw + 0.15 + walk);
        sweep(b, pal_.sidewalk, arm_cl, 0.15 + walk, arm, rect(w0, w0 + walk, -0.1, kerb_height_), 10);
        // Corner sidewalk squares join the main sidewalks.
        sweep(b, pal_.sidewalk, arm_cl, 0.0, 0.15 + walk, rect(e > 0 ? hw + 0.15 : -(hw + 0.15 + walk), e > 0 ? hw + 0.15 + walk : -(hw + 0.15), -0.1, kerb_height_), 10);
        // Buildings along the side road, beyond the main road's corner buildings.
        const double start = 0.15 + walk + 24;
        V3 along = {side > 0 ? 1.0 : -1.0, 0, 0};
        const double line = hw + 0.15 + walk;
        // Rows on the right of the arm run outward, rows on its left run back in, so facades face the road.
        V3 dir = e > 0 ? along : along * -1.0;
        V3 row_start = e > 0 ? arm_cl.point(start, e * line, kerb_height_) : arm_cl.point(arm, e * line, kerb_height_);
        building_row(r, row_start, dir, arm - start, downtown);
      }
      // Parked cars along the side road arm.
      for (double s = 0.15 + walk + 8; s < arm - 5; s += r.uniform(5.5, 9)) {
        if (!r.chance(0.5)) continue;
        const CatalogueEntry& c = pick_vehicle(r, false, true, false);
        LanePath p{&arm_cl, hw - 1.1, r.chance(0.5) ? 1 : -1, s, 0.0, 0.0};
        place_vehicle(c, p, "parked", -1);
      }
    }
    // Stop lines and zebra crossings on both approaches.
    for (int dir : {1, -1}) {
      const double edge = si - dir * intersection_half_;
      const double kerb = dir > 0 ? kerb_r : kerb_l;
      const double lat0 = dir > 0 ? hm : -kerb, lat1 = dir > 0 ? kerb : -hm;
      const double stop = edge - dir * 1.0;
      sweep(b, pal_.road_paint, road_, std::min(stop, stop - dir * 0.4), std::max(stop, stop - dir * 0.4),
            rect(lat0, lat1, 0.0, 0.004), 10);
      for (double lat = -kerb_l + 0.3; lat < kerb_r - 0.5; lat += 1.0) {
        const double z0 = edge + dir * 0.5, z1 = edge + dir * 3.5;
        sweep(b, pal_.road_paint, road_, std::min(z0, z1), std::max(z0, z1), rect(lat, lat + 0.5, 0.0, 0.004), 10);
      }
      (void)lat0;
    }
    // Traffic lights: mast arms over the approach lanes, pole lights on the far corners.
    const int mast = cached_mesh("mast_light", [&] { return make_traffic_light(pal_, 5.0); });
    const int pole = cached_mesh("pole_light", [&] { return make_traffic_light(pal_, 0.0); });
    add_static("traffic_light", mast, road_.point(si - intersection_half_ + 1.0, kerb_r + 0.5, kerb_height_), 0.0);
    add_static("traffic_light", mast, road_.point(si + intersection_half_ - 1.0, -(kerb_l + 0.5), kerb_height_), kPi);
    add_static("traffic_light", pole, road_.point(si + intersection_half_ - 1.0, kerb_r + 0.5, kerb_height_), 0.0);
    add_static("traffic_light", pole, road_.point(si - intersection_half_ + 1.0, -(kerb_l + 0.5), kerb_height_), kPi);
    if (raised_median)
      add_static("traffic_light", pole, road_.point(si - intersection_half_ - 2.0, 0, kerb_height_), 0.0);
  }

  // Parking lanes: parked vehicles by occupancy, a construction zone now and then.
  Rng pr = rng_.fork("parking");
  const double occupancy = draw(pr, R_.parking_occupancy);
  draws_["parking_occupancy"] = occupancy;
  for (int side : {1, -1}) {
    if (!(side > 0 ? parking_right : parking_left)) continue;
    const double k = side > 0 ? kerb_r : kerb_l;
    const double lat = side * (k - 0.5 * park_w);
    const int dir = side;  // parked with the traffic of that side
    for (auto [a, c] : blocks) {
      double s = a + pr.uniform(1, 4);
      bool construction_done = false;
      while (s < c - 6) {
        const CatalogueEntry& e = pick_vehicle(pr, false, true, false);
        const double len = e.model.length;
        if (!construction_done && pr.chance(0.02 * draws_["clutter_density"].get<double>())) {
          // Construction zone: concrete barriers along the parking lane.
          construction_done = true;
          for (int i = 0; i < 4 && s < c - 4; ++i) {
            const int seg = cached_mesh("jersey", [&] {
              MeshBuilder jb;
              jb.prism_x(pal_.barrier_concrete, {{-1.5, 0}, {1.5, 0}, {1.5, 0.08}, {1.5, 0.8}, {-1.5, 0.8}, {-1.5, 0.08}},
                         -0.15, 0.15);
              jb.prism_x(pal_.barrier_concrete, {{-1.5, 0}, {1.5, 0}, {1.5, 0.08}, {-1.5, 0.08}}, -0.3, 0.3);
              return jb.finish("barrier_segment");
            });
            add_static("barrier", seg, road_.point(s + 1.5, lat, 0.0), 0.0);
            s += 3.05;
          }
          continue;
        }
        if (pr.chance(occupancy)) {
          LanePath p{&road_, lat + side * pr.uniform(-0.15, 0.1), dir, s + 0.5 * len, 0.0, 0.0};
          place_vehicle(e, p, "parked", -1);
        }
        s += len + pr.uniform(0.8, 2.5);
      }
    }
  }
  // A bus stop on the right.
  if (pr.chance(0.5)) {
    const double s = pr.uniform(20, std::max(25.0, s_max_ - 30));
    bool clear = !has_intersection_ || std::abs(s - intersection_s_) > intersection_half_ + 4;
    if (clear) {
      add_static("bus_shelter", cached_mesh("shelter", [&] { return make_bus_shelter(pal_); }),
                 road_.point(s, kerb_r + 0.15 + walk - 1.0, kerb_height_), -kPi / 2);
      add_static("sign", cached_mesh("sign3", [&] { return make_sign(pal_, SignShape::Circle, 0.6, 2.8); }),
                 road_.point(s - 3, kerb_r + 0.5, kerb_height_), 0.0);
    }
  }

  // Moving traffic.
  Rng tr = rng_.fork("traffic");
  const double density = opt_.traffic_density_per_km ? *opt_.traffic_density_per_km : draw(tr, R_.traffic_density_per_km);
  draws_["traffic_density_per_km"] = density;
  json lane_speeds = json::array();
  for (std::size_t i = 0; i < lanes_.size(); ++i) {
    lanes_[i].speed = draw(tr, R_.vehicle_speed_mps);
    lane_speeds.push_back(lanes_[i].speed);
  }
  draws_["lane_speeds_mps"] = lane_speeds;
  for (std::size_t i = 0; i < lanes_.size(); ++i) fill_lane(tr, lanes_[i], static_cast<int>(i), density);

  // Cyclists in bike lanes.
  Rng cr = rng_.fork("cyclists");
  const double cyc = draw(cr, R_.cyclist_density_per_100m);
  draws_["cyclist_density_per_100m"] = cyc;
  if (bike_lane) {
    for (int side : {1, -1}) {
      const double lat = side * (hm + lanes_per_dir * lane_w + 0.5 * bike_w);
      const double v = draw(cr, R_.cyclist_speed_mps);
      const int n = static_cast<int>(std::round(0.5 * cyc * (s_max_ - s_min_) / 100.0));
      // One speed per bike lane keeps the riders from running into each other.
      std::vector<double> starts;
      for (int i = 0; i < n; ++i) starts.push_back(cr.uniform(s_min_ + v * T_, s_max_ - v * T_));
      std::sort(starts.begin(), starts.end());
      double last = -1e9;
      for (double s0 : starts) {
        if (s0 - last < 4) continue;
        last = s0;
        LanePath p{&road_, lat, side, s0, v * cr.uniform(0.97, 1.0), 0.0};
        place_vehicle(cr.pick(cyclists_), p, "moving", -1);
      }
    }
  }

  // Pedestrians on the sidewalks, within a block for the whole scene.
  Rng ped = rng_.fork("pedestrians");
  const double pd = opt_.pedestrian_density_per_100m ? *opt_.pedestrian_density_per_100m : draw(ped, R_.pedestrian_density_per_100m);
  draws_["pedestrian_density_per_100m"] = pd;
  for (auto [a, c] : blocks)
    for (int side : {1, -1}) {
      const double k = side > 0 ? kerb_r : kerb_l;
      const int n = static_cast<int>(std::round(pd * (c - a) / 100.0));
      // Walkers of one side share their offsets in two files (one per direction) to avoid collisions.
      for (int i = 0; i < n; ++i) {
        const int dir = ped.chance(0.5) ? 1 : -1;
        double v = draw(ped, R_.pedestrian_speed_mps);
        const double u2 = ped.uniform();
        if (u2 < 0.12) v = 0;
        else if (u2 < 0.2) v = ped.uniform(2.5, 3.5);
        const double travel = v * T_;
        if (c - a < travel + 4) continue;
        const double s_start = dir > 0 ? ped.uniform(a + 1, c - 1 - travel) : ped.uniform(a + 1 + travel, c - 1);
        // The walkers' corridor (offsets from the kerb line) stays clear of the kerb-side poles and trees
        // and of the benches, bins and racks by the buildings: one file per direction.
        const bool trees = side > 0 ? trees_right : trees_left;
        const double c0 = trees ? 1.6 : 0.9, c1 = std::max(c0 + 0.3, walk - 0.95);
        const double file = c1 - c0 < 0.6 ? 0.5 : (dir > 0 ? 0.25 : 0.75);
        const double off = c0 + (c1 - c0) * (file + ped.uniform(-0.1, 0.1));
        LanePath p{&road_, side * (k + off), dir, s_start, v, kerb_height_};
        const double h = ped.chance(0.1) ? ped.uniform(1.1, 1.45) : ped.uniform(1.55, 1.95);
        place_person(p, h, v > 0 ? "moving" : "static");
      }
    }
}

void Generator::build_highway() {
  Rng r = rng_.fork("layout");
  json h;
  const int lanes = r.integer(2, 4);
  const double lane_w = r.uniform(3.5, 3.75);
  const bool barrier_median = r.chance(0.55);
  const double median = barrier_median ? r.uniform(0.8, 1.6) : r.uniform(4.0, 12.0);
  const double inner = r.uniform(0.5, 1.0), outer = r.uniform(2.5, 3.2);
  const bool rail_outer = r.chance(0.75);
  const bool noise_wall = r.chance(0.4);
  const double verge = r.uniform(3, 8);
  h["lanes_per_direction"] = lanes, h["lane_width"] = lane_w, h["barrier_median"] = barrier_median;
  h["median_width"] = median, h["inner_shoulder"] = inner, h["outer_shoulder"] = outer;
  h["outer_guardrail"] = rail_outer, h["noise_wall"] = noise_wall, h["verge_width"] = verge;
  const double k = R_.road_curvature_per_km.max > R_.road_curvature_per_km.min && r.chance(0.7)
                       ? draw(r, R_.road_curvature_per_km) / 1000.0
                       : 0.0;
  road_.curvature = k;
  h["curvature_per_km"] = k * 1000.0;
  draws_["highway"] = h;
  const double hm = 0.5 * median;
  const double edge = hm + inner + lanes * lane_w;  // outer edge of the outer lane
  const double pave = edge + outer;
  for (int i = 0; i < lanes; ++i) lanes_.push_back({hm + inner + (i + 0.5) * lane_w, 1, lane_w, i == lanes - 1, false, 0});
  for (int i = 0; i < lanes; ++i) lanes_.push_back({-(hm + inner + (i + 0.5) * lane_w), -1, lane_w, i == lanes - 1, false, 0});
  if (ego_stationary_) {
    ego_lateral_ = edge + 0.5 * outer;  // on the hard shoulder
  } else {
    const int ego_lane = r.integer(0, lanes - 1);
    lanes_[static_cast<std::size_t>(ego_lane)].ego_lane = true;
    ego_lateral_ = lanes_[static_cast<std::size_t>(ego_lane)].lateral;
  }
  s_min_ = -80;
  s_max_ = ego_speed_ * T_ + 220;
  MeshBuilder& b = road_mesh_;
  const double seg = 8.0;
  const double clutter = draws_["clutter_density"].get<double>();
  // Carriageways, shoulders, median, verges.
  for (int side : {1, -1}) {
    const double a = side > 0 ? hm : -pave, c = side > 0 ? pave : -hm;
    sweep(b, pal_.asphalt, road_, s_min_, s_max_, rect(a, c, -0.3, 0.0), seg);
    const double v0 = side > 0 ? pave : -(pave + verge + 30), v1 = side > 0 ? pave + verge + 30 : -pave;
    sweep(b, pal_.soil, road_, s_min_, s_max_, rect(v0, v1, -0.4, -0.05), seg);
    // Edge lines and lane dashes (6 m on, 12 m off).
    for (double lat : {hm + inner, edge}) {
      const double l = side * lat;
      sweep(b, pal_.road_paint, road_, s_min_, s_max_, rect(l - 0.1, l + 0.1, 0.0, 0.004), seg);
    }
    for (int i = 1; i < lanes; ++i) {
      const double l = side * (hm + inner + i * lane_w);
      for (double s = s_min_ + r.uniform(0, 18); s < s_max_ - 6; s += 18)
        sweep(b, pal_.road_paint, road_, s, s + 6, rect(l - 0.08, l + 0.08, 0.0, 0.004), seg);
    }
  }
  if (barrier_median) {
    sweep(b, pal_.asphalt, road_, s_min_, s_max_, rect(-hm, hm, -0.3, 0.0), seg);
    sweep(b, pal_.barrier_concrete, road_, s_min_, s_max_,
          {{-0.305, 0}, {0.305, 0}, {0.305, 0.076}, {0.152, 0.33}, {0.076, 0.81}, {-0.076, 0.81}, {-0.152, 0.33}, {-0.305, 0.076}},
          seg);
  } else {
    sweep(b, pal_.grass, road_, s_min_, s_max_, rect(-hm, hm, -0.3, -0.02), seg);
  }
  // Guard rails: a W-beam (two slanted metal strips) on posts, facing the traffic.
  auto guardrail = [&](double lat, int face) {
    const double d = face * 0.05;
    sweep(rail_mesh_, pal_.galvanised, road_, s_min_, s_max_,
          {{lat + 0.15 * face, 0.45}, {lat + 0.15 * face + d, 0.6}, {lat + 0.15 * face + d + 0.004 * face, 0.6},
           {lat + 0.15 * face + 0.004 * face, 0.45}},
          seg);
    sweep(rail_mesh_, pal_.galvanised, road_, s_min_, s_max_,
          {{lat + 0.15 * face + d, 0.6}, {lat + 0.15 * face, 0.76}, {lat + 0.15 * face + 0.004 * face, 0.76},
           {lat + 0.15 * face + d + 0.004 * face, 0.6}},
          seg);
    const double pitch = r.uniform(2.0, 4.0);
    for (double s = s_min_ + 0.5; s < s_max_; s += pitch) {
      V3 p = road_.point(s, lat, 0);
      const double psi = road_.heading(s);
      V3 n{std::cos(psi), 0, std::sin(psi)};
      V3 along{std::sin(psi), 0, -std::cos(psi)};
      rail_mesh_.hexahedron(pal_.galvanised,
                            {p - n * 0.05 - along * 0.075, p + n * 0.05 - along * 0.075, p + n * 0.05 + along * 0.075,
                             p - n * 0.05 + along * 0.075, p - n * 0.05 - along * 0.075 + V3{0, 0.72, 0},
                             p + n * 0.05 - along * 0.075 + V3{0, 0.72, 0}, p + n * 0.05 + along * 0.075 + V3{0, 0.72, 0},
                             p - n * 0.05 + along * 0.075 + V3{0, 0.72, 0}});
      // Blockout between post and beam.
      V3 q = road_.point(s, lat + 0.05 * face, 0);
      rail_mesh_.beam(pal_.galvanised, q + V3{0, 0.6, 0}, road_.point(s, lat + 0.15 * face, 0.6), 0.1, 0.25);
    }
  };
  if (rail_outer) {
    guardrail(pave + 0.6, -1);
    guardrail(-(pave + 0.6), 1);
  }
  if (!barrier_median) {
    guardrail(hm - 0.8, 1);
    guardrail(-(hm - 0.8), -1);
  }
  // Delineator posts every 50 m.
  const int delin = cached_mesh("delineator", [&] { return make_delineator(pal_); });
  for (int side : {1, -1})
    for (double s = s_min_ + r.uniform(0, 50); s < s_max_; s += 50)
      add_static("delineator", delin, road_.point(s, side * (pave + 1.2), -0.05), road_.heading(s) + (side > 0 ? 0 : kPi));
  // Noise walls beyond the verge.
  if (noise_wall)
    for (int side : {1, -1}) {
      const double l = side * (pave + verge);
      const double hgt = r.uniform(3, 5);
      sweep(b, pal_.wall_concrete, road_, s_min_, s_max_, rect(l - 0.12, l + 0.12, -0.05, hgt), seg);
      for (double s = s_min_; s < s_max_; s += 4.0)
        b.beam(pal_.pole_metal, road_.point(s, l - side * 0.2, -0.05), road_.point(s, l - side * 0.2, hgt + 0.1), 0.2, 0.15,
               {1, 0, 0});
    }
  // Lamps, signs, trees and bushes.
  const int lamp = cached_mesh("lamp", [&] { return make_street_lamp(r, pal_, 2.5); });
  if (r.chance(0.6)) {
    const double pitch = r.uniform(40, 60);
    for (double s = s_min_ + r.uniform(0, pitch); s < s_max_; s += pitch) {
      if (barrier_median) {
        const bool flip = static_cast<int>(std::floor((s - s_min_) / pitch)) % 2 == 1;
        add_static("street_lamp", lamp, road_.point(s, 0, 0.81), road_.heading(s) + (flip ? kPi : 0.0));
      } else {
        add_static("street_lamp", lamp, road_.point(s, pave + 1.5, -0.05), road_.heading(s));
        add_static("street_lamp", lamp, road_.point(s + 0.5 * pitch, -(pave + 1.5), -0.05), road_.heading(s) + kPi);
      }
    }
  }
  const int big_sign = cached_mesh("highway_sign", [&] {
    MeshBuilder sb;
    for (double x : {-1.4, 1.4}) sb.cylinder(pal_.galvanised, {x, 0, 0}, {0, 1, 0}, 0.06, 4.0, 8);
    sb.box(pal_.sign_face, {-1.8, 2.2, 0.07}, {1.8, 4.0, 0.09});
    return sb.finish("highway_sign");
  });
  for (double s = s_min_ + r.uniform(20, 150); s < s_max_; s += r.uniform(150, 300) / clutter)
    add_static("sign", big_sign, road_.point(s, pave + 2.5, -0.05), road_.heading(s));
  if (r.chance(0.5)) {
    // Sign gantry across the ego carriageway.
    const double s = r.uniform(40, std::max(50.0, s_max_ - 40));
    const double span = pave + 1.5 - (hm + 0.5);
    const int g = add_mesh([&] {
      MeshBuilder gb;
      for (double x : {0.0, span}) gb.box(pal_.galvanised, {x - 0.2, 0, -0.2}, {x + 0.2, 7.6, 0.2});
      for (double y : {6.6, 7.5}) gb.beam(pal_.galvanised, {0, y, 0}, {span, y, 0}, 0.15, 0.15);
      for (double x = 0.5; x < span; x += 1.5) gb.beam(pal_.galvanised, {x, 6.6, 0}, {x + 0.75, 7.5, 0}, 0.08, 0.08);
      for (double x = 1.0; x + 3.5 < span; x += 4.5) gb.box(pal_.sign_face, {x, 5.0, 0.25}, {x + 3.5, 7.4, 0.28});
      return gb.finish("gantry");
    }());
    // The mesh spans local +X, which the road's heading turns to the right across the carriageway.
    add_static("gantry", g, road_.point(s, hm + 0.5, 0), road_.heading(s));
  }
  if (r.chance(0.4)) {
    // Overpass: a concrete deck on piers.
    const double s = r.uniform(60, std::max(70.0, s_max_ - 30));
    const double half = pave + 12;
    const int ov = add_mesh([&] {
      MeshBuilder ob;
      ob.box(pal_.barrier_concrete, {-half, 5.6, -6}, {half, 6.8, 6});
      for (double z : {-5.9, 5.9}) ob.box(pal_.barrier_concrete, {-half, 6.8, z - 0.1}, {half, 7.8, z + 0.1});
      for (double x : {-(pave + 2.0), pave + 2.0}) ob.box(pal_.barrier_concrete, {x - 0.6, -0.05, -4}, {x + 0.6, 5.6, 4});
      if (!barrier_median && hm > 1.5) ob.box(pal_.barrier_concrete, {-0.6, -0.05, -4}, {0.6, 5.6, 4});
      return ob.finish("overpass");
    }());
    add_static("overpass", ov, road_.point(s, 0, 0), road_.heading(s));
  }
  Rng vr = rng_.fork("vegetation");
  for (int side : {1, -1}) {
    const double start = pave + (rail_outer ? 1.5 : 1.0);
    const double end = pave + verge - (noise_wall ? 0.8 : -20.0);
    for (double s = s_min_ + vr.uniform(0, 10); s < s_max_; s += vr.uniform(6, 20) / clutter) {
      const double lat = vr.uniform(start + 0.5, std::max(start + 1.0, end));
      if (vr.chance(0.5))
        add_static("tree", vr.pick(tree_meshes_), road_.point(s, side * lat, -0.05), vr.uniform(0, 2 * kPi));
      else
        add_static("bush", vr.pick(bush_meshes_), road_.point(s, side * lat, -0.05), vr.uniform(0, 2 * kPi));
    }
  }
  // A broken-down car on the far hard shoulder now and then.
  if (r.chance(0.2)) {
    LanePath p{&road_, -(edge + 0.5 * outer), -1, r.uniform(30, std::max(40.0, s_max_ - 20)), 0.0, 0.0};
    place_vehicle(rng_.pick(cars_), p, "parked", -1);
  }
  Rng tr = rng_.fork("traffic");
  const double density = opt_.traffic_density_per_km ? *opt_.traffic_density_per_km : draw(tr, R_.traffic_density_per_km);
  draws_["traffic_density_per_km"] = density;
  json lane_speeds = json::array();
  for (int side = 0; side < 2; ++side)
    for (int i = 0; i < lanes; ++i) {
      // Faster lanes toward the median.
      LaneInfo& l = lanes_[static_cast<std::size_t>(side * lanes + i)];
      const Range vr2 = R_.vehicle_speed_mps;
      const double frac = lanes > 1 ? 1.0 - static_cast<double>(i) / (lanes - 1) : 0.5;
      l.speed = vr2.min + (vr2.max - vr2.min) * std::clamp(0.35 * frac + 0.65 * tr.uniform() * (0.6 + 0.4 * frac), 0.0, 1.0);
      lane_speeds.push_back(l.speed);
    }
  draws_["lane_speeds_mps"] = lane_speeds;
  for (std::size_t i = 0; i < lanes_.size(); ++i) fill_lane(tr, lanes_[i], static_cast<int>(i), density);
}

ProceduralScene Generator::run() {
  const bool urban = opt_.kind == SceneKind::Urban;
  make_palette();
  Rng top = rng_.fork("top");
  draws_["clutter_density"] = opt_.clutter_density ? *opt_.clutter_density : draw(top, R_.clutter_density);
  if (!(draws_["clutter_density"].get<double>() > 0)) throw Error("scene: clutter density must be positive");
  // Ego speed: fixed by the caller, or stationary with some probability, else drawn.
  if (opt_.ego_speed_mps) {
    if (!(*opt_.ego_speed_mps >= 0) || *opt_.ego_speed_mps > 60) throw Error("scene: ego speed must be in [0, 60] m/s");
    ego_speed_ = *opt_.ego_speed_mps;
  } else {
    ego_speed_ = top.chance(R_.ego_stationary_probability) ? 0.0 : draw(top, R_.ego_speed_mps);
  }
  ego_stationary_ = ego_speed_ == 0.0;
  draws_["ego_speed_mps"] = ego_speed_;
  Rng cat = rng_.fork("catalogue");
  build_catalogue(cat);
  if (urban)
    build_urban();
  else
    build_highway();
  place_ego();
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
  if (!anim_.tracks.empty()) scene_.animations.push_back(anim_);
  prune_unused(scene_);

  // Hardware-model draws.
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
  json hwj = {{"noise_figure_db", hw.noise_figure_db},
              {"phase_noise_dbc_per_hz", hw.phase_noise_dbc_per_hz},
              {"phase_noise_offset_hz", 1e6},
              {"channel_gain_error_db", hw.channel_gain_error_db},
              {"channel_phase_error_deg", hw.channel_phase_error_deg},
              {"channel_error_seed", hw.channel_error_seed},
              {"iq_gain_imbalance_db", hw.iq_gain_imbalance_db},
              {"iq_phase_imbalance_deg", hw.iq_phase_imbalance_deg},
              {"dc_offset_fraction", hw.dc_offset_fraction},
              {"tx_rx_leakage_db", hw.tx_rx_leakage_db}};
  json ranges = {{"traffic_density_per_km", range_json(R.traffic_density_per_km)},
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
  json options = {{"kind", scene_kind_name(opt_.kind)}, {"duration_s", T_}, {"key_interval_s", opt_.key_interval_s},
                  {"camera", opt_.camera}, {"wheel_spin", opt_.wheel_spin}, {"limb_motion", opt_.limb_motion}};
  auto opt_num = [&](const char* key, const std::optional<double>& v) { options[key] = v ? json(*v) : json(nullptr); };
  opt_num("traffic_density_per_km", opt_.traffic_density_per_km);
  opt_num("clutter_density", opt_.clutter_density);
  opt_num("pedestrian_density_per_100m", opt_.pedestrian_density_per_100m);
  opt_num("ego_speed_mps", opt_.ego_speed_mps);
  opt_num("radar_height_m", opt_.radar_height_m);
  opt_num("radar_pitch_deg", opt_.radar_pitch_deg);
  json material_list = json::array();
  for (const auto& m : scene_.materials) material_list.push_back({{"name", m.name}, {"radar", json::parse(m.extras_json)}});
  json counts = json::object();
  for (const auto& [k, v] : counts_) counts[k] = v;
  json radar = {{"node", "radar"}, {"camera_node", opt_.camera ? json("camera") : json(nullptr)},
                {"height_m", radar_height_}, {"pitch_deg", radar_pitch_deg_}, {"yaw_deg", radar_yaw_deg_},
                {"speed_mps", ego_speed_}, {"stationary", ego_stationary_}, {"lateral_m", ego_lateral_}};
  json params = {{"format", "r2s2-procedural-scene"}, {"version", 1},        {"kind", scene_kind_name(opt_.kind)},
                 {"seed", opt_.seed},                  {"duration_s", T_},     {"options", options},
                 {"ranges", ranges},                   {"draws", draws_},      {"hardware", hwj},
                 {"radar", radar},                     {"object_counts", counts}, {"moving_actors", moving_},
                 {"road", {{"s_min_m", s_min_}, {"s_max_m", s_max_}, {"curvature_per_km", road_.curvature * 1000.0}}},
                 {"materials", material_list}};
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

}  // namespace

ProceduralScene generate_procedural_scene(const ProceduralSceneOptions& options) {
  return Generator(options).run();
}

}  // namespace r2s2::scenes
