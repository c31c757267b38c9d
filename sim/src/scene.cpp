// Scenes: radar materials, objects, geometry grouping and animation evaluation (with analytic rates, so
// velocities are exact for every interpolation mode rather than finite differences across key frames).
#include "r2s2/sim/scene.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>

#include "default_materials.h"
#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "scene_impl.h"

namespace r2s2::sim {

using detail::Affine;
using detail::M3;
using detail::Quat;
using detail::V3;
using r2s2::detail::json;
using r2s2::detail::ObjectReader;

// ---- materials ------------------------------------------------------------------------------------------

const RadarMaterial* MaterialTable::find(const std::string& name) const {
  for (const RadarMaterial& m : materials)
    if (m.name == name) return &m;
  return nullptr;
}

namespace {

void check_material(const RadarMaterial& m, const std::string& where) {
  if (!(m.relative_permittivity >= 1.0))
    throw Error(where + ": relative_permittivity must be at least 1 (got " + std::to_string(m.relative_permittivity) + ")");
  if (!(m.conductivity_s_per_m >= 0.0))
    throw Error(where + ": conductivity_s_per_m must be non-negative");
  if (!(m.roughness >= 0.0 && m.roughness <= 1.0)) throw Error(where + ": roughness must lie in [0, 1]");
  if (!(m.specular_lobe_deg > 0.0 && m.specular_lobe_deg <= 90.0))
    throw Error(where + ": specular_lobe_deg must lie in (0, 90]");
}

// Reads the property keys of a material (all optional) over `base`.
RadarMaterial read_material_properties(ObjectReader& r, RadarMaterial base) {
  base.relative_permittivity = r.get_or<double>("relative_permittivity", base.relative_permittivity);
  base.conductivity_s_per_m = r.get_or<double>("conductivity_s_per_m", base.conductivity_s_per_m);
  base.roughness = r.get_or<double>("roughness", base.roughness);
  base.specular_lobe_deg = r.get_or<double>("specular_lobe_deg", base.specular_lobe_deg);
  return base;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

MaterialTable material_table_from_json(const std::string& text, const std::string& source) {
  json doc = r2s2::detail::parse_json(text, source);
  ObjectReader top(doc, source, "");
  if (top.has("$schema")) top.get<std::string>("$schema");
  if (top.has("description")) top.get<std::string>("description");
  MaterialTable t;
  t.default_material = top.get<std::string>("default");
  const json& mats = top.raw("materials");
  if (!mats.is_object() || mats.empty()) top.fail("materials", "must be a non-empty object of name -> properties");
  for (auto it = mats.begin(); it != mats.end(); ++it) {
    ObjectReader r(it.value(), source, "materials." + it.key());
    RadarMaterial m;
    m.name = it.key();
    m.relative_permittivity = r.get<double>("relative_permittivity");
    m.conductivity_s_per_m = r.get<double>("conductivity_s_per_m");
    m.roughness = r.get<double>("roughness");
    m.specular_lobe_deg = r.get<double>("specular_lobe_deg");
    if (r.has("description")) r.get<std::string>("description");
    r.finish();
    check_material(m, source + ": material '" + m.name + "'");
    t.materials.push_back(m);
  }
  top.finish();
  if (!t.find(t.default_material))
    top.fail("default", "names '" + t.default_material + "', which is not in the table");
  return t;
}

MaterialTable load_material_table(const std::string& path) { return material_table_from_json(read_text_file(path), path); }

MaterialTable default_material_table() {
  static const MaterialTable table = material_table_from_json(detail::default_materials_json(), "scenes/reference/materials.json (built in)");
  return table;
}

// ---- poses ----------------------------------------------------------------------------------------------

Vec3 Pose::axis(int i) const {
  M3 r = detail::rotation_matrix({rotation_xyzw[0], rotation_xyzw[1], rotation_xyzw[2], rotation_xyzw[3]});
  return r.col(i).arr();
}
Vec3 Pose::to_world(const Vec3& d) const {
  M3 r = detail::rotation_matrix({rotation_xyzw[0], rotation_xyzw[1], rotation_xyzw[2], rotation_xyzw[3]});
  return (r * V3(d)).arr();
}
Vec3 Pose::to_local(const Vec3& d) const {
  M3 r = detail::rotation_matrix({rotation_xyzw[0], rotation_xyzw[1], rotation_xyzw[2], rotation_xyzw[3]});
  return (transpose(r) * V3(d)).arr();
}

namespace detail {

Pose pose_from(const Affine& w, const Affine& rate) {
  Pose p;
  p.position_m = w.b.arr();
  p.velocity_mps = rate.b.arr();
  M3 r = orthonormalized(w.a);
  Quat q = quaternion_of(r);
  p.rotation_xyzw = {q.x, q.y, q.z, q.w};
  // Angular velocity from the rate of the orthonormalised frame: skew(omega) = dR R^T.
  const double h = 1e-4;  // s; the frame is smooth in time, a central difference is exact to O(h^2)
  M3 plus = orthonormalized(w.a + M3{{{h * rate.a.m[0][0], h * rate.a.m[0][1], h * rate.a.m[0][2]},
                                      {h * rate.a.m[1][0], h * rate.a.m[1][1], h * rate.a.m[1][2]},
                                      {h * rate.a.m[2][0], h * rate.a.m[2][1], h * rate.a.m[2][2]}}});
  M3 minus = orthonormalized(w.a + M3{{{-h * rate.a.m[0][0], -h * rate.a.m[0][1], -h * rate.a.m[0][2]},
                                       {-h * rate.a.m[1][0], -h * rate.a.m[1][1], -h * rate.a.m[1][2]},
                                       {-h * rate.a.m[2][0], -h * rate.a.m[2][1], -h * rate.a.m[2][2]}}});
  M3 dr;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) dr.m[i][j] = (plus.m[i][j] - minus.m[i][j]) / (2 * h);
  M3 s = dr * transpose(r);
  p.angular_velocity_radps = {0.5 * (s.m[2][1] - s.m[1][2]), 0.5 * (s.m[0][2] - s.m[2][0]), 0.5 * (s.m[1][0] - s.m[0][1])};
  return p;
}

namespace {

// Value and time derivative of one sampler at time t (held constant outside the key range).
void evaluate_sampler(const AnimationSampler& s, double t, double* value, double* rate) {
  const int w = s.width;
  const std::size_t n = s.times.size();
  const bool cubic = s.interpolation == Interpolation::CubicSpline;
  const std::size_t stride = static_cast<std::size_t>(w) * (cubic ? 3 : 1);
  const std::size_t value_offset = cubic ? static_cast<std::size_t>(w) : 0;
  auto key = [&](std::size_t k) { return s.values.data() + k * stride + value_offset; };
  for (int c = 0; c < w; ++c) rate[c] = 0.0;
  // Outside the keys the value holds still; on a key the motion of the adjacent segment counts (the right
  // one, or the last one at the final key), so a frame on a key still sees the motion.
  if (n == 1 || t < s.times.front()) {
    for (int c = 0; c < w; ++c) value[c] = key(0)[c];
  } else if (t > s.times.back()) {
    for (int c = 0; c < w; ++c) value[c] = key(n - 1)[c];
  } else {
    std::size_t i = static_cast<std::size_t>(std::upper_bound(s.times.begin(), s.times.end(), t) - s.times.begin()) - 1;
    i = std::min(i, n - 2);
    const double t0 = s.times[i], dt = s.times[i + 1] - t0, u = (t - t0) / dt;
    const double* v0 = key(i);
    const double* v1 = key(i + 1);
    if (s.interpolation == Interpolation::Step) {
      for (int c = 0; c < w; ++c) value[c] = v0[c];
    } else if (s.interpolation == Interpolation::Linear) {
      if (w == 4) {
        // Spherical linear interpolation along the shorter arc, with its analytic derivative.
        Quat a{v0[0], v0[1], v0[2], v0[3]}, b{v1[0], v1[1], v1[2], v1[3]};
        a = normalized(a);
        b = normalized(b);
        double cosw = dot(a, b);
        if (cosw < 0) {
          b = {-b.x, -b.y, -b.z, -b.w};
          cosw = -cosw;
        }
        double qa[4] = {a.x, a.y, a.z, a.w}, qb[4] = {b.x, b.y, b.z, b.w};
        if (cosw > 1.0 - 1e-12) {
          double q[4], dq[4];
          for (int c = 0; c < 4; ++c) {
            q[c] = (1 - u) * qa[c] + u * qb[c];
            dq[c] = (qb[c] - qa[c]) / dt;
          }
          Quat qn = normalized({q[0], q[1], q[2], q[3]});
          value[0] = qn.x, value[1] = qn.y, value[2] = qn.z, value[3] = qn.w;
          for (int c = 0; c < 4; ++c) rate[c] = dq[c];
        } else {
          const double om = std::acos(std::min(1.0, cosw)), so = std::sin(om);
          const double ka = std::sin((1 - u) * om) / so, kb = std::sin(u * om) / so;
          const double dka = -om * std::cos((1 - u) * om) / so, dkb = om * std::cos(u * om) / so;
          for (int c = 0; c < 4; ++c) {
            value[c] = ka * qa[c] + kb * qb[c];
            rate[c] = (dka * qa[c] + dkb * qb[c]) / dt;
          }
        }
      } else {
        for (int c = 0; c < w; ++c) {
          value[c] = v0[c] + u * (v1[c] - v0[c]);
          rate[c] = (v1[c] - v0[c]) / dt;
        }
      }
    } else {
      // Cubic Hermite spline; tangents are stored per second, so they scale with the key interval.
      const double* b0 = v0 + w;        // out-tangent of key i
      const double* a1 = v1 - w;        // in-tangent of key i+1
      const double u2 = u * u, u3 = u2 * u;
      const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
      const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1, d01 = -6 * u2 + 6 * u, d11 = 3 * u2 - 2 * u;
      for (int c = 0; c < w; ++c) {
        value[c] = h00 * v0[c] + h10 * dt * b0[c] + h01 * v1[c] + h11 * dt * a1[c];
        rate[c] = (d00 * v0[c] + d10 * dt * b0[c] + d01 * v1[c] + d11 * dt * a1[c]) / dt;
      }
    }
  }
  if (w == 4) {
    // Unit quaternion and the derivative of the normalisation.
    double n2 = 0, qd = 0;
    for (int c = 0; c < 4; ++c) n2 += value[c] * value[c];
    const double len = std::sqrt(n2);
    if (len <= 0) {
      value[0] = value[1] = value[2] = 0;
      value[3] = 1;
      rate[0] = rate[1] = rate[2] = rate[3] = 0;
      return;
    }
    for (int c = 0; c < 4; ++c) value[c] /= len;
    for (int c = 0; c < 4; ++c) qd += value[c] * rate[c];
    for (int c = 0; c < 4; ++c) rate[c] = (rate[c] - value[c] * qd) / len;
  }
}

}  // namespace
}  // namespace detail

detail::FrameTransforms Scene::Impl::evaluate(double t) const {
  const int n = static_cast<int>(data.nodes.size());
  detail::FrameTransforms f;
  f.world.resize(n);
  f.world_rate.assign(n, Affine::zero());
  std::vector<Affine> local(n), local_rate(n, Affine::zero());
  for (int i = 0; i < n; ++i) {
    const detail::NodeData& nd = data.nodes[i];
    if (nd.has_matrix) {
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) local[i].a.m[r][c] = nd.matrix[c * 4 + r];
      local[i].b = V3(nd.matrix[12], nd.matrix[13], nd.matrix[14]);
      continue;
    }
    double tr[3] = {nd.translation[0], nd.translation[1], nd.translation[2]}, dtr[3] = {0, 0, 0};
    double q[4] = {nd.rotation[0], nd.rotation[1], nd.rotation[2], nd.rotation[3]}, dq[4] = {0, 0, 0, 0};
    double sc[3] = {nd.scale[0], nd.scale[1], nd.scale[2]}, dsc[3] = {0, 0, 0};
    const detail::NodeAnimation& na = node_animation[i];
    double* values[3] = {tr, q, sc};
    double* rates[3] = {dtr, dq, dsc};
    for (int p = 0; p < 3; ++p)
      if (na.animation[p] >= 0)
        detail::evaluate_sampler(data.animations[na.animation[p]].samplers[na.sampler[p]], t, values[p], rates[p]);
    Quat qq = detail::normalized(Quat{q[0], q[1], q[2], q[3]});
    M3 r = detail::rotation_matrix(qq);
    M3 dr = detail::rotation_matrix_rate(qq, Quat{dq[0], dq[1], dq[2], dq[3]});
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) {
        local[i].a.m[a][c] = r.m[a][c] * sc[c];
        local_rate[i].a.m[a][c] = dr.m[a][c] * sc[c] + r.m[a][c] * dsc[c];
      }
    local[i].b = V3(tr[0], tr[1], tr[2]);
    local_rate[i].b = V3(dtr[0], dtr[1], dtr[2]);
  }
  // Parents before children: walk from the roots of every tree (not only the displayed scene's).
  detail::visit_parents_first(parent, [&](int i) -> const std::vector<int>& { return data.nodes[i].children; }, [&](int i) {
    if (parent[i] < 0) {
      f.world[i] = local[i];
      f.world_rate[i] = local_rate[i];
    } else {
      const Affine& pw = f.world[parent[i]];
      const Affine& pr = f.world_rate[parent[i]];
      f.world[i] = pw * local[i];
      // d(P L)/dt = dP L + P dL (affine: the translation picks up dA_p b_l).
      f.world_rate[i].a = pr.a * local[i].a + pw.a * local_rate[i].a;
      f.world_rate[i].b = pr.a * local[i].b + pw.a * local_rate[i].b + pr.b;
    }
  });
  return f;
}

