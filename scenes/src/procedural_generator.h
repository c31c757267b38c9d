#pragma once
// Private to the procedural scene generator: the road geometry and actor-path types shared by the layouts,
// and the Generator that assembles one scene. The implementation is split by concern:
//   procedural_scene.cpp          public API, scene assembly, materials, run() and the recorded parameters
//   procedural_actors.cpp         vehicle catalogue, vehicles and people on lane paths, traffic, the ego
//   procedural_urban.cpp          the street: surface, blocks, buildings, furniture, intersection
//   procedural_urban_traffic.cpp  its occupants: parking, traffic, cyclists, pedestrians
//   procedural_highway.cpp        the highway
// Every random draw comes from a named Rng stream (Rng::fork); within a stream the order of the draws is
// part of the output, so steps run in a fixed order and pass their stream on by reference.
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "procedural_models.h"
#include "r2s2/scenes/procedural_scene.h"

namespace r2s2::scenes::procgen {

using nlohmann::json;

inline constexpr double kEgoLength = 4.8;      // m, the ego car's slot in its lane
inline constexpr double kBikeRackPitch = 1.9;  // m, hoop spacing: one bicycle length and a little

// A value from a range; a degenerate range gives its minimum without consuming a draw.
double draw(Rng& rng, Range r);
json range_json(Range r);
const RadarMaterialClass& material_class(const std::string& name);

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

// Sweeps a cross-section along the centreline over [s0, s1] in pieces of at most max_seg metres.
void sweep(MeshBuilder& b, int material, const Centreline& cl, double s0, double s1, const Section& sec, double max_seg);
Section rect(double lat0, double lat1, double y0, double y1);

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

// Heading that turns local +X onto the unit vector ax (building rows).
Quatd frame_rotation(V3 ax);

// Translation (and, if `rotate`, heading) keys along a lane path; `local` (optional) is a fixed rotation
// applied after the heading, as for a sensor mounted at a yaw and pitch.
void add_path_tracks(SceneAnimation& anim, int node, const LanePath& p, const std::vector<double>& times, bool rotate,
                     const Quatd* local = nullptr);

// Drops meshes no node uses and materials no kept mesh uses, renumbering the rest.
void prune_unused(SceneDescription& s);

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

// The street's cross-section and blocks, drawn once and read by every urban step. side: +1 right, -1 left.
struct UrbanLayout {
  double lane_width = 3.0;
  int lanes_per_dir = 1;
  bool raised_median = false;
  double median_width = 0.3;
  double half_median = 0.15;
  bool bike_lane = false;
  double bike_width = 1.5;
  bool parking_right = false, parking_left = false;
  double parking_width = 2.1;
  double sidewalk_width = 3.0;
  double setback_right = 0, setback_left = 0;  // front yards between sidewalk and facades
  double kerb_right = 0, kerb_left = 0;        // lateral offsets of the kerb lines
  bool downtown = false;
  bool kerb_trees_right = false, kerb_trees_left = false;
  double side_road_width = 0;
  std::vector<std::pair<double, double>> blocks;  // [s0, s1] of each block along the main road

  double kerb(int side) const { return side > 0 ? kerb_right : kerb_left; }
  double setback(int side) const { return side > 0 ? setback_right : setback_left; }
  bool parking(int side) const { return side > 0 ? parking_right : parking_left; }
  bool kerb_trees(int side) const { return side > 0 ? kerb_trees_right : kerb_trees_left; }
};

// The highway's cross-section. Lateral offsets are from the centre of the median.
struct HighwayLayout {
  int lanes_per_dir = 2;
  double lane_width = 3.5;
  bool barrier_median = false;
  double median_width = 1.0;
  double half_median = 0.5;
  double inner_shoulder = 0.5, outer_shoulder = 2.5;
  bool outer_guardrail = false;
  bool noise_wall = false;
  double verge_width = 3.0;
  double edge = 0;  // outer edge of the outer lane
  double pave = 0;  // outer edge of the hard shoulder
};

class Generator {
 public:
  explicit Generator(const ProceduralSceneOptions& o);
  ProceduralScene run();

 private:
  // ---- scene assembly (procedural_scene.cpp)
  int add_mesh(SceneMesh m);
  int cached_mesh(const std::string& key, const std::function<SceneMesh()>& make);
  int add_node(SceneNode n, bool root);
  json object_extras(const std::string& cls, const std::string& role);
  int add_static(const std::string& cls, int mesh, V3 pos, double heading, V3 scale = {1, 1, 1}, json extra = json::object());
  double clutter_density() const { return draws_.at("clutter_density").get<double>(); }

