#pragma once
// The parts of a glTF 2.0 file the simulator uses, as plain C++ data. gltf_loader.cpp fills it (the only
// file that sees tinygltf); everything else reads this.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace r2s2::sim::detail {

enum class Interpolation { Step, Linear, CubicSpline };
enum class AnimatedProperty { Translation, Rotation, Scale };

struct AnimationSampler {
  std::vector<double> times;   // s, strictly increasing key times
  std::vector<double> values;  // per key: width values (STEP/LINEAR) or in-tangent, value, out-tangent (CUBICSPLINE)
  int width = 3;               // 3 for translation/scale, 4 for rotation (x, y, z, w)
  Interpolation interpolation = Interpolation::Linear;
};

struct AnimationChannel {
  int node = -1;
  AnimatedProperty property = AnimatedProperty::Translation;
  int sampler = -1;  // index into the animation's samplers
};

struct AnimationData {
  std::string name;
  std::vector<AnimationSampler> samplers;
  std::vector<AnimationChannel> channels;
};

struct PrimitiveData {
  std::vector<float> positions;     // x, y, z per vertex in the mesh's frame (metres)
  std::vector<std::uint32_t> indices;  // three per triangle (strips and fans already unrolled)
  int material = -1;                // glTF material index; -1 = none
};

struct MeshData {
  std::string name;
  std::vector<PrimitiveData> primitives;
};

struct NodeData {
  std::string name;
  int mesh = -1;
  int camera = -1;
  std::vector<int> children;
  bool has_matrix = false;
  std::array<double, 16> matrix{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // column-major, as glTF
  std::array<double, 3> translation{0, 0, 0};
  std::array<double, 4> rotation{0, 0, 0, 1};  // quaternion x, y, z, w
  std::array<double, 3> scale{1, 1, 1};
  std::string extras_json;  // the node's "extras" as JSON text; empty = none
};

struct MaterialData {
  std::string name;
  std::string extras_json;                       // the material's "extras" as JSON text; empty = none
  std::array<double, 4> base_color{1, 1, 1, 1};  // pbrMetallicRoughness.baseColorFactor (camera render)
};

struct CameraData {
  bool perspective = true;
  double yfov_rad = 0.8;  // vertical field of view (perspective)
  double aspect = 0.0;    // width / height; 0 = unspecified
};

struct SceneData {
  std::string source;  // file path, for messages
  std::vector<NodeData> nodes;
  std::vector<int> roots;  // root nodes of the displayed scene
  std::vector<MeshData> meshes;
  std::vector<MaterialData> materials;
  std::vector<AnimationData> animations;
  std::vector<CameraData> cameras;
  std::string asset_extras_json;      // asset.extras as JSON text; empty = none
  std::vector<std::string> warnings;  // things ignored on purpose (points and lines, textures)
};

// Loads a .gltf or .glb file (told apart by the binary magic). Throws r2s2::Error naming the file and
// the offending element on anything it cannot represent faithfully.
SceneData load_gltf(const std::string& path);

// Visits every node once, each after its parent, walking depth first from every root (a node with no
// parent) in index order. `children(i)` lists node i's children. Nodes on a cycle are never visited.
template <class Children, class Visit>
void visit_parents_first(const std::vector<int>& parent, const Children& children, Visit visit) {
  std::vector<int> stack;
  for (int i = 0; i < static_cast<int>(parent.size()); ++i)
    if (parent[i] < 0) stack.push_back(i);
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    visit(i);
    for (int c : children(i)) stack.push_back(c);
  }
}

}  // namespace r2s2::sim::detail
