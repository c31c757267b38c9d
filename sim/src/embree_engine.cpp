// Embree 3 behind RayEngine: the only file that sees Embree types.
#include <embree3/rtcore.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>

#include "r2s2/core/error.h"
#include "ray_engine.h"

namespace r2s2::sim::detail {

namespace {

void report(void*, RTCError code, const char* message) {
  // Errors are checked after each call through rtcGetDeviceError; nothing to do here but keep Embree quiet.
  (void)code;
  (void)message;
}

void check(RTCDevice device, const char* what) {
  RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE) throw Error(std::string("Embree: ") + what + " failed (error " + std::to_string(static_cast<int>(e)) + ")");
}

}  // namespace

struct RayEngine::Impl {
  RTCDevice device = nullptr;
  RTCScene top = nullptr;
  std::vector<RTCScene> groups;
  std::vector<RTCGeometry> instances;
};

RayEngine::RayEngine() : impl_(std::make_unique<Impl>()) {
  // One build thread: BVH builds are then identical run to run, so hits on shared edges never depend on
  // thread scheduling (ray queries still run on all of r2s2's threads).
  impl_->device = rtcNewDevice("threads=1,set_affinity=0");
  if (!impl_->device) throw Error("Embree: cannot create a device (unsupported CPU?)");
  rtcSetDeviceErrorFunction(impl_->device, &report, nullptr);
  impl_->top = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->top, RTC_BUILD_QUALITY_LOW);
  check(impl_->device, "scene creation");
}

RayEngine::~RayEngine() {
  for (RTCGeometry g : impl_->instances) rtcReleaseGeometry(g);
  for (RTCScene s : impl_->groups) rtcReleaseScene(s);
  if (impl_->top) rtcReleaseScene(impl_->top);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

int RayEngine::add_group(const float* vertices, std::size_t vertex_count, const std::uint32_t* indices,
                         std::size_t triangle_count) {
  RTCDevice dev = impl_->device;
  RTCScene scene = rtcNewScene(dev);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  if (triangle_count > 0) {
    RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree-allocated buffers carry the padding its SIMD loads need past the last vertex.
    float* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertex_count));
    unsigned* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), triangle_count));
    check(dev, "buffer allocation");
    std::memcpy(v, vertices, vertex_count * 3 * sizeof(float));
    std::memcpy(idx, indices, triangle_count * 3 * sizeof(unsigned));
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(scene, geom, 0);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(scene);
  check(dev, "bottom-level BVH build");
  const unsigned id = static_cast<unsigned>(impl_->groups.size());
  impl_->groups.push_back(scene);
  RTCGeometry inst = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(inst, scene);
  rtcSetGeometryTimeStepCount(inst, 1);
  const float identity[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_ROW_MAJOR, identity);
  rtcCommitGeometry(inst);
  rtcAttachGeometryByID(impl_->top, inst, id);
  impl_->instances.push_back(inst);
  check(dev, "instance creation");
  return static_cast<int>(id);
}

void RayEngine::set_transforms(const std::vector<std::array<float, 12>>& transforms) {
  if (transforms.size() != impl_->instances.size())
    throw Error("RayEngine: " + std::to_string(transforms.size()) + " transforms for " +
                std::to_string(impl_->instances.size()) + " groups");
  for (std::size_t i = 0; i < transforms.size(); ++i) {
    rtcSetGeometryTransform(impl_->instances[i], 0, RTC_FORMAT_FLOAT3X4_ROW_MAJOR, transforms[i].data());
    rtcCommitGeometry(impl_->instances[i]);
  }
  rtcCommitScene(impl_->top);
  check(impl_->device, "top-level BVH build");
}

namespace {
void fill_ray(RTCRay& r, const double o[3], const double d[3], double t_min, double t_max) {
  r.org_x = static_cast<float>(o[0]);
  r.org_y = static_cast<float>(o[1]);
  r.org_z = static_cast<float>(o[2]);
  r.dir_x = static_cast<float>(d[0]);
  r.dir_y = static_cast<float>(d[1]);
  r.dir_z = static_cast<float>(d[2]);
  r.tnear = static_cast<float>(t_min);
  r.tfar = static_cast<float>(t_max);
  r.time = 0.0f;
  r.mask = 0xFFFFFFFFu;
  r.id = 0;
  r.flags = 0;
}
}  // namespace

RayHit RayEngine::intersect(const double org[3], const double dir[3], double t_min, double t_max) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  fill_ray(rh.ray, org, dir, t_min, t_max);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->top, &ctx, &rh);
  RayHit out;
  if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
    out.t = rh.ray.tfar;
    out.group = rh.hit.instID[0];
    out.triangle = rh.hit.primID;
  }
  return out;
}

void RayEngine::intersect16(int count, const double (*org)[3], const double (*dir)[3], double t_min, double t_max,
                            RayHit* out) const {
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  for (int i = 0; i < 16; ++i) {
    valid[i] = i < count ? -1 : 0;
    const int j = i < count ? i : 0;
    rh.ray.org_x[i] = static_cast<float>(org[j][0]);
    rh.ray.org_y[i] = static_cast<float>(org[j][1]);
    rh.ray.org_z[i] = static_cast<float>(org[j][2]);
    rh.ray.dir_x[i] = static_cast<float>(dir[j][0]);
    rh.ray.dir_y[i] = static_cast<float>(dir[j][1]);
    rh.ray.dir_z[i] = static_cast<float>(dir[j][2]);
    rh.ray.tnear[i] = static_cast<float>(t_min);
    rh.ray.tfar[i] = static_cast<float>(t_max);
    rh.ray.time[i] = 0.0f;
    rh.ray.mask[i] = 0xFFFFFFFFu;
    rh.ray.id[i] = static_cast<unsigned>(i);
    rh.ray.flags[i] = 0;
    rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(valid, impl_->top, &ctx, &rh);
  for (int i = 0; i < count; ++i) {
    out[i] = RayHit{};
    if (rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID) {
      out[i].t = rh.ray.tfar[i];
      out[i].group = rh.hit.instID[0][i];
      out[i].triangle = rh.hit.primID[i];
    }
  }
}

bool RayEngine::occluded(const double org[3], const double dir[3], double t_min, double t_max) const {
  if (!(t_max > t_min)) return false;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  fill_ray(r, org, dir, t_min, t_max);
  rtcOccluded1(impl_->top, &ctx, &r);
  return r.tfar == -std::numeric_limits<float>::infinity();
}

}  // namespace r2s2::sim::detail
