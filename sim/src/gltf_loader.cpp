// glTF 2.0 loading with tinygltf: the only file that sees tinygltf types. It copies what the simulator
// needs into SceneData and checks everything it reads (indices, accessor bounds, finiteness), so a bad
// file fails here with a message naming the element rather than later with a wrong picture.
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <set>

#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "scene_data.h"

namespace r2s2::sim::detail {
namespace {

// Elements one accessor may hold: 2^26 (67 million) bounds one accessor's decoded copy (doubles, at most 4
// components) to 2 GiB; raise it here for larger meshes.
constexpr std::size_t kMaxAccessorElements = std::size_t(1) << 26;


// Extensions a file may list as required. KHR_mesh_quantization only widens the accessor types, which
// read_accessor handles; the others change only how a surface looks to a camera, never its geometry.
const std::set<std::string> kSupportedRequiredExtensions = {
    "KHR_mesh_quantization",          "KHR_texture_transform",      "KHR_materials_unlit",
    "KHR_materials_emissive_strength", "KHR_materials_ior",          "KHR_materials_specular",
    "KHR_materials_transmission",     "KHR_materials_volume",       "KHR_materials_clearcoat",
    "KHR_materials_sheen",            "KHR_materials_pbrSpecularGlossiness", "KHR_texture_basisu",
    "KHR_materials_variants",         "KHR_materials_iridescence", "KHR_materials_anisotropy"};

// Image payloads are irrelevant to the radar; skipping their decoding also keeps a missing or exotic
// texture from failing an otherwise usable scene.
bool ignore_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                  void*) {
  return true;
}

class Reader {
 public:
  Reader(const tinygltf::Model& model, std::string source) : m_(model), src_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& what) const { throw Error(src_ + ": " + what); }

