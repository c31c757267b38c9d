#pragma once
// A small hand-made street for the simulator benchmark (fixed, so timings compare across runs): asphalt road,
// sidewalks, concrete facades with glass windows, parked and moving cars (body, cabin glass, bumpers,
// wheels), poles, trees, a walking pedestrian, and the ego radar driving down the street at 5 m/s.
#include <cmath>
#include <string>
#include <vector>

#include "r2s2/core/constants.h"
#include "sim/gltf_builder.h"

namespace r2s2::bench {

using test::json;

class StreetBuilder {
 public:
  StreetBuilder() {
    asphalt_ = b_.material("asphalt", {{"radar_material", "asphalt"}}, {0.2, 0.2, 0.22, 1});
    concrete_ = b_.material("concrete", {{"radar_material", "concrete"}}, {0.7, 0.68, 0.62, 1});
    glass_ = b_.material("glass", {{"radar_material", "glass"}}, {0.4, 0.55, 0.7, 1});
    metal_ = b_.material("car_paint", {{"radar_material", "metal"}}, {0.7, 0.1, 0.1, 1});
    grey_metal_ = b_.material("pole", {{"radar_material", "metal"}}, {0.5, 0.5, 0.5, 1});
    plastic_ = b_.material("bumper", {{"radar_material", "plastic"}}, {0.1, 0.1, 0.1, 1});
    rubber_ = b_.material("tyre", {{"radar_material", "rubber"}}, {0.05, 0.05, 0.05, 1});
    wood_ = b_.material("trunk", {{"radar_material", "wood"}}, {0.4, 0.3, 0.2, 1});
    leaves_ = b_.material("leaves", {{"radar_material", "vegetation"}}, {0.2, 0.5, 0.2, 1});
    skin_ = b_.material("person", {{"radar_material", "human"}}, {0.8, 0.6, 0.5, 1});
  }

  std::string build() {
    // Road and sidewalks.
    int road = b_.node("road", b_.mesh(box(-6, 6, -0.02, 0, -120, 10), box_indices(), asphalt_), {0, 0, 0}, {0, 0, 0, 1},
                       {{"class", "road"}});
    (void)road;
    for (int side : {-1, 1}) {
      const double x0 = side < 0 ? -9.5 : 6, x1 = side < 0 ? -6 : 9.5;
      b_.node(side < 0 ? "sidewalk_left" : "sidewalk_right", b_.mesh(box(x0, x1, 0, 0.15, -120, 10), box_indices(), concrete_),
              {0, 0, 0}, {0, 0, 0, 1}, {{"class", "sidewalk"}});
      // Facade with windows every 4 m.
      const double xf = side < 0 ? -10 : 10;
      int facade = b_.node(side < 0 ? "building_left" : "building_right",
                           b_.mesh(box(xf - (side < 0 ? 0.5 : 0), xf + (side > 0 ? 0.5 : 0), 0, 9, -110, 0), box_indices(), concrete_),
                           {0, 0, 0}, {0, 0, 0, 1}, {{"class", "building"}});
      for (double z = -6; z > -106; z -= 4)
        for (double y : {1.2, 4.2, 7.2}) {
          const double xw = xf - side * 0.05;
          int w = b_.node("window", b_.mesh(box(xw - 0.03, xw + 0.03, y, y + 1.6, z - 1.4, z), box_indices(), glass_),
                          {0, 0, 0}, {0, 0, 0, 1}, json(), false);
          b_.child(facade, w);
        }
      // Poles and trees.
      for (double z = -8; z > -100; z -= 16) {
        int pole = b_.node("pole", b_.mesh(cylinder(0.08, 4.5, 10), cylinder_indices(10), grey_metal_),
                           {side * 6.6, 0.15, z}, {0, 0, 0, 1}, {{"class", "pole"}});
        (void)pole;
        int tree = b_.node("tree", -1, {side * 7.8, 0.15, z - 8}, {0, 0, 0, 1}, {{"class", "tree"}});
        int trunk = b_.node("trunk", b_.mesh(cylinder(0.15, 2.5, 8), cylinder_indices(8), wood_), {0, 0, 0}, {0, 0, 0, 1}, json(), false);
        int crown = b_.node("crown", b_.mesh(box(-1.2, 1.2, 2.2, 4.6, -1.2, 1.2), box_indices(), leaves_), {0, 0, 0}, {0, 0, 0, 1},
                            json(), false);
        b_.child(tree, trunk);
        b_.child(tree, crown);
      }
    }
    // Parked cars along both curbs.
    for (double z : {-12.0, -19.0, -33.0, -47.0, -61.0}) car("parked_car", {-4.6, 0, z}, 0.0, 0.0);
    for (double z : {-15.0, -26.0, -54.0}) car("parked_car", {4.6, 0, z}, 0.0, 0.0);
    // Moving traffic: an oncoming car and a car ahead, 4 s of animation.
    car("oncoming_car", {-1.8, 0, -70}, 12.0, 4.0);
    car("lead_car", {1.8, 0, -22}, -9.0, 4.0);
    // A pedestrian crossing the right sidewalk.
    {
      int p = b_.node("pedestrian", -1, {6.5, 0.15, -18}, {0, 0, 0, 1}, {{"class", "pedestrian"}});
      int body = b_.node("body", b_.mesh(box(-0.2, 0.2, 0.0, 1.75, -0.12, 0.12), box_indices(), skin_), {0, 0, 0}, {0, 0, 0, 1},
                         json(), false);
      b_.child(p, body);
      b_.animate(p, "translation", {0.0f, 4.0f}, {6.5f, 0.15f, -18.0f, 9.0f, 0.15f, -18.5f});
    }
    // The ego radar: 0.6 m up, driving down the street (-Z) at 5 m/s, and a camera beside it.
    int radar = b_.node("radar", -1, {1.8, 0.6, 0}, {0, 0, 0, 1});
    b_.animate(radar, "translation", {0.0f, 4.0f}, {1.8f, 0.6f, 0.0f, 1.8f, 0.6f, -20.0f});
    int camera = b_.node("camera", -1, {1.8, 1.4, 0}, {0, 0, 0, 1});
    b_.animate(camera, "translation", {0.0f, 4.0f}, {1.8f, 1.4f, 0.0f, 1.8f, 1.4f, -20.0f});
    b_.doc()["cameras"] = json::array({json{{"type", "perspective"}, {"perspective", {{"yfov", 0.9}, {"znear", 0.05}}}}});
    b_.doc()["nodes"][camera]["camera"] = 0;
    return b_.text();
  }

