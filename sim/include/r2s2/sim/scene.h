#pragma once
// Scenes for the simulator: a glTF 2.0 file (.gltf or .glb) with its node hierarchy, triangle meshes,
// radar materials and animations, evaluated at any time. Conventions, the extras schema and the
// material table: docs/sim.md and scenes/reference/materials.json.
//
// Units are metres and seconds; glTF is right-handed with +Y up. The radar is the node named `radar`
// (SceneOptions::radar_node); it looks along its local -Z with +Y up and +X to its right, like a glTF
// camera, and may be animated (the ego trajectory).
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "r2s2/core/radar_config.h"

namespace r2s2::sim {

// Electromagnetic properties of a surface at the radar's frequency.
struct RadarMaterial {
  std::string name;                    // table name ("metal", "concrete", ...) or the glTF material's name
  double relative_permittivity = 5.24;  // real part of the relative permittivity (>= 1)
  double conductivity_s_per_m = 1.38;   // S/m, gives the imaginary part sigma / (omega eps0)
  double roughness = 0.4;               // fraction of the reflected power scattered diffusely, [0, 1]
  double specular_lobe_deg = 8.0;       // deg, 1-sigma angular spread of the specular part around the mirror direction
};

struct MaterialTable {
  std::string default_material;          // used by glTF materials without radar extras and by primitives without a material
  std::vector<RadarMaterial> materials;  // by name, unique
  const RadarMaterial* find(const std::string& name) const;  // nullptr when absent
};

// The table compiled in from scenes/reference/materials.json.
MaterialTable default_material_table();
// Parses a table in the scenes/reference/materials.json schema; unknown keys and bad values throw r2s2::Error.
MaterialTable material_table_from_json(const std::string& json_text, const std::string& source);
MaterialTable load_material_table(const std::string& path);

// Position, orientation and motion of a node at one time, in the world frame.
struct Pose {
  Vec3 position_m{0, 0, 0};
  std::array<double, 4> rotation_xyzw{0, 0, 0, 1};  // world-from-local rotation (scale removed)
  Vec3 velocity_mps{0, 0, 0};                       // of the node's origin
  Vec3 angular_velocity_radps{0, 0, 0};             // world frame
  // Columns of the rotation: the node's +X, +Y, +Z axes in world coordinates.
  Vec3 axis(int i) const;
  // World direction of a local direction and back.
  Vec3 to_world(const Vec3& local_direction) const;
  Vec3 to_local(const Vec3& world_direction) const;
};

// An object for ground truth: a node marked with extras {"class": ...} (see docs/sim.md) or, in files
// without such marks, each root node holding geometry.
struct SceneObject {
  int id = 0;                // 1, 2, ... (0 means "no object" in id images and path lists)
  int node = -1;             // glTF node index
  std::string name;          // node name
  std::string object_class;  // "car", "pedestrian", ...; "unknown" when unmarked
  bool moving = false;       // animated, or below an animated node
  std::size_t triangles = 0;
};

// An object's oriented bounding box and motion at one time (world frame).
struct ObjectState {
  int id = 0;
  Vec3 centre_m{0, 0, 0};                           // box centre
  Vec3 velocity_mps{0, 0, 0};                       // velocity of the box centre
  Vec3 size_m{0, 0, 0};                             // box edge lengths along its own axes
  std::array<double, 4> rotation_xyzw{0, 0, 0, 1};  // box axes = the object node's axes
};

struct SceneOptions {
  std::string radar_node = "radar";    // name of the radar node; required
  std::string camera_node = "camera";  // name of the optional camera node; the radar pose is used when absent
  std::string materials_path;          // material table JSON; empty = the built-in scenes/reference/materials.json
};

class Scene {
 public:
  // Loads a .gltf or .glb file. Throws r2s2::Error naming the file and the problem for anything the
  // simulator cannot use faithfully (bad accessors, missing buffers, unsupported required extensions,
  // skins or morph targets, a missing radar node, unknown material classes).
  static Scene load(const std::string& path, const SceneOptions& options = {});
  ~Scene();
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;

  const std::string& source() const;  // the path it was loaded from
  std::string name() const;           // file name without directory and extension
  double animation_end_s() const;     // last key time of any animation; 0 for a static scene
  std::size_t triangle_count() const;  // triangles the tracer sees (the ego object's excluded)
  const std::vector<SceneObject>& objects() const;
  // Radar material of each glTF material (same index), then the default material last.
  const std::vector<RadarMaterial>& materials() const;
  const std::vector<std::string>& warnings() const;  // parts ignored on purpose (points, lines, ...)
  // asset.extras.r2s2.hardware of the file as JSON text (hardware-model draws from the scene generator);
  // empty when absent.
  const std::string& scene_hardware_json() const;

  Pose radar_pose(double time_s) const;
  bool has_camera() const;
  Pose camera_pose(double time_s) const;  // the radar's pose when there is no camera node
  double camera_yfov_rad() const;         // of the camera node's glTF camera; 0 when unknown
  std::vector<ObjectState> object_states(double time_s) const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  Scene();
  std::unique_ptr<Impl> impl_;
};

}  // namespace r2s2::sim