  // Reads accessor `index` as doubles (count x components), applying normalisation and sparse
  // substitution. `allowed_types` are TINYGLTF_TYPE_*; `allow_int` admits integer component types.
  std::vector<double> read_accessor(int index, const std::vector<int>& allowed_types, bool allow_int,
                                    const std::string& what, int* components_out = nullptr) const {
    const std::string name = what + " (accessor " + std::to_string(index) + ")";
    if (index < 0 || index >= static_cast<int>(m_.accessors.size()))
      fail(what + ": accessor index " + std::to_string(index) + " does not exist (file has " +
           std::to_string(m_.accessors.size()) + ")");
    const tinygltf::Accessor& a = m_.accessors[index];
    bool type_ok = false;
    for (int t : allowed_types) type_ok = type_ok || a.type == t;
    if (!type_ok) fail(name + ": has element type " + type_name(a.type) + ", expected " + types_list(allowed_types));
    const int comps = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type));
    const int csize = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType));
    if (comps <= 0 || csize <= 0) fail(name + ": unknown component type " + std::to_string(a.componentType));
    if (a.componentType == TINYGLTF_COMPONENT_TYPE_DOUBLE)
      fail(name + ": double components are not valid glTF 2.0");
    if (!allow_int && a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && !a.normalized)
      fail(name + ": must hold floats (or normalised integers with KHR_mesh_quantization)");
    if (components_out) *components_out = comps;
    const std::size_t count = a.count;
    // Claimed sizes are checked against the bytes present before anything is allocated: a small file whose
    // accessor claims a billion elements must fail here, not in the allocator.
    if (count > kMaxAccessorElements)
      fail(name + ": claims " + std::to_string(count) + " elements, more than the loader's limit of " +
           std::to_string(kMaxAccessorElements) + " per accessor");
    const std::size_t elem = static_cast<std::size_t>(comps) * static_cast<std::size_t>(csize);
    const std::uint8_t* base = nullptr;
    std::size_t stride = elem;
    if (a.bufferView >= 0) {
      base = view_data(a.bufferView, name);
      const tinygltf::BufferView& bv = m_.bufferViews[a.bufferView];
      stride = bv.byteStride ? bv.byteStride : elem;
      if (stride < elem) fail(name + ": byteStride " + std::to_string(stride) + " is smaller than one element (" +
                              std::to_string(elem) + " bytes)");
      const bool fits = count == 0 || (a.byteOffset <= bv.byteLength && elem <= bv.byteLength - a.byteOffset &&
                                       (count - 1) <= (bv.byteLength - a.byteOffset - elem) / stride);
      if (!fits)
        fail(name + ": " + std::to_string(count) + " elements at offset " + std::to_string(a.byteOffset) +
             " run past the end of bufferView " + std::to_string(a.bufferView) + " (" + std::to_string(bv.byteLength) +
             " bytes)");
    }
    std::vector<double> out(count * static_cast<std::size_t>(comps), 0.0);
    if (a.bufferView >= 0) {
      for (std::size_t i = 0; i < count; ++i)
        for (int c = 0; c < comps; ++c)
          out[i * comps + c] = component(base + a.byteOffset + i * stride + static_cast<std::size_t>(c * csize),
                                         a.componentType, a.normalized);
    } else if (!a.sparse.isSparse) {
      fail(name + ": has neither a bufferView nor sparse data");
    }
    if (a.sparse.isSparse) apply_sparse(a, comps, name, out);
    for (double v : out)
      if (!std::isfinite(v)) fail(name + ": holds a non-finite value");
    return out;
  }

  const std::uint8_t* view_data(int view, const std::string& name) const {
    if (view < 0 || view >= static_cast<int>(m_.bufferViews.size()))
      fail(name + ": bufferView " + std::to_string(view) + " does not exist");
    const tinygltf::BufferView& bv = m_.bufferViews[view];
    if (bv.buffer < 0 || bv.buffer >= static_cast<int>(m_.buffers.size()))
      fail(name + ": bufferView " + std::to_string(view) + " names buffer " + std::to_string(bv.buffer) +
           ", which does not exist");
    const tinygltf::Buffer& b = m_.buffers[bv.buffer];
    if (bv.byteOffset + bv.byteLength > b.data.size())
      fail(name + ": bufferView " + std::to_string(view) + " (offset " + std::to_string(bv.byteOffset) + ", length " +
           std::to_string(bv.byteLength) + ") runs past the end of buffer " + std::to_string(bv.buffer) + " (" +
           std::to_string(b.data.size()) + " bytes" + (b.uri.empty() ? "" : ", uri '" + b.uri + "'") + ")");
    return b.data.data() + bv.byteOffset;
  }

 private:
  static double component(const std::uint8_t* p, int type, bool normalized) {
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float f;
        std::memcpy(&f, p, 4);
        return f;
      }
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        std::int8_t v;
        std::memcpy(&v, p, 1);
        return normalized ? std::max(v / 127.0, -1.0) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? std::max(v / 32767.0, -1.0) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? v / 65535.0 : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return normalized ? v / 4294967295.0 : v;
      }
      default: return 0.0;
    }
  }

  void apply_sparse(const tinygltf::Accessor& a, int comps, const std::string& name, std::vector<double>& out) const {
    const int n = a.sparse.count;
    if (n < 0 || static_cast<std::size_t>(n) > a.count) fail(name + ": sparse count " + std::to_string(n) + " is invalid");
    const int itype = a.sparse.indices.componentType;
    const int isize = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(itype));
    if (itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail(name + ": sparse indices must be unsigned integers");
    const int csize = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType));
    const std::uint8_t* idx = view_data(a.sparse.indices.bufferView, name + " sparse indices");
    const std::uint8_t* val = view_data(a.sparse.values.bufferView, name + " sparse values");
    const auto& iview = m_.bufferViews[a.sparse.indices.bufferView];
    const auto& vview = m_.bufferViews[a.sparse.values.bufferView];
    const std::size_t ioff = static_cast<std::size_t>(a.sparse.indices.byteOffset);
    const std::size_t voff = static_cast<std::size_t>(a.sparse.values.byteOffset);
    if (ioff + static_cast<std::size_t>(n) * isize > iview.byteLength ||
        voff + static_cast<std::size_t>(n) * comps * csize > vview.byteLength)
      fail(name + ": sparse data runs past the end of its bufferView");
    for (int i = 0; i < n; ++i) {
      const double target = component(idx + ioff + static_cast<std::size_t>(i) * isize, itype, false);
      if (target < 0 || target >= static_cast<double>(a.count))
        fail(name + ": sparse index " + std::to_string(static_cast<long long>(target)) + " is out of range");
      const std::size_t t = static_cast<std::size_t>(target);
      for (int c = 0; c < comps; ++c)
        out[t * comps + c] = component(val + voff + (static_cast<std::size_t>(i) * comps + c) * csize, a.componentType,
                                       a.normalized);
    }
  }

  static std::string type_name(int t) {
    switch (t) {
      case TINYGLTF_TYPE_SCALAR: return "SCALAR";
      case TINYGLTF_TYPE_VEC2: return "VEC2";
      case TINYGLTF_TYPE_VEC3: return "VEC3";
      case TINYGLTF_TYPE_VEC4: return "VEC4";
      case TINYGLTF_TYPE_MAT2: return "MAT2";
      case TINYGLTF_TYPE_MAT3: return "MAT3";
      case TINYGLTF_TYPE_MAT4: return "MAT4";
      default: return "unknown (" + std::to_string(t) + ")";
    }
  }
  static std::string types_list(const std::vector<int>& ts) {
    std::string s;
    for (std::size_t i = 0; i < ts.size(); ++i) s += (i ? " or " : "") + type_name(ts[i]);
    return s;
  }

  const tinygltf::Model& m_;
  std::string src_;
};

