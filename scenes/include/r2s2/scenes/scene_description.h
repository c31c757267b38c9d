#pragma once
// A neutral in-memory scene (meshes, nodes with TRS, materials with extras, animations, cameras) and its
// glTF 2.0 writer. The procedural generator builds one of these; write_gltf_scene() turns it into a .glb
// (binary, one JSON chunk and one BIN chunk) or a .gltf (JSON with an external .bin, or embedded).
// Axes and units are glTF's: metres, +Y up, right-handed; see docs/conventions.md and scenes/reference/README.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace r2s2::scenes {

using Vec3d = std::array<double, 3>;
using Quatd = std::array<double, 4>;  // (x, y, z, w), glTF order

struct SceneMaterial {
  std::string name;
  std::array<double, 4> base_color{0.8, 0.8, 0.8, 1.0};  // linear RGBA in [0, 1]
  double metallic = 0.0;                                  // glTF metallicFactor in [0, 1]
  double roughness = 0.5;                                 // glTF roughnessFactor in [0, 1]
  bool double_sided = false;                              // glTF doubleSided
  std::string extras_json;                                // JSON object text for material.extras; empty = none
};

// One triangle list with one material. Positions are metres in the mesh frame. No normals are written:
// glTF viewers then use flat normals, which is what faceted radar-scale geometry wants.
struct ScenePrimitive {
  std::vector<float> positions;         // x, y, z per vertex
  std::vector<std::uint32_t> indices;   // three per triangle, counter-clockwise seen from outside
  int material = -1;                    // index into SceneDescription::materials; -1 = glTF default
};

struct SceneMesh {
  std::string name;
  std::vector<ScenePrimitive> primitives;
};

struct SceneCamera {
  std::string name;
  double yfov_rad = 1.0;       // rad, vertical field of view
  double aspect_ratio = 0.0;   // width / height; 0 = not written (the viewport decides)
  double znear_m = 0.1;        // m
  double zfar_m = 0.0;         // m; 0 = infinite projection
};

struct SceneNode {
  std::string name;
  int mesh = -1;                      // index into meshes, -1 = none
  int camera = -1;                    // index into cameras, -1 = none
  Vec3d translation{0.0, 0.0, 0.0};   // m, in the parent frame
  Quatd rotation{0.0, 0.0, 0.0, 1.0}; // unit quaternion (x, y, z, w)
  Vec3d scale{1.0, 1.0, 1.0};
  std::vector<int> children;          // node indices
  std::string extras_json;            // JSON object text for node.extras; empty = none
};

enum class AnimationPath { Translation, Rotation, Scale };
enum class AnimationInterpolation { Linear, Step, CubicSpline };

// One sampler driving one node property. values holds 3 (translation, scale) or 4 (rotation) numbers per
// key; CUBICSPLINE keys hold (in-tangent, value, out-tangent), so three times as many.
struct AnimationTrack {
  int node = -1;
  AnimationPath path = AnimationPath::Translation;
  AnimationInterpolation interpolation = AnimationInterpolation::Linear;
  std::vector<double> times;   // s, strictly increasing, >= 0
  std::vector<double> values;
};

struct SceneAnimation {
  std::string name;
  std::vector<AnimationTrack> tracks;
};

struct SceneDescription {
  std::string scene_name = "scene";
  std::string generator = "r2s2";      // asset.generator
  std::string asset_extras_json;       // JSON object text for asset.extras; empty = none
  std::vector<SceneMaterial> materials;
  std::vector<SceneMesh> meshes;
  std::vector<SceneCamera> cameras;
  std::vector<SceneNode> nodes;
  std::vector<int> root_nodes;         // nodes of the default scene
  std::vector<SceneAnimation> animations;
};

struct GltfWriteOptions {
  bool embed_buffer = false;  // .gltf only: put the binary buffer in a base64 data URI instead of NAME.bin
};

// Checks the description (indices in range, finite numbers, key counts, JSON extras that parse) and throws
// r2s2::Error naming the offending element.
void validate_scene(const SceneDescription& scene);

// The .glb bytes of a scene (validated first). Same description, same bytes.
std::vector<std::uint8_t> encode_glb(const SceneDescription& scene);

// Writes path atomically as .glb or .gltf, chosen by its extension (case-insensitive); a .gltf gets its
// buffer in PATH_STEM.bin beside it unless options.embed_buffer. Any other extension is an error.
void write_gltf_scene(const SceneDescription& scene, const std::string& path, const GltfWriteOptions& options = {});

// Evaluates an animation track at time t (clamped to its first and last key), with glTF's interpolation
// rules (rotation: normalised slerp for LINEAR). Returns 3 or 4 numbers.
std::vector<double> evaluate_track(const AnimationTrack& track, double t);

// The node's transform at time t with every animation applied, as a column-major 4x4 matrix; world = true
// composes the parents' transforms too.
std::array<double, 16> node_matrix_at(const SceneDescription& scene, int node, double t, bool world = true);

// Index of the first node with this name, -1 if none.
int find_node(const SceneDescription& scene, const std::string& name);

// Counts of what a scene holds, for summaries and tests.
std::size_t count_triangles(const SceneDescription& scene);

}  // namespace r2s2::scenes
