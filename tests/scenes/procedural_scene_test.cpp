// Procedural scenes, checked through the .glb bytes they encode to: determinism, the radar and camera
// nodes, actors moving at their stated speeds, rolling wheels, collision-free lanes, content, materials
// and the recorded parameters.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "glb_reader.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/scenes/procedural_scene.h"

namespace r2s2::scenes {
namespace {

using nlohmann::json;

constexpr double kDuration = 6.0;  // s, short scenes keep the suite fast
// Relative speed error: float positions (<= 1 km, ~6e-5 m) over >= 2 m of travel, plus chord-vs-arc of
// curved trajectories keyed every 0.5 s (< 1e-4 for radii over 500 m).
constexpr double kSpeedRelTolerance = 1e-3;
// Float quaternions and float key times spaced >= 10 ms apart give ~1e-4 relative in angular rate.
constexpr double kSpinRelTolerance = 2e-3;
// Angles recovered from float quaternions (rad).
constexpr double kAngleTolerance = 1e-5;
// Heights recovered from float translations (m).
constexpr double kHeightTolerance = 1e-5;

ProceduralSceneOptions options(SceneKind kind, std::uint64_t seed) {
  ProceduralSceneOptions o;
  o.kind = kind;
  o.seed = seed;
  o.duration_s = kDuration;
  return o;
}

test::Glb encode(const ProceduralSceneOptions& o) { return test::parse_glb(encode_glb(generate_procedural_scene(o).scene)); }

// A node's extras object (null when absent).
json node_extras(const json& node) { return node.contains("extras") ? node["extras"] : json(); }

using V = std::array<double, 3>;
V sub(V a, V b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double len(V a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

// Root-node position at time t: its translation channel if animated, else its static translation.
V position(const test::Glb& g, int node, double t) {
  std::vector<double> times, values;
  std::string interp;
  if (g.channel(node, "translation", times, values, interp)) {
    auto v = test::sample_linear(times, values, t, 3);
    return {v[0], v[1], v[2]};
  }
  auto tr = g.doc["nodes"][static_cast<std::size_t>(node)].value("translation", std::vector<double>{0, 0, 0});
  return {tr[0], tr[1], tr[2]};
}

std::vector<double> rotation(const test::Glb& g, int node, double t) {
  std::vector<double> times, values;
  std::string interp;
  if (g.channel(node, "rotation", times, values, interp)) return test::sample_linear(times, values, t, 4);
  return g.doc["nodes"][static_cast<std::size_t>(node)].value("rotation", std::vector<double>{0, 0, 0, 1});
}

// Rotates v by the unit quaternion q = (x, y, z, w).
V rotate(const std::vector<double>& q, V v) {
  const V u{q[0], q[1], q[2]};
  const double w = q[3];
  const V c1{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  const V c2{u[1] * c1[2] - u[2] * c1[1], u[2] * c1[0] - u[0] * c1[2], u[0] * c1[1] - u[1] * c1[0]};
  return {v[0] + 2 * (w * c1[0] + c2[0]), v[1] + 2 * (w * c1[1] + c2[1]), v[2] + 2 * (w * c1[2] + c2[2])};
}

TEST(ProceduralScene, SameSeedSameBytesOtherSeedOtherScene) {
  for (SceneKind kind : {SceneKind::Urban, SceneKind::Highway}) {
    auto a = encode_glb(generate_procedural_scene(options(kind, 11)).scene);
    auto b = encode_glb(generate_procedural_scene(options(kind, 11)).scene);
    auto c = encode_glb(generate_procedural_scene(options(kind, 12)).scene);
    EXPECT_EQ(a, b) << scene_kind_name(kind);
    EXPECT_NE(a, c) << scene_kind_name(kind);
  }
}

TEST(ProceduralScene, RadarNodeLooksDownTheRoadAtItsMountingHeightAndPitch) {
  for (SceneKind kind : {SceneKind::Urban, SceneKind::Highway})
    for (std::uint64_t seed : {1, 2, 3}) {
      test::Glb g = encode(options(kind, seed));
      int radars = 0;
      for (const auto& n : g.doc["nodes"]) radars += n.value("name", "") == "radar";
      ASSERT_EQ(radars, 1);
      const int radar = g.node("radar");
      const json e = node_extras(g.doc["nodes"][static_cast<std::size_t>(radar)]);
      const json rec = g.doc["asset"]["extras"]["r2s2"]["radar"];
      EXPECT_EQ(rec["node"], "radar");
      EXPECT_NEAR(position(g, radar, 0)[1], e["height_m"].get<double>(), kHeightTolerance);
      // Boresight = local -Z. Elevation is the pitch; its bearing the mounting yaw (the road starts along -Z).
      V f = rotate(rotation(g, radar, 0), {0, 0, -1});
      EXPECT_NEAR(std::asin(f[1]), e["pitch_deg"].get<double>() * M_PI / 180, kAngleTolerance);
      EXPECT_NEAR(std::atan2(f[0], -f[2]), e["yaw_deg"].get<double>() * M_PI / 180, kAngleTolerance);
      const SceneRanges r = default_scene_ranges(kind);
      EXPECT_GE(e["height_m"].get<double>(), r.radar_height_m.min);
      EXPECT_LE(e["height_m"].get<double>(), r.radar_height_m.max);
      // The camera node carries a glTF camera and rides with the radar.
      const int cam = g.node("camera");
      ASSERT_GE(cam, 0);
      EXPECT_TRUE(g.doc["nodes"][static_cast<std::size_t>(cam)].contains("camera"));
      EXPECT_NEAR(len(sub(position(g, cam, kDuration), position(g, radar, kDuration))),
                  std::abs(1.4 - e["height_m"].get<double>()), 1e-3);
    }
}

// Every node that says it moves: distance over time between two instants equals its stated speed.
int check_speeds(const test::Glb& g, const std::string& what) {
  int checked = 0;
  const auto& nodes = g.doc["nodes"];
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const json e = node_extras(nodes[i]);
    if (e.is_null() || e.value("role", "") != "moving") continue;
    const double v = e["speed_mps"];
    std::vector<double> times, values;
    std::string interp;
    if (!g.channel(static_cast<int>(i), "translation", times, values, interp)) {
      ADD_FAILURE() << what << " " << nodes[i]["name"] << " says it moves but has no translation channel";
      continue;
    }
    EXPECT_EQ(interp, "LINEAR");
    for (auto [t1, t2] : {std::pair{0.1 * kDuration, 0.6 * kDuration}, std::pair{0.45 * kDuration, 0.95 * kDuration}}) {
      const double measured = len(sub(position(g, static_cast<int>(i), t2), position(g, static_cast<int>(i), t1))) / (t2 - t1);
      EXPECT_NEAR(measured, v, kSpeedRelTolerance * v) << what << " " << nodes[i]["name"];
    }
    ++checked;
  }
  return checked;
}

TEST(ProceduralScene, MovingActorsMoveAtTheirStatedSpeeds) {
  int total = 0;
  for (std::uint64_t seed : {1, 2, 3}) total += check_speeds(encode(options(SceneKind::Urban, seed)), "urban");
  // Highway scenes: find both a curved and a straight one (curvature is drawn).
  bool curved = false, straight = false;
  for (std::uint64_t seed = 1; seed < 40 && !(curved && straight); ++seed) {
    auto o = options(SceneKind::Highway, seed);
    ProceduralScene s = generate_procedural_scene(o);
    const double k = json::parse(s.summary.parameters_json)["road"]["curvature_per_km"];
    if ((k != 0 && curved) || (k == 0 && straight)) continue;
    (k != 0 ? curved : straight) = true;
    total += check_speeds(test::parse_glb(encode_glb(s.scene)), k != 0 ? "curved highway" : "straight highway");
  }
  EXPECT_TRUE(curved && straight);
  EXPECT_GT(total, 100);  // the check ran over a real population of actors
}

TEST(ProceduralScene, WheelsRollWithoutSlipping) {
  test::Glb g = encode(options(SceneKind::Urban, 2));
  const auto& nodes = g.doc["nodes"];
  int wheels = 0;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const json e = node_extras(nodes[i]);
    if (e.is_null() || e.value("role", "") != "moving" || !e.contains("wheel_radius_m")) continue;
    const double v = e["speed_mps"], r = e["wheel_radius_m"];
    for (int child : nodes[i].value("children", std::vector<int>{})) {
      std::vector<double> times, q;
      std::string interp;
      ASSERT_TRUE(g.channel(child, "rotation", times, q, interp));
      ASSERT_GE(times.size(), 3u);
      // Relative rotation between keys 1 and 2: q2 * conj(q1), about the axle (+X).
      const double* a = &q[4];
      const double* b = &q[8];
      const double w = b[3] * a[3] + b[0] * a[0] + b[1] * a[1] + b[2] * a[2];
      const double x = -b[3] * a[0] + b[0] * a[3] - b[1] * a[2] + b[2] * a[1];
      const double angle = 2 * std::atan2(std::abs(x), std::abs(w));
      const double omega = angle / (times[2] - times[1]);
      EXPECT_NEAR(omega * r, v, kSpinRelTolerance * v) << nodes[child]["name"];
      EXPECT_LT(x * w, 0) << "rolling forward (local -Z) turns the wheel negatively about +X";
      ++wheels;
    }
  }
  EXPECT_GT(wheels, 20);
}

TEST(ProceduralScene, LaneTrafficNeverOverlapsAndFlowsBothWays) {
  for (SceneKind kind : {SceneKind::Urban, SceneKind::Highway}) {
    auto o = options(kind, 5);
    o.traffic_density_per_km = 45;
    o.ego_speed_mps = kind == SceneKind::Urban ? 9.0 : 27.0;
    test::Glb g = encode(o);
    struct Item {
      int node;
      double length;
    };
    std::map<int, std::vector<Item>> lanes;
    const auto& nodes = g.doc["nodes"];
    V ego_dir = rotate(rotation(g, g.node("radar"), 0), {0, 0, -1});
    int following = 0, oncoming = 0;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const json e = node_extras(nodes[i]);
      if (e.is_null() || !e.contains("lane") || e["lane"].get<int>() < 0) continue;
      lanes[e["lane"].get<int>()].push_back({static_cast<int>(i), e["size_m"][2].get<double>()});
      if (e.contains("sensor") || e["role"] != "moving") continue;
      V d = sub(position(g, static_cast<int>(i), kDuration), position(g, static_cast<int>(i), 0));
      const double along = d[0] * ego_dir[0] + d[2] * ego_dir[2];
      (along > 0 ? following : oncoming)++;
    }
    EXPECT_GE(following, 5) << scene_kind_name(kind);
    EXPECT_GE(oncoming, 5) << scene_kind_name(kind);
    for (const auto& [lane, items] : lanes)
      for (double t : {0.0, 0.5 * kDuration, kDuration})
        for (std::size_t a = 0; a < items.size(); ++a)
          for (std::size_t b = a + 1; b < items.size(); ++b) {
            const double d = len(sub(position(g, items[a].node, t), position(g, items[b].node, t)));
            EXPECT_GT(d, 0.5 * (items[a].length + items[b].length))
                << scene_kind_name(kind) << " lane " << lane << " t " << t << ": " << nodes[items[a].node]["name"] << " and "
                << nodes[items[b].node]["name"] << " overlap";
          }
  }
}

TEST(ProceduralScene, UrbanAndHighwayContent) {
  std::map<std::string, int> urban, highway;
  for (std::uint64_t seed : {1, 2, 3, 4, 5, 6}) {
    auto u = generate_procedural_scene(options(SceneKind::Urban, seed)).summary;
    for (const char* cls : {"car", "pedestrian", "building", "street_lamp", "sign"}) EXPECT_GT(u.object_counts[cls], 0) << cls;
    for (const auto& [k, n] : u.object_counts) urban[k] += n;
    auto h = generate_procedural_scene(options(SceneKind::Highway, seed)).summary;
    EXPECT_GT(h.object_counts["car"], 0);
    for (const auto& [k, n] : h.object_counts) highway[k] += n;
  }
  for (const char* cls : {"car", "van", "truck", "bus", "motorbike", "bicycle", "pedestrian", "building", "tree", "bush",
                          "street_lamp", "sign", "traffic_light", "bollard", "bin", "bench", "hydrant", "bike_rack", "barrier"})
    EXPECT_GT(urban[cls], 0) << "urban: no " << cls;
  for (const char* cls : {"car", "van", "truck", "tree", "bush", "sign", "guardrail", "delineator", "street_lamp"})
    EXPECT_GT(highway[cls], 0) << "highway: no " << cls;
}

TEST(ProceduralScene, VehiclesAreShapedNotBoxes) {
  test::Glb g = encode(options(SceneKind::Urban, 1));
  std::map<int, std::string> material_class;
  const auto& mats = g.doc["materials"];
  for (std::size_t i = 0; i < mats.size(); ++i) material_class[static_cast<int>(i)] = mats[i]["extras"]["radar_material"];
  int checked = 0;
  for (const auto& n : g.doc["nodes"]) {
    // contains() first: const operator[] on a missing key is undefined behaviour (ASan: heap-buffer-overflow).
    const json e = node_extras(n);
    const json cls = e.is_object() && e.contains("class") ? e["class"] : json();
    if (!(cls == "car" || cls == "van" || cls == "truck" || cls == "bus")) continue;
    const auto& mesh = g.doc["meshes"][n["mesh"].get<std::size_t>()];
    std::set<std::string> classes;
    std::size_t triangles = 0;
    for (const auto& p : mesh["primitives"]) {
      classes.insert(material_class[p["material"].get<int>()]);
      triangles += g.doc["accessors"][p["indices"].get<std::size_t>()]["count"].get<std::size_t>() / 3;
    }
    EXPECT_TRUE(classes.count("metal") && classes.count("glass") && classes.count("plastic")) << n["name"];
    EXPECT_GE(triangles, 60u) << n["name"];
    // Wheels: separate child nodes with tyres.
    const auto children = n.value("children", std::vector<int>{});
    EXPECT_GE(children.size(), 4u) << n["name"];
    for (int c : children) {
      const auto& wm = g.doc["meshes"][g.doc["nodes"][static_cast<std::size_t>(c)]["mesh"].get<std::size_t>()];
      bool rubber = false;
      for (const auto& p : wm["primitives"]) rubber |= material_class[p["material"].get<int>()] == "rubber";
      EXPECT_TRUE(rubber);
    }
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

TEST(ProceduralScene, MaterialsCarryRadarExtrasWithinTheirClassRanges) {
  std::map<std::string, RadarMaterialClass> table;
  for (const auto& c : radar_material_classes()) table[c.name] = c;
  std::set<std::string> seen;
  for (SceneKind kind : {SceneKind::Urban, SceneKind::Highway}) {
    test::Glb g = encode(options(kind, 3));
    ASSERT_TRUE(g.doc.contains("materials"));
    for (const auto& m : g.doc["materials"]) {
      const json r = m["extras"];
      const std::string cls = r["radar_material"];
      ASSERT_TRUE(table.count(cls)) << cls;
      const auto& c = table[cls];
      seen.insert(cls);
      auto within = [&](const char* key, Range range, double slack) {
        const double v = r[key];
        EXPECT_GE(v, range.min * (1 - slack)) << m["name"] << " " << key;
        EXPECT_LE(v, range.max * (1 + slack)) << m["name"] << " " << key;
      };
      within("relative_permittivity", c.relative_permittivity, 0);
      within("conductivity_s_per_m", c.conductivity_s_per_m, 1e-12);  // exp(log(x)) rounding
      within("roughness", c.roughness, 0);
      within("specular_lobe_deg", c.specular_lobe_deg, 0);
    }
  }
  for (const char* cls : {"metal", "concrete", "asphalt", "glass", "vegetation", "human", "rubber", "plastic"})
    EXPECT_TRUE(seen.count(cls)) << cls;
}

TEST(ProceduralScene, SeedAndEveryDrawAreRecordedInAssetExtras) {
  for (SceneKind kind : {SceneKind::Urban, SceneKind::Highway}) {
    ProceduralScene s = generate_procedural_scene(options(kind, 42));
    test::Glb g = test::parse_glb(encode_glb(s.scene));
    const json p = g.doc["asset"]["extras"]["r2s2"];
    EXPECT_EQ(p, json::parse(s.summary.parameters_json));
    EXPECT_EQ(p["seed"], 42);
    EXPECT_EQ(p["kind"], scene_kind_name(kind));
    EXPECT_EQ(p["duration_s"], kDuration);
    const SceneRanges r = default_scene_ranges(kind);
    const json hw = p["hardware"];
    auto within = [&](const char* key, Range range) {
      EXPECT_GE(hw[key].get<double>(), range.min) << key;
      EXPECT_LE(hw[key].get<double>(), range.max) << key;
      EXPECT_EQ(p["ranges"][key], json::array({range.min, range.max})) << key;
    };
    within("noise_figure_db", r.noise_figure_db);
    within("phase_noise_dbc_per_hz", r.phase_noise_dbc_per_hz);
    within("channel_gain_error_db", r.channel_gain_error_db);
    within("channel_phase_error_deg", r.channel_phase_error_deg);
    within("iq_gain_imbalance_db", r.iq_gain_imbalance_db);
    within("iq_phase_imbalance_deg", r.iq_phase_imbalance_deg);
    within("dc_offset_fraction", r.dc_offset_fraction);
    within("tx_rx_leakage_db", r.tx_rx_leakage_db);
    EXPECT_EQ(hw["noise_figure_db"].get<double>(), s.summary.hardware.noise_figure_db);
    EXPECT_EQ(hw["channel_error_seed"].get<std::uint64_t>(), s.summary.hardware.channel_error_seed);
    const double density = p["draws"]["traffic_density_per_km"];
    EXPECT_GE(density, r.traffic_density_per_km.min);
    EXPECT_LE(density, r.traffic_density_per_km.max);
    EXPECT_TRUE(p["draws"].contains("clutter_density"));
    EXPECT_TRUE(p["draws"].contains("lane_speeds_mps"));
  }
}

TEST(ProceduralScene, OptionsOverrideTheDraws) {
  auto o = options(SceneKind::Urban, 8);
  o.ego_speed_mps = 0.0;
  o.radar_height_m = 0.77;
  o.radar_pitch_deg = 2.5;
  o.traffic_density_per_km = 0.0;
  test::Glb g = encode(o);
  const int radar = g.node("radar");
  std::vector<double> times, values;
  std::string interp;
  EXPECT_FALSE(g.channel(radar, "translation", times, values, interp)) << "a stationary ego is not animated";
  EXPECT_NEAR(position(g, radar, 0)[1], 0.77, kHeightTolerance);
  EXPECT_NEAR(std::asin(rotate(rotation(g, radar, 0), {0, 0, -1})[1]), 2.5 * M_PI / 180, kAngleTolerance);
  const json p = g.doc["asset"]["extras"]["r2s2"];
  EXPECT_EQ(p["radar"]["stationary"], true);
  EXPECT_EQ(p["options"]["ego_speed_mps"], 0.0);
  for (const auto& n : g.doc["nodes"]) {
    const json e = node_extras(n);
    if (e.is_null() || e["role"] != "moving") continue;
    EXPECT_TRUE(e["class"] == "pedestrian" || e["class"] == "bicycle") << n["name"] << " moves with zero traffic density";
  }
  // A stationary ego on a highway waits on the hard shoulder, beyond every lane.
  auto h = options(SceneKind::Highway, 8);
  h.ego_speed_mps = 0.0;
  const json hp = json::parse(generate_procedural_scene(h).summary.parameters_json);
  const json hd = hp["draws"]["highway"];
  const double edge = 0.5 * hd["median_width"].get<double>() + hd["inner_shoulder"].get<double>() +
                      hd["lanes_per_direction"].get<int>() * hd["lane_width"].get<double>();
  EXPECT_GT(hp["radar"]["lateral_m"].get<double>(), edge);
}

TEST(ProceduralScene, TrafficDrawsLeaveTheLayoutAlone) {
  auto a = options(SceneKind::Urban, 3), b = a;
  a.traffic_density_per_km = 10;
  b.traffic_density_per_km = 55;
  a.ego_speed_mps = b.ego_speed_mps = 8;
  auto buildings = [](const SceneDescription& s) {
    std::vector<std::array<double, 3>> out;
    for (const auto& n : s.nodes)
      if (n.name.rfind("building_", 0) == 0) out.push_back(n.translation);
    return out;
  };
  auto sa = generate_procedural_scene(a), sb = generate_procedural_scene(b);
  EXPECT_EQ(buildings(sa.scene), buildings(sb.scene));
  EXPECT_FALSE(buildings(sa.scene).empty());
  EXPECT_LT(sa.summary.moving_actors, sb.summary.moving_actors);
}

TEST(ProceduralScene, BadOptionsAreErrors) {
  auto o = options(SceneKind::Urban, 1);
  o.duration_s = 0;
  EXPECT_THROW(generate_procedural_scene(o), Error);
  o = options(SceneKind::Urban, 1);
  o.ego_speed_mps = -3;
  EXPECT_THROW(generate_procedural_scene(o), Error);
  o = options(SceneKind::Urban, 1);
  o.radar_height_m = 0;
  EXPECT_THROW(generate_procedural_scene(o), Error);
  EXPECT_THROW(parse_scene_kind("rural"), Error);
  EXPECT_EQ(parse_scene_kind("highway"), SceneKind::Highway);
}

TEST(ProceduralScene, SceneSeedsAreDistinctAndStable) {
  std::set<std::uint64_t> seeds;
  for (int i = 0; i < 50; ++i) {
    seeds.insert(derive_scene_seed(7, "urban", i));
    seeds.insert(derive_scene_seed(7, "highway", i));
  }
  EXPECT_EQ(seeds.size(), 100u);
  EXPECT_EQ(derive_scene_seed(7, "urban", 3), derive_scene_seed(7, "urban", 3));
  EXPECT_NE(derive_scene_seed(7, "urban", 3), derive_scene_seed(8, "urban", 3));
}

}  // namespace
}  // namespace r2s2::scenes

namespace r2s2::scenes {
namespace {

// The .glb files in scenes/reference/ regenerate bit for bit from the options recorded in their asset extras.
TEST(ProceduralScene, ShippedReferenceScenesAreReproducible) {
  const std::filesystem::path dir = std::filesystem::path(R2S2_SOURCE_DIR) / "scenes" / "reference";
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".glb") continue;
    const std::vector<std::uint8_t> shipped = read_binary_file(entry.path().string());
    const json p = test::parse_glb(shipped).doc["asset"]["extras"]["r2s2"];
    if (p.value("format", "") != "r2s2-procedural-scene") continue;
    ProceduralSceneOptions o;
    o.kind = parse_scene_kind(p["kind"]);
    o.seed = p["seed"];
    o.duration_s = p["duration_s"];
    const json& opt = p["options"];
    o.key_interval_s = opt["key_interval_s"];
    o.camera = opt["camera"];
    o.wheel_spin = opt["wheel_spin"];
    o.limb_motion = opt["limb_motion"];
    auto num = [&](const char* key, std::optional<double>& field) {
      if (!opt[key].is_null()) field = opt[key].get<double>();
    };
    num("traffic_density_per_km", o.traffic_density_per_km);
    num("clutter_density", o.clutter_density);
    num("pedestrian_density_per_100m", o.pedestrian_density_per_100m);
    num("ego_speed_mps", o.ego_speed_mps);
    num("radar_height_m", o.radar_height_m);
    num("radar_pitch_deg", o.radar_pitch_deg);
    EXPECT_TRUE(encode_glb(generate_procedural_scene(o).scene) == shipped)
        << entry.path() << " is stale: run scripts/make-reference-scenes.sh";
    ++checked;
  }
  EXPECT_GE(checked, 4);
}

}  // namespace
}  // namespace r2s2::scenes
