// Fuzz target: the glTF 2.0 / .glb scene loader (sim::Scene::load, sim/src/gltf_loader.cpp) and the pose and
// object queries the simulator makes on a loaded scene. Scene::load takes a path, so each input goes to a
// scratch file first; .glb and .gltf are told apart by the loader from the magic bytes.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "r2s2/sim/scene.h"

namespace {

bool finite(const r2s2::Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

// The loader checks finiteness of what it reads, so every pose it can evaluate must come out finite.
void check_pose(const r2s2::sim::Pose& p, const char* what) {
  bool ok = finite(p.position_m) && finite(p.velocity_mps) && finite(p.angular_velocity_radps);
  for (double q : p.rotation_xyzw) ok = ok && std::isfinite(q);
  r2s2::fuzz::check(ok, std::string(what) + " of an accepted scene is not finite");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return r2s2::fuzz::run_input([&] {
    const std::string path = r2s2::fuzz::write_scratch("scene.glb", data, size);
    const r2s2::sim::Scene scene = r2s2::sim::Scene::load(path);
    (void)scene.triangle_count();
    (void)scene.scene_hardware_json();
    const double end = scene.animation_end_s();
    r2s2::fuzz::check(std::isfinite(end) && end >= 0, "animation_end_s is not a finite non-negative time");
    for (double t : {0.0, 0.5 * end, end}) {
      check_pose(scene.radar_pose(t), "radar pose");
      if (scene.has_camera()) check_pose(scene.camera_pose(t), "camera pose");
      for (const r2s2::sim::ObjectState& o : scene.object_states(t)) {
        bool ok = finite(o.centre_m) && finite(o.velocity_mps) && finite(o.size_m);
        r2s2::fuzz::check(ok, "object state of an accepted scene is not finite");
      }
    }
  });
}