// ---- loading --------------------------------------------------------------------------------------------

namespace {

// The radar-material part of a glTF material's extras: keys at the top level or inside "r2s2" (strict).
struct MaterialExtras {
  bool present = false;
  std::string material_class;
  json properties;  // the object holding the property keys
};

RadarMaterial resolve_material(const detail::MaterialData& md, int index, const MaterialTable& table,
                               const std::string& source) {
  const std::string where = source + ": material " + std::to_string(index) + (md.name.empty() ? "" : " '" + md.name + "'");
  const RadarMaterial* base = table.find(table.default_material);
  // Plain files: a material named like a table entry gets that entry.
  if (const RadarMaterial* by_name = table.find(lower(md.name))) base = by_name;
  RadarMaterial m = *base;
  if (!md.extras_json.empty()) {
    json extras = r2s2::detail::parse_json(md.extras_json, where + " extras");
    if (extras.is_object()) {
      static const char* kKeys[] = {"radar_material", "class", "relative_permittivity", "conductivity_s_per_m",
                                    "roughness", "specular_lobe_deg"};
      auto read = [&](const json& obj, const std::string& prefix, bool strict) {
        json subset = json::object();
        for (const char* k : kKeys)
          if (obj.contains(k)) subset[k] = obj.at(k);
        if (strict) subset = obj;
        ObjectReader r(subset, where, prefix);
        if (r.has("radar_material") && r.has("class")) r.fail("class", "and radar_material both name a material class");
        const char* class_key = r.has("radar_material") ? "radar_material" : "class";
        if (r.has(class_key)) {
          std::string cls = r.get<std::string>(class_key);
          const RadarMaterial* c = table.find(cls);
          if (!c) {
            std::string names;
            for (const auto& t : table.materials) names += (names.empty() ? "" : ", ") + t.name;
            r.fail(class_key, "'" + cls + "' is not in the material table (" + names + ")");
          }
          m = *c;
        }
        m = read_material_properties(r, m);
        r.finish();
      };
      read(extras, "extras", false);
      if (extras.contains("r2s2")) read(extras.at("r2s2"), "extras.r2s2", true);
    }
  }
  m.name = md.name.empty() ? m.name : md.name;
  check_material(m, where);
  return m;
}

// Object class from a node's extras: "class" at the top level or inside "r2s2" ({"class", "ego"}).
struct NodeMark {
  bool marked = false;
  std::string object_class;
  bool ego = false;
};

NodeMark read_node_mark(const detail::NodeData& nd, int index, const std::string& source) {
  NodeMark mark;
  if (nd.extras_json.empty()) return mark;
  const std::string where = source + ": node " + std::to_string(index) + (nd.name.empty() ? "" : " '" + nd.name + "'");
  json extras = r2s2::detail::parse_json(nd.extras_json, where + " extras");
  if (!extras.is_object()) return mark;
  if (extras.contains("class")) {
    if (!extras["class"].is_string()) throw Error(where + ": extras key 'class' must be a string");
    mark.marked = true;
    mark.object_class = extras["class"].get<std::string>();
  }
  if (extras.contains("r2s2")) {
    ObjectReader r(extras.at("r2s2"), where, "extras.r2s2");
    if (r.has("class")) {
      mark.marked = true;
      mark.object_class = r.get<std::string>("class");
    }
    mark.ego = r.get_or<bool>("ego", false);
    r.finish();
  }
  if (mark.marked && mark.object_class.empty()) throw Error(where + ": extras class must not be empty");
  return mark;
}

// The steps of Scene::load, in the order it takes them.

// Radar materials of the file's materials, then the table's default (for primitives without one); returns
// the default's index.
int resolve_materials(Scene::Impl& s, const MaterialTable& table, const std::string& path) {
  for (std::size_t i = 0; i < s.data.materials.size(); ++i)
    s.materials.push_back(resolve_material(s.data.materials[i], static_cast<int>(i), table, path));
  s.materials.push_back(*table.find(table.default_material));
  return static_cast<int>(s.materials.size()) - 1;
}

void link_parents(Scene::Impl& s) {
  const auto& nodes = s.data.nodes;
  const int n = static_cast<int>(nodes.size());
  s.parent.assign(n, -1);
  for (int i = 0; i < n; ++i)
    for (int c : nodes[i].children) s.parent[c] = i;
}

// Animations: every animation plays from t = 0; a later channel on the same property wins.
void bind_animations(Scene::Impl& s) {
  s.node_animation.assign(s.data.nodes.size(), {});
  for (std::size_t a = 0; a < s.data.animations.size(); ++a) {
    const auto& anim = s.data.animations[a];
    for (const auto& ch : anim.channels) {
      int p = static_cast<int>(ch.property);
      if (s.node_animation[ch.node].animation[p] >= 0)
        s.data.warnings.push_back("node " + std::to_string(ch.node) + ": animated by several channels; the last one wins");
      s.node_animation[ch.node].animation[p] = static_cast<int>(a);
      s.node_animation[ch.node].sampler[p] = ch.sampler;
      const auto& times = anim.samplers[ch.sampler].times;
      if (!times.empty()) s.end_time = std::max(s.end_time, times.back());
    }
  }
}

// A node moves when it is animated itself or lies below an animated node (parents are visited first).
void mark_moving_nodes(Scene::Impl& s) {
  const auto& nodes = s.data.nodes;
  const int n = static_cast<int>(nodes.size());
  s.moving.assign(n, false);
  detail::visit_parents_first(s.parent, [&](int i) -> const std::vector<int>& { return nodes[i].children; }, [&](int i) {
    const auto& na = s.node_animation[i];
    s.moving[i] = (s.parent[i] >= 0 && s.moving[s.parent[i]]) || na.animation[0] >= 0 || na.animation[1] >= 0 ||
                  na.animation[2] >= 0;
  });
}

void find_radar_and_camera(Scene::Impl& s, const SceneOptions& options, const std::string& path) {
  const auto& nodes = s.data.nodes;
  const int n = static_cast<int>(nodes.size());
  for (int i = 0; i < n; ++i) {
    if (nodes[i].name == options.radar_node) {
      if (s.radar_node >= 0) throw Error(path + ": two nodes are named '" + options.radar_node + "' (the radar node must be unique)");
      s.radar_node = i;
    }
    if (!options.camera_node.empty() && nodes[i].name == options.camera_node && s.camera_node < 0) s.camera_node = i;
  }
  if (s.radar_node < 0)
    throw Error(path + ": no node named '" + options.radar_node +
                "' (the radar: a node looking along its local -Z; name another with --radar-node)");
}

bool subtree_has_mesh(const std::vector<detail::NodeData>& nodes, int root) {
  std::vector<int> st{root};
  while (!st.empty()) {
    int i = st.back();
    st.pop_back();
    if (nodes[i].mesh >= 0) return true;
    for (int c : nodes[i].children) st.push_back(c);
  }
  return false;
}

// Objects: marked nodes, or each root with geometry when nothing is marked. Returns the object id of every
// node that is an object itself (0 for the others).
std::vector<int> create_objects(Scene::Impl& s, const std::vector<NodeMark>& marks, bool any_mark) {
  const auto& nodes = s.data.nodes;
  const int n = static_cast<int>(nodes.size());
  std::vector<int> object_of_node(n, 0);
  for (int i = 0; i < n; ++i) {
    bool is_object =
        any_mark ? marks[i].marked : (s.parent[i] < 0 && i != s.radar_node && i != s.camera_node && subtree_has_mesh(nodes, i));
    if (!is_object) continue;
    SceneObject o;
    o.id = static_cast<int>(s.objects.size()) + 1;
    o.node = i;
    o.name = nodes[i].name;
    o.object_class = any_mark ? marks[i].object_class : "unknown";
    s.objects.push_back(o);
    object_of_node[i] = o.id;
  }
  return object_of_node;
}

// Every node belongs to its nearest object ancestor (or itself).
void assign_node_objects(Scene::Impl& s, const std::vector<int>& object_of_node) {
  const auto& nodes = s.data.nodes;
  const int n = static_cast<int>(nodes.size());
  s.node_object.assign(n, 0);
  detail::visit_parents_first(s.parent, [&](int i) -> const std::vector<int>& { return nodes[i].children; }, [&](int i) {
    s.node_object[i] = object_of_node[i] ? object_of_node[i] : (s.parent[i] >= 0 ? s.node_object[s.parent[i]] : 0);
  });
}

// The ego: a marked object holding the radar node (or any node marked ego).
void find_ego(Scene::Impl& s, const std::vector<NodeMark>& marks, bool any_mark) {
  if (any_mark) s.ego_object = s.node_object[s.radar_node];
  for (std::size_t i = 0; i < marks.size(); ++i)
    if (marks[i].ego) s.ego_object = s.node_object[i];
}

// An object moves when any node of its subtree does.
void flag_moving_objects(Scene::Impl& s) {
  const auto& nodes = s.data.nodes;
  for (SceneObject& o : s.objects) {
    std::vector<int> st{o.node};
    while (!st.empty()) {
      int i = st.back();
      st.pop_back();
      if (s.moving[i]) o.moving = true;
      for (int c : nodes[i].children) st.push_back(c);
    }
    if (s.moving[o.node]) o.moving = true;
  }
}

// Appends mesh node i's triangles to its group (static: in world coordinates; moving: in the node's frame),
// growing its object's box in the object node's frame.
void add_mesh_node(Scene::Impl& s, const detail::FrameTransforms& rest, int i, int default_material) {
  const auto& nodes = s.data.nodes;
  const int object = s.node_object[i];
  const bool moves = s.moving[i];
  if (moves) {
    s.groups.emplace_back();
    s.groups.back().node = i;
  }
  detail::GeometryGroup& g = moves ? s.groups.back() : s.groups.front();
  const Affine& w = rest.world[i];
  const Affine to_object = object ? inverse(rest.world[s.objects[object - 1].node]) * w : Affine{};
  for (const auto& prim : s.data.meshes[nodes[i].mesh].primitives) {
    const std::uint32_t first = static_cast<std::uint32_t>(g.vertices.size() / 3);
    const std::size_t nv = prim.positions.size() / 3;
    for (std::size_t v = 0; v < nv; ++v) {
      V3 p(prim.positions[3 * v], prim.positions[3 * v + 1], prim.positions[3 * v + 2]);
      V3 q = moves ? p : w.point(p);
      g.vertices.insert(g.vertices.end(), {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z)});
      if (object) {
        V3 o = to_object.point(p);
        auto& box = s.object_box[object - 1];
        box[0] = V3(std::min(box[0].x, o.x), std::min(box[0].y, o.y), std::min(box[0].z, o.z));
        box[1] = V3(std::max(box[1].x, o.x), std::max(box[1].y, o.y), std::max(box[1].z, o.z));
      }
    }
    const int mat = prim.material >= 0 ? prim.material : default_material;
    for (std::size_t k = 0; k + 2 < prim.indices.size(); k += 3) {
      // Degenerate triangles have no surface and would give a zero normal.
      const float* a = prim.positions.data() + 3 * prim.indices[k];
      const float* b = prim.positions.data() + 3 * prim.indices[k + 1];
      const float* c = prim.positions.data() + 3 * prim.indices[k + 2];
      V3 e1(b[0] - a[0], b[1] - a[1], b[2] - a[2]), e2(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
      if (detail::norm(detail::cross(e1, e2)) <= 0.0) continue;
      for (int j = 0; j < 3; ++j) g.indices.push_back(first + prim.indices[k + j]);
      g.triangle_material.push_back(mat);
      g.triangle_object.push_back(object);
      g.triangle_gltf_material.push_back(prim.material);
      if (object) s.objects[object - 1].triangles++;
    }
  }
}

// Geometry: static mesh nodes flattened into group 0 in world coordinates; each moving mesh node its own
// group in its own frame. The ego's meshes are left out.
void build_geometry(Scene::Impl& s, int default_material) {
  const auto& nodes = s.data.nodes;
  const int n = static_cast<int>(nodes.size());
  detail::FrameTransforms rest = s.evaluate(0.0);
  s.groups.emplace_back();
  s.object_box.assign(s.objects.size(), {V3(1e300, 1e300, 1e300), V3(-1e300, -1e300, -1e300)});
  for (int i = 0; i < n; ++i) {
    if (nodes[i].mesh < 0) continue;
    const int object = s.node_object[i];
    if (object != 0 && object == s.ego_object) continue;
    add_mesh_node(s, rest, i, default_material);
  }
  for (std::size_t k = 0; k < s.objects.size(); ++k)
    if (s.objects[k].triangles == 0) s.object_box[k] = {V3(0, 0, 0), V3(0, 0, 0)};
}

// asset.extras.r2s2.hardware, passed on verbatim.
void read_scene_hardware(Scene::Impl& s, const std::string& path) {
  if (s.data.asset_extras_json.empty()) return;
  json extras = r2s2::detail::parse_json(s.data.asset_extras_json, path + ": asset extras");
  if (extras.is_object() && extras.contains("r2s2") && extras["r2s2"].is_object() && extras["r2s2"].contains("hardware"))
    s.scene_hardware_json = extras["r2s2"]["hardware"].dump();
}

}  // namespace