  // ---- materials (procedural_scene.cpp)
  int material(const std::string& name, const std::string& cls, std::array<double, 3> colour, double metallic, double pbr_rough);
  void make_palette();

  // ---- scene-wide draws and the recorded parameters (procedural_scene.cpp)
  void draw_clutter_and_ego_speed();
  void add_road_nodes();
  HardwareDraw draw_hardware();
  json options_json() const;
  json scene_parameters(const HardwareDraw& hw) const;
  ProceduralScene finish_scene(const HardwareDraw& hw, const json& params);

  // ---- actors (procedural_actors.cpp)
  void key_times(const LanePath& p, std::vector<double>& times) const;
  int place_vehicle(const CatalogueEntry& v, const LanePath& p, const std::string& role, int lane_index);
  int place_person(const LanePath& p, double height, const std::string& role);
  void spin_wheel(int node, double omega);
  void swing_limb(int node, double freq, double amplitude, double phase);
  void build_catalogue(Rng& rng);
  const CatalogueEntry& pick_vehicle(Rng& rng, bool moving, bool rightmost, bool highway);
  void fill_lane(Rng& rng, const LaneInfo& lane, int lane_index, double density_per_km);
  double draw_traffic_density(Rng& tr);
  void fill_lanes(Rng& tr, double density_per_km);
  void place_ego();

  // ---- urban layout (procedural_urban.cpp)
  void build_urban();
  UrbanLayout draw_street_cross_section(Rng& r);
  void add_street_lanes(const UrbanLayout& street);
  void draw_street_extent(Rng& r, UrbanLayout& street);
  void lay_street_surface(const UrbanLayout& street);
  void build_block(Rng& r, const UrbanLayout& street, double a, double c);
  void lay_median_strip(const UrbanLayout& street, double a, double c);
  void build_street_side(Rng& r, const UrbanLayout& street, int side, double a, double c);
  void build_front_yard(Rng& r, const UrbanLayout& street, int side, double a, double c);
  void plant_median(Rng& r, double a, double c);
  void building_row(Rng& rng, V3 start, V3 along, double length, bool downtown);
  void sidewalk_furniture(Rng& rng, const UrbanLayout& street, int side, double s0, double s1);
  void build_intersection(Rng& r, const UrbanLayout& street);
  void build_side_road_arm(Rng& r, const UrbanLayout& street, int side);
  void paint_intersection_markings(const UrbanLayout& street);
  void put_up_traffic_lights(const UrbanLayout& street);

  // ---- urban occupants (procedural_urban_traffic.cpp)
  void fill_parking_lanes(Rng& pr, const UrbanLayout& street);
  void fill_parking_block(Rng& pr, const UrbanLayout& street, int side, double a, double c, double occupancy);
  double place_construction_zone(double s, double c, double lat);
  void maybe_add_bus_stop(Rng& pr, const UrbanLayout& street);
  void drive_street_traffic();
  void ride_bike_lanes(const UrbanLayout& street);
  void walk_sidewalks(const UrbanLayout& street);

  // ---- highway layout (procedural_highway.cpp)
  void build_highway();
  HighwayLayout draw_highway_cross_section(Rng& r);
  void add_highway_lanes(Rng& r, const HighwayLayout& highway);
  void lay_carriageways(Rng& r, const HighwayLayout& highway);
  void lay_highway_median(const HighwayLayout& highway);
  void put_up_guardrails(Rng& r, const HighwayLayout& highway);
  void guardrail(Rng& r, double lat, int face);
  void put_up_delineators(Rng& r, const HighwayLayout& highway);
  void put_up_noise_walls(Rng& r, const HighwayLayout& highway);
  void light_highway(Rng& r, const HighwayLayout& highway);
  void put_up_highway_signs(Rng& r, const HighwayLayout& highway);
  void maybe_add_gantry(Rng& r, const HighwayLayout& highway);
  void maybe_add_overpass(Rng& r, const HighwayLayout& highway);
  void plant_verges(const HighwayLayout& highway);
  void maybe_add_broken_down_car(Rng& r, const HighwayLayout& highway);
  void drive_highway_traffic(const HighwayLayout& highway);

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

}  // namespace r2s2::scenes::procgen