std::string node_label(const tinygltf::Model& m, int i) {
  const std::string& n = m.nodes[i].name;
  return "node " + std::to_string(i) + (n.empty() ? "" : " '" + n + "'");
}

void convert_meshes(const tinygltf::Model& m, const Reader& r, SceneData& out) {
  for (std::size_t mi = 0; mi < m.meshes.size(); ++mi) {
    const tinygltf::Mesh& mesh = m.meshes[mi];
    MeshData md;
    md.name = mesh.name;
    const std::string mlabel = "mesh " + std::to_string(mi) + (mesh.name.empty() ? "" : " '" + mesh.name + "'");
    for (double w : mesh.weights)
      if (w != 0.0) r.fail(mlabel + ": morph target weights are not supported");
    for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const tinygltf::Primitive& p = mesh.primitives[pi];
      const std::string plabel = mlabel + " primitive " + std::to_string(pi);
      if (p.mode != TINYGLTF_MODE_TRIANGLES && p.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
          p.mode != TINYGLTF_MODE_TRIANGLE_FAN && p.mode != -1) {
        out.warnings.push_back(plabel + ": points and lines have no surface; skipped");
        continue;
      }
      if (p.extensions.count("KHR_draco_mesh_compression"))
        r.fail(plabel + ": Draco-compressed geometry is not supported");
      auto pos = p.attributes.find("POSITION");
      if (pos == p.attributes.end()) r.fail(plabel + ": has no POSITION attribute");
      if (p.material < -1 || p.material >= static_cast<int>(m.materials.size()))
        r.fail(plabel + ": material " + std::to_string(p.material) + " does not exist");
      PrimitiveData pd;
      pd.material = p.material;
      std::vector<double> xyz = r.read_accessor(pos->second, {TINYGLTF_TYPE_VEC3}, true, plabel + " POSITION");
      pd.positions.assign(xyz.begin(), xyz.end());
      const std::size_t nv = xyz.size() / 3;
      std::vector<std::uint32_t> order;
      if (p.indices >= static_cast<int>(m.accessors.size()))
        r.fail(plabel + ": indices accessor " + std::to_string(p.indices) + " does not exist");
      if (p.indices >= 0) {
        const tinygltf::Accessor& ia = m.accessors[static_cast<std::size_t>(p.indices)];
        if (ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
            ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
          r.fail(plabel + " indices (accessor " + std::to_string(p.indices) + "): must be unsigned integers");
        std::vector<double> idx = r.read_accessor(p.indices, {TINYGLTF_TYPE_SCALAR}, true, plabel + " indices");
        order.reserve(idx.size());
        for (double v : idx) {
          if (v >= static_cast<double>(nv))
            r.fail(plabel + " indices: index " + std::to_string(static_cast<long long>(v)) + " exceeds the " +
                   std::to_string(nv) + " vertices");
          order.push_back(static_cast<std::uint32_t>(v));
        }
      } else {
        order.resize(nv);
        for (std::size_t i = 0; i < nv; ++i) order[i] = static_cast<std::uint32_t>(i);
      }
      if (p.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        for (std::size_t i = 2; i < order.size(); ++i) {
          if (i % 2 == 0) pd.indices.insert(pd.indices.end(), {order[i - 2], order[i - 1], order[i]});
          else pd.indices.insert(pd.indices.end(), {order[i - 1], order[i - 2], order[i]});
        }
      } else if (p.mode == TINYGLTF_MODE_TRIANGLE_FAN) {
        for (std::size_t i = 2; i < order.size(); ++i) pd.indices.insert(pd.indices.end(), {order[0], order[i - 1], order[i]});
      } else {
        if (order.size() % 3 != 0)
          r.fail(plabel + ": " + std::to_string(order.size()) + " triangle indices is not a multiple of 3");
        pd.indices = std::move(order);
      }
      md.primitives.push_back(std::move(pd));
    }
    out.meshes.push_back(std::move(md));
  }
}

