#pragma once
// Ray queries against a two-level BVH: one bottom-level BVH per geometry group (built once) and a top-level
// BVH over their instances, rebuilt for each frame time from the groups' world transforms. Implemented with
// Embree 3 in embree_engine.cpp, the only file that sees Embree.
#include <cstdint>
#include <memory>
#include <vector>

namespace r2s2::sim::detail {

struct RayHit {
  float t = -1.0f;             // distance along the (unit) direction; < 0 = no hit
  std::uint32_t group = 0;     // geometry group (instance) hit
  std::uint32_t triangle = 0;  // triangle index within the group
};

class RayEngine {
 public:
  RayEngine();
  ~RayEngine();
  RayEngine(const RayEngine&) = delete;
  RayEngine& operator=(const RayEngine&) = delete;

  // Adds a group's triangles (vertices x, y, z; three indices per triangle), copied into Embree's padded
  // buffers; returns its index.
  int add_group(const float* vertices, std::size_t vertex_count, const std::uint32_t* indices, std::size_t triangle_count);
  // Row-major 3x4 world-from-group transform of every group, then rebuilds the top level.
  void set_transforms(const std::vector<std::array<float, 12>>& transforms);

  // Closest hit along org + t dir for t in (t_min, t_max). Thread-safe between set_transforms calls.
  RayHit intersect(const double org[3], const double dir[3], double t_min, double t_max) const;
  // Packet of up to 16 rays (coherent primary rays); out[i] as intersect.
  void intersect16(int count, const double (*org)[3], const double (*dir)[3], double t_min, double t_max, RayHit* out) const;
  // Whether anything lies along the segment (t_min, t_max).
  bool occluded(const double org[3], const double dir[3], double t_min, double t_max) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace r2s2::sim::detail