Scene::Scene() : impl_(std::make_unique<Impl>()) {}
Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

Scene Scene::load(const std::string& path, const SceneOptions& options) {
  Scene scene;
  Impl& s = *scene.impl_;
  s.options = options;
  s.data = detail::load_gltf(path);
  const auto& nodes = s.data.nodes;
  const int n = static_cast<int>(nodes.size());

  MaterialTable table = options.materials_path.empty() ? default_material_table() : load_material_table(options.materials_path);
  const int default_material = resolve_materials(s, table, path);
  link_parents(s);
  bind_animations(s);
  mark_moving_nodes(s);
  find_radar_and_camera(s, options, path);

  std::vector<NodeMark> marks(n);
  bool any_mark = false;
  for (int i = 0; i < n; ++i) {
    marks[i] = read_node_mark(nodes[i], i, path);
    any_mark = any_mark || marks[i].marked;
  }
  assign_node_objects(s, create_objects(s, marks, any_mark));
  find_ego(s, marks, any_mark);
  flag_moving_objects(s);

  build_geometry(s, default_material);
  read_scene_hardware(s, path);
  return scene;
}

const std::string& Scene::source() const { return impl_->data.source; }
std::string Scene::name() const { return std::filesystem::path(impl_->data.source).stem().string(); }
double Scene::animation_end_s() const { return impl_->end_time; }
std::size_t Scene::triangle_count() const {
  std::size_t t = 0;
  for (const auto& g : impl_->groups) t += g.triangle_count();
  return t;
}
const std::vector<SceneObject>& Scene::objects() const { return impl_->objects; }
const std::vector<RadarMaterial>& Scene::materials() const { return impl_->materials; }
const std::vector<std::string>& Scene::warnings() const { return impl_->data.warnings; }
const std::string& Scene::scene_hardware_json() const { return impl_->scene_hardware_json; }