void convert_nodes(const tinygltf::Model& m, const Reader& r, SceneData& out) {
  const int n = static_cast<int>(m.nodes.size());
  std::vector<int> parent(n, -1);
  for (int i = 0; i < n; ++i) {
    const tinygltf::Node& node = m.nodes[i];
    NodeData nd;
    nd.name = node.name;
    nd.extras_json = node.extras_json_string;
    const std::string label = node_label(m, i);
    if (node.mesh < -1 || node.mesh >= static_cast<int>(m.meshes.size()))
      r.fail(label + ": mesh " + std::to_string(node.mesh) + " does not exist");
    if (node.camera < -1 || node.camera >= static_cast<int>(m.cameras.size()))
      r.fail(label + ": camera " + std::to_string(node.camera) + " does not exist");
    if (node.skin >= 0 && node.mesh >= 0) r.fail(label + ": skinned meshes are not supported");
    for (double w : node.weights)
      if (w != 0.0) r.fail(label + ": morph target weights are not supported");
    nd.mesh = node.mesh;
    nd.camera = node.camera;
    for (int c : node.children) {
      if (c < 0 || c >= n) r.fail(label + ": child " + std::to_string(c) + " does not exist");
      if (parent[c] >= 0) r.fail(node_label(m, c) + ": has two parents (" + std::to_string(parent[c]) + " and " +
                                 std::to_string(i) + ")");
      if (c == i) r.fail(label + ": is its own child");
      parent[c] = i;
      nd.children.push_back(c);
    }
    auto finite = [&](const std::vector<double>& v, const char* what) {
      for (double x : v)
        if (!std::isfinite(x)) r.fail(label + ": " + what + " holds a non-finite value");
    };
    if (!node.matrix.empty()) {
      if (node.matrix.size() != 16) r.fail(label + ": matrix must have 16 numbers");
      finite(node.matrix, "matrix");
      nd.has_matrix = true;
      for (int k = 0; k < 16; ++k) nd.matrix[k] = node.matrix[k];
    }
    if (!node.translation.empty()) {
      if (node.translation.size() != 3) r.fail(label + ": translation must have 3 numbers");
      finite(node.translation, "translation");
      for (int k = 0; k < 3; ++k) nd.translation[k] = node.translation[k];
    }
    if (!node.rotation.empty()) {
      if (node.rotation.size() != 4) r.fail(label + ": rotation must have 4 numbers");
      finite(node.rotation, "rotation");
      for (int k = 0; k < 4; ++k) nd.rotation[k] = node.rotation[k];
      const double q2 = nd.rotation[0] * nd.rotation[0] + nd.rotation[1] * nd.rotation[1] +
                        nd.rotation[2] * nd.rotation[2] + nd.rotation[3] * nd.rotation[3];
      if (q2 < 1e-12) r.fail(label + ": rotation quaternion is zero");
    }
    if (!node.scale.empty()) {
      if (node.scale.size() != 3) r.fail(label + ": scale must have 3 numbers");
      finite(node.scale, "scale");
      for (int k = 0; k < 3; ++k) nd.scale[k] = node.scale[k];
    }
    out.nodes.push_back(std::move(nd));
  }
  // A cycle leaves nodes that no root reaches although each has one parent.
  std::vector<bool> reached(n, false);
  visit_parents_first(parent, [&](int i) -> const std::vector<int>& { return out.nodes[i].children; },
                      [&](int i) { reached[i] = true; });
  for (int i = 0; i < n; ++i)
    if (!reached[i]) r.fail(node_label(m, i) + ": is part of a cycle in the node hierarchy");

  if (!m.scenes.empty()) {
    int s = m.defaultScene >= 0 ? m.defaultScene : 0;
    if (s >= static_cast<int>(m.scenes.size())) r.fail("scene " + std::to_string(s) + " does not exist");
    for (int root : m.scenes[s].nodes) {
      if (root < 0 || root >= n) r.fail("scene " + std::to_string(s) + ": node " + std::to_string(root) + " does not exist");
      if (parent[root] >= 0) r.fail("scene " + std::to_string(s) + ": root " + node_label(m, root) + " has a parent");
      out.roots.push_back(root);
    }
  } else {
    for (int i = 0; i < n; ++i)
      if (parent[i] < 0) out.roots.push_back(i);
  }
}

