#pragma once
// Scene internals shared by scene.cpp, the tracer and the camera.
#include <cstdint>
#include <vector>

#include "geom.h"
#include "r2s2/sim/scene.h"
#include "scene_data.h"

namespace r2s2::sim {

namespace detail {

// Triangles that move together: the static scenery (already in world coordinates) or one mesh node that
// is animated or below an animated node (in the node's own frame).
struct GeometryGroup {
  int node = -1;                         // node whose world transform places it; -1 = static, world frame
  std::vector<float> vertices;           // x, y, z per vertex
  std::vector<std::uint32_t> indices;    // three per triangle
  std::vector<int> triangle_material;    // index into Scene::materials()
  std::vector<int> triangle_object;      // object id, 0 = none
  std::vector<int> triangle_gltf_material;  // glTF material (camera colour), -1 = none
  std::size_t triangle_count() const { return indices.size() / 3; }
};

// World transform of every node and its time derivative.
struct FrameTransforms {
  std::vector<Affine> world;
  std::vector<Affine> world_rate;
};

struct NodeAnimation {
  // Per property (translation, rotation, scale): animation and sampler index, -1 = not animated.
  int animation[3] = {-1, -1, -1};
  int sampler[3] = {-1, -1, -1};
};

Pose pose_from(const Affine& world, const Affine& world_rate);

}  // namespace detail

struct Scene::Impl {
  detail::SceneData data;
  SceneOptions options;
  std::vector<RadarMaterial> materials;
  std::vector<SceneObject> objects;
  std::vector<int> parent;                 // per node, -1 for roots
  std::vector<bool> moving;                // per node: animated itself or below an animated node
  std::vector<int> node_object;            // per node: object id (0 = none)
  std::vector<detail::NodeAnimation> node_animation;
  std::vector<detail::GeometryGroup> groups;  // [0] is the static group (possibly empty)
  std::vector<std::array<detail::V3, 2>> object_box;  // per object (index id-1): min, max in the object node frame
  int radar_node = -1;
  int camera_node = -1;
  int ego_object = 0;  // object carrying the radar (excluded from tracing); 0 = none
  double end_time = 0.0;
  std::string scene_hardware_json;

  detail::FrameTransforms evaluate(double time_s) const;
};

}  // namespace r2s2::sim