 private:
  // A car of 4.3 x 1.5 x 1.8 m facing -Z at `pos`, moving `speed` m/s along +Z for `duration` s.
  void car(const std::string& name, std::array<double, 3> pos, double speed, double duration) {
    int root = b_.node(name, -1, pos, {0, 0, 0, 1}, {{"class", "car"}});
    auto part = [&](std::vector<float> v, std::vector<std::uint32_t> ix, int mat) {
      int n = b_.node(name + "_part", b_.mesh(std::move(v), std::move(ix), mat), {0, 0, 0}, {0, 0, 0, 1}, json(), false);
      b_.child(root, n);
    };
    part(box(-0.9, 0.9, 0.3, 0.95, -2.0, 2.0), box_indices(), metal_);        // body
    part(box(-0.8, 0.8, 0.95, 1.45, -0.9, 1.0), box_indices(), glass_);       // cabin
    part(box(-0.88, 0.88, 0.25, 0.55, -2.15, -2.0), box_indices(), plastic_); // front bumper
    part(box(-0.88, 0.88, 0.25, 0.55, 2.0, 2.15), box_indices(), plastic_);   // rear bumper
    for (double x : {-0.85, 0.85})
      for (double z : {-1.3, 1.3}) {
        std::vector<float> v = wheel(0.32, 0.22, 12);
        for (std::size_t i = 0; i < v.size(); i += 3) {
          v[i] += static_cast<float>(x);
          v[i + 1] += 0.32f;
          v[i + 2] += static_cast<float>(z);
        }
        part(v, cylinder_indices(12), rubber_);
      }
    if (speed != 0.0) {
      const float x = static_cast<float>(pos[0]), y = static_cast<float>(pos[1]), z = static_cast<float>(pos[2]);
      b_.animate(root, "translation", {0.0f, static_cast<float>(duration)}, {x, y, z, x, y, z + static_cast<float>(speed * duration)});
    }
  }

  static std::vector<float> box(double x0, double x1, double y0, double y1, double z0, double z1) {
    std::vector<float> v;
    for (int i = 0; i < 8; ++i) {
      v.push_back(static_cast<float>(i & 1 ? x1 : x0));
      v.push_back(static_cast<float>(i & 2 ? y1 : y0));
      v.push_back(static_cast<float>(i & 4 ? z1 : z0));
    }
    return v;
  }
  static std::vector<std::uint32_t> box_indices() {
    return {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
  }
  // Vertical cylinder (axis +Y) from y = 0 to h.
  static std::vector<float> cylinder(double r, double h, int n) {
    std::vector<float> v;
    for (int i = 0; i < n; ++i) {
      const double a = kTwoPi * i / n;
      for (double y : {0.0, h}) {
        v.push_back(static_cast<float>(r * std::cos(a)));
        v.push_back(static_cast<float>(y));
        v.push_back(static_cast<float>(r * std::sin(a)));
      }
    }
    return v;
  }
  // Wheel: cylinder with its axis along X, centred on the origin.
  static std::vector<float> wheel(double r, double w, int n) {
    std::vector<float> v;
    for (int i = 0; i < n; ++i) {
      const double a = kTwoPi * i / n;
      for (double x : {-w / 2, w / 2}) {
        v.push_back(static_cast<float>(x));
        v.push_back(static_cast<float>(r * std::cos(a)));
        v.push_back(static_cast<float>(r * std::sin(a)));
      }
    }
    return v;
  }
  // Side faces of an n-gon prism (vertices interleaved bottom/top), plus both caps.
  static std::vector<std::uint32_t> cylinder_indices(int n) {
    std::vector<std::uint32_t> ix;
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = static_cast<std::uint32_t>(2 * i), b = static_cast<std::uint32_t>(2 * ((i + 1) % n));
      ix.insert(ix.end(), {a, b, a + 1, b, b + 1, a + 1});
    }
    for (int i = 1; i + 1 < n; ++i) {
      ix.insert(ix.end(), {0u, static_cast<std::uint32_t>(2 * i), static_cast<std::uint32_t>(2 * (i + 1))});
      ix.insert(ix.end(), {1u, static_cast<std::uint32_t>(2 * (i + 1) + 1), static_cast<std::uint32_t>(2 * i + 1)});
    }
    return ix;
  }

  test::GltfBuilder b_;
  int asphalt_, concrete_, glass_, metal_, grey_metal_, plastic_, rubber_, wood_, leaves_, skin_;
};

inline std::string street_scene_gltf() { return StreetBuilder().build(); }

}  // namespace r2s2::bench