void convert_animations(const tinygltf::Model& m, const Reader& r, SceneData& out) {
  for (std::size_t ai = 0; ai < m.animations.size(); ++ai) {
    const tinygltf::Animation& anim = m.animations[ai];
    const std::string alabel = "animation " + std::to_string(ai) + (anim.name.empty() ? "" : " '" + anim.name + "'");
    AnimationData ad;
    ad.name = anim.name;
    std::vector<int> width(anim.samplers.size(), 0);
    for (const tinygltf::AnimationChannel& ch : anim.channels) {
      if (ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size()))
        r.fail(alabel + ": channel sampler " + std::to_string(ch.sampler) + " does not exist");
      if (ch.target_node < 0) continue;  // a channel without a node targets an extension; nothing moves
      if (ch.target_node >= static_cast<int>(m.nodes.size()))
        r.fail(alabel + ": channel targets node " + std::to_string(ch.target_node) + ", which does not exist");
      AnimationChannel c;
      c.node = ch.target_node;
      c.sampler = ch.sampler;
      if (ch.target_path == "translation") c.property = AnimatedProperty::Translation;
      else if (ch.target_path == "rotation") c.property = AnimatedProperty::Rotation;
      else if (ch.target_path == "scale") c.property = AnimatedProperty::Scale;
      else if (ch.target_path == "weights")
        r.fail(alabel + ": animates morph target weights of " + node_label(m, ch.target_node) + ", which is not supported");
      else
        r.fail(alabel + ": unknown target path '" + ch.target_path + "'");
      if (!m.nodes[c.node].matrix.empty())
        r.fail(alabel + ": animates " + node_label(m, c.node) + ", which has a matrix (glTF forbids this)");
      const int w = c.property == AnimatedProperty::Rotation ? 4 : 3;
      if (width[ch.sampler] != 0 && width[ch.sampler] != w)
        r.fail(alabel + ": sampler " + std::to_string(ch.sampler) + " drives properties of different sizes");
      width[ch.sampler] = w;
      ad.channels.push_back(c);
    }
    for (std::size_t si = 0; si < anim.samplers.size(); ++si) {
      const tinygltf::AnimationSampler& s = anim.samplers[si];
      const std::string slabel = alabel + " sampler " + std::to_string(si);
      AnimationSampler sd;
      sd.width = width[si] ? width[si] : 3;
      if (s.interpolation.empty() || s.interpolation == "LINEAR") sd.interpolation = Interpolation::Linear;
      else if (s.interpolation == "STEP") sd.interpolation = Interpolation::Step;
      else if (s.interpolation == "CUBICSPLINE") sd.interpolation = Interpolation::CubicSpline;
      else r.fail(slabel + ": unknown interpolation '" + s.interpolation + "'");
      if (width[si] != 0) {
        sd.times = r.read_accessor(s.input, {TINYGLTF_TYPE_SCALAR}, false, slabel + " input");
        if (sd.times.empty()) r.fail(slabel + ": has no key frames");
        for (std::size_t k = 1; k < sd.times.size(); ++k)
          if (!(sd.times[k] > sd.times[k - 1])) r.fail(slabel + ": key times must increase strictly");
        int comps = 0;
        sd.values = r.read_accessor(s.output, {sd.width == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3}, false,
                                    slabel + " output", &comps);
        const std::size_t per_key = static_cast<std::size_t>(sd.width) * (sd.interpolation == Interpolation::CubicSpline ? 3 : 1);
        if (sd.values.size() != sd.times.size() * per_key)
          r.fail(slabel + ": output holds " + std::to_string(sd.values.size() / static_cast<std::size_t>(sd.width)) +
                 " elements for " + std::to_string(sd.times.size()) + " key frames (" +
                 (sd.interpolation == Interpolation::CubicSpline ? "CUBICSPLINE needs 3 per key" : "needs 1 per key") + ")");
      }
      ad.samplers.push_back(std::move(sd));
    }
    out.animations.push_back(std::move(ad));
  }
}

}  // namespace