Pose Scene::radar_pose(double t) const {
  detail::FrameTransforms f = impl_->evaluate(t);
  return detail::pose_from(f.world[impl_->radar_node], f.world_rate[impl_->radar_node]);
}
bool Scene::has_camera() const { return impl_->camera_node >= 0; }
Pose Scene::camera_pose(double t) const {
  detail::FrameTransforms f = impl_->evaluate(t);
  int node = impl_->camera_node >= 0 ? impl_->camera_node : impl_->radar_node;
  return detail::pose_from(f.world[node], f.world_rate[node]);
}
double Scene::camera_yfov_rad() const {
  if (impl_->camera_node < 0) return 0.0;
  int cam = impl_->data.nodes[impl_->camera_node].camera;
  if (cam < 0 || !impl_->data.cameras[cam].perspective) return 0.0;
  return impl_->data.cameras[cam].yfov_rad;
}

std::vector<ObjectState> Scene::object_states(double t) const {
  detail::FrameTransforms f = impl_->evaluate(t);
  std::vector<ObjectState> out;
  for (std::size_t k = 0; k < impl_->objects.size(); ++k) {
    const SceneObject& o = impl_->objects[k];
    if (o.id == impl_->ego_object) continue;
    const Affine& w = f.world[o.node];
    const Affine& r = f.world_rate[o.node];
    const auto& box = impl_->object_box[k];
    V3 c = 0.5 * (box[0] + box[1]);
    ObjectState st;
    st.id = o.id;
    st.centre_m = w.point(c).arr();
    st.velocity_mps = (r.a * c + r.b).arr();
    for (int a = 0; a < 3; ++a) st.size_m[a] = (box[1][a] - box[0][a]) * detail::norm(w.a.col(a));
    Quat q = detail::quaternion_of(detail::orthonormalized(w.a));
    st.rotation_xyzw = {q.x, q.y, q.z, q.w};
    out.push_back(st);
  }
  return out;
}

}  // namespace r2s2::sim