SceneData load_gltf(const std::string& path) {
  require_regular_file(path);
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw Error(path + ": cannot open scene file");
  char magic[4] = {0, 0, 0, 0};
  probe.read(magic, 4);
  probe.close();
  const bool binary = std::memcmp(magic, "glTF", 4) == 0;

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&ignore_image, nullptr);
  loader.SetStoreOriginalJSONForExtrasAndExtensions(true);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                   : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    throw Error(path + ": not a loadable glTF 2.0 file: " + (err.empty() ? std::string("unknown error") : err));
  }
  if (!model.asset.version.empty() && model.asset.version.rfind("2.", 0) != 0)
    throw Error(path + ": glTF version " + model.asset.version + " is not 2.x");
  for (const std::string& ext : model.extensionsRequired)
    if (!kSupportedRequiredExtensions.count(ext))
      throw Error(path + ": requires the glTF extension " + ext + ", which r2s2 sim does not support");
  for (std::size_t i = 0; i < model.buffers.size(); ++i)
    if (model.buffers[i].data.empty() && !model.buffers[i].uri.empty())
      throw Error(path + ": buffer " + std::to_string(i) + " ('" + model.buffers[i].uri + "') could not be loaded");

  SceneData out;
  out.source = path;
  out.asset_extras_json = model.asset.extras_json_string;
  if (!warn.empty()) out.warnings.push_back(warn);
  Reader r(model, path);
  convert_meshes(model, r, out);
  convert_nodes(model, r, out);
  convert_animations(model, r, out);
  for (const tinygltf::Material& mat : model.materials) {
    MaterialData md;
    md.name = mat.name;
    md.extras_json = mat.extras_json_string;
    const auto& f = mat.pbrMetallicRoughness.baseColorFactor;
    if (f.size() == 4)
      for (int k = 0; k < 4; ++k) md.base_color[k] = f[k];
    out.materials.push_back(md);
  }
  for (const tinygltf::Camera& cam : model.cameras) {
    CameraData cd;
    cd.perspective = cam.type != "orthographic";
    if (cd.perspective) {
      if (!(cam.perspective.yfov > 0) || !std::isfinite(cam.perspective.yfov))
        throw Error(path + ": camera '" + cam.name + "' has no valid yfov");
      cd.yfov_rad = cam.perspective.yfov;
      cd.aspect = cam.perspective.aspectRatio;
    }
    out.cameras.push_back(cd);
  }
  return out;
}

}  // namespace r2s2::sim::detail
