// Radar-scale models built from convex parts: flat sides, bumpers, glass, wheels and cabins for vehicles;
// limbs for people; poles, signs and lights; facades with recessed windows for buildings.
#include "procedural_models.h"

#include <algorithm>

namespace r2s2::scenes::procgen {
namespace {

using ZY = std::vector<std::array<double, 2>>;

void aabox(MeshBuilder& b, int material, V3 p, V3 q) {
  b.box(material, {std::min(p.x, q.x), std::min(p.y, q.y), std::min(p.z, q.z)},
        {std::max(p.x, q.x), std::max(p.y, q.y), std::max(p.z, q.z)});
}

// Quad on a plane, given as its four corners in order; n is the outward unit normal.
std::vector<V3> quad(V3 a, V3 b, V3 c, V3 d) { return {a, b, c, d}; }

SceneMesh make_wheel_mesh(const Palette& pal, double radius, double width, const std::string& name) {
  MeshBuilder b;
  b.cylinder(pal.tyre, {-0.5 * width, 0, 0}, {1, 0, 0}, radius, width, 16);
  b.cylinder(pal.rim, {-0.5 * width - 0.006, 0, 0}, {1, 0, 0}, 0.62 * radius, width + 0.012, 10);
  return b.finish(name);
}

void add_lights_and_plates(MeshBuilder& b, const Palette& pal, double W, double zf, double zr, double y_lamp,
                           double y_plate) {
  for (double s : {-1.0, 1.0}) {
    aabox(b, pal.lamp_glass, {s * (W / 2 - 0.5), y_lamp - 0.07, zf - 0.02}, {s * (W / 2 - 0.1), y_lamp + 0.07, zf + 0.1});
    aabox(b, pal.tail_light, {s * (W / 2 - 0.4), y_lamp - 0.08, zr - 0.1}, {s * (W / 2 - 0.08), y_lamp + 0.08, zr + 0.02});
  }
  aabox(b, pal.plate, {-0.26, y_plate - 0.06, zf - 0.085}, {0.26, y_plate + 0.06, zf - 0.07});
  aabox(b, pal.plate, {-0.26, y_plate - 0.06, zr + 0.07}, {0.26, y_plate + 0.06, zr + 0.085});
}

void add_mirrors(MeshBuilder& b, int material, double W, double y, double z) {
  for (double s : {-1.0, 1.0}) aabox(b, material, {s * (W / 2 - 0.02), y, z}, {s * (W / 2 + 0.17), y + 0.16, z + 0.12});
}

void finish_wheels(VehicleModel& m, const Palette& pal, double width) {
  m.wheel = make_wheel_mesh(pal, m.wheel_radius, width, m.body.name + "_wheel");
  if (m.wheel_width_scale.empty()) m.wheel_width_scale.assign(m.wheels.size(), 1.0);
}

}  // namespace

VehicleModel make_car(Rng& rng, const Palette& pal, CarStyle style, int paint) {
  VehicleModel m;
  m.cls = "car";
  double L, W, H, trunk, rear_run, rw, c, yb;
  switch (style) {
    case CarStyle::Sedan:
      L = rng.uniform(4.3, 4.9), W = rng.uniform(1.75, 1.88), H = rng.uniform(1.40, 1.50);
      trunk = rng.uniform(0.8, 1.0), rear_run = rng.uniform(0.55, 0.7);
      rw = rng.uniform(0.30, 0.33), c = rng.uniform(0.13, 0.16), yb = rng.uniform(0.85, 0.93);
      break;
    case CarStyle::Hatchback:
      L = rng.uniform(3.7, 4.3), W = rng.uniform(1.68, 1.80), H = rng.uniform(1.45, 1.55);
      trunk = rng.uniform(0.12, 0.2), rear_run = rng.uniform(0.2, 0.35);
      rw = rng.uniform(0.29, 0.32), c = rng.uniform(0.13, 0.16), yb = rng.uniform(0.85, 0.93);
      break;
    default:
      L = rng.uniform(4.4, 4.9), W = rng.uniform(1.82, 1.95), H = rng.uniform(1.65, 1.8);
      trunk = rng.uniform(0.15, 0.25), rear_run = rng.uniform(0.12, 0.25);
      rw = rng.uniform(0.34, 0.38), c = rng.uniform(0.18, 0.22), yb = rng.uniform(1.0, 1.08);
      break;
  }
  const double hood = rng.uniform(0.95, 1.2);
  double ws_run = (H - yb) * rng.uniform(1.3, 1.8);
  const double zf = -L / 2, zr = L / 2;
  const double cabin = L - hood - trunk;
  if (cabin - ws_run - rear_run < 0.7) ws_run = std::max(0.2, cabin - rear_run - 0.7);
  MeshBuilder b;
  b.prism_x(paint,
            ZY{{zf + 0.06, c}, {zf, c + 0.14}, {zf, yb - 0.22}, {zf + 0.16, yb - 0.07}, {zf + hood, yb}, {zr - trunk, yb},
               {zr - 0.06, yb - 0.04}, {zr, yb - 0.28}, {zr, c + 0.14}, {zr - 0.06, c}},
            -W / 2, W / 2);
  const double xb = W / 2 - 0.04, xt = W / 2 - rng.uniform(0.14, 0.2);
  const double z0 = zf + hood, z1 = zr - trunk, zt0 = z0 + ws_run, zt1 = z1 - rear_run;
  const int g = pal.vehicle_glass;
  b.hexahedron({paint, paint, g, g, g, g}, {V3{-xb, yb, z0}, V3{xb, yb, z0}, V3{xb, yb, z1}, V3{-xb, yb, z1},
                                            V3{-xt, H, zt0}, V3{xt, H, zt0}, V3{xt, H, zt1}, V3{-xt, H, zt1}});
  // Pillars stand slightly proud of the glass, as on a real car.
  for (double s : {-1.0, 1.0}) {
    b.beam(paint, {s * xb, yb, z0}, {s * xt, H, zt0}, 0.07, 0.07);
    b.beam(paint, {s * xb, yb, z1}, {s * xt, H, zt1}, 0.09, 0.07);
    const double zb = 0.5 * (zt0 + zt1);
    b.beam(paint, {s * xb, yb, zb}, {s * xt, H, zb}, 0.08, 0.05);
  }
  aabox(b, pal.bumper, {-W / 2 + 0.03, c + 0.08, zf - 0.07}, {W / 2 - 0.03, c + 0.40, zf + 0.2});
  aabox(b, pal.bumper, {-W / 2 + 0.03, c + 0.08, zr - 0.2}, {W / 2 - 0.03, c + 0.40, zr + 0.07});
  add_lights_and_plates(b, pal, W, zf, zr, yb - 0.2, c + 0.26);
  add_mirrors(b, paint, W, yb + 0.04, z0 + 0.12);
  m.body = b.finish("car");
  m.wheel_radius = rw;
  const double xw = W / 2 - 0.12;
  const double zfw = zf + rng.uniform(0.8, 0.95), zrw = zr - rng.uniform(0.8, 1.0);
  m.wheels = {{-xw, rw, zfw}, {xw, rw, zfw}, {-xw, rw, zrw}, {xw, rw, zrw}};
  m.length = L + 0.14, m.width = W + 0.34, m.height = H;
  finish_wheels(m, pal, 0.21);
  return m;
}

VehicleModel make_van(Rng& rng, const Palette& pal, int paint) {
  VehicleModel m;
  m.cls = "van";
  const double L = rng.uniform(4.8, 6.0), W = rng.uniform(1.9, 2.05), H = rng.uniform(1.95, 2.6);
  const double rw = rng.uniform(0.33, 0.37), c = 0.18, hood = rng.uniform(0.6, 0.95), yb = rng.uniform(1.0, 1.12);
  const double ws_run = rng.uniform(0.5, 0.8);
  const double zf = -L / 2, zr = L / 2;
  MeshBuilder b;
  b.prism_x(paint,
            ZY{{zf + 0.06, c}, {zf, c + 0.15}, {zf, yb - 0.25}, {zf + 0.2, yb - 0.05}, {zf + hood, yb}, {zr, yb},
               {zr, c + 0.12}, {zr - 0.05, c}},
            -W / 2, W / 2);
  const double zw = zf + hood;
  b.prism_x(paint,
            ZY{{zw, yb}, {zw + ws_run, H - 0.04}, {zw + ws_run + 0.15, H}, {zr - 0.04, H}, {zr, H - 0.05}, {zr, yb}},
            -W / 2 + 0.02, W / 2 - 0.02);
  // Windshield on the slanted face.
  const double dy = H - 0.04 - yb;
  V3 n = normalized(V3{0, ws_run, -dy});
  auto on_ws = [&](double u, double x) { return V3{x, yb + u * dy, zw + u * ws_run}; };
  const double xg = W / 2 - 0.12;
  b.panel(pal.vehicle_glass, quad(on_ws(0.08, -xg), on_ws(0.08, xg), on_ws(0.92, xg), on_ws(0.92, -xg)), n, 0.004, 0.01);
  const double xs = W / 2 - 0.02;
  for (double s : {-1.0, 1.0}) {
    V3 ns{s, 0, 0};
    const double za = zw + ws_run + 0.05, zb = za + 0.65;
    b.panel(pal.vehicle_glass, quad({s * xs, yb + 0.1, za}, {s * xs, yb + 0.1, zb}, {s * xs, H - 0.2, zb}, {s * xs, H - 0.2, za}),
            ns, 0.004, 0.01);
    if (rng.chance(0.4)) {
      const double zc = zb + 0.3, zd = zr - 0.6;
      if (zd > zc + 0.5)
        b.panel(pal.vehicle_glass, quad({s * xs, yb + 0.1, zc}, {s * xs, yb + 0.1, zd}, {s * xs, H - 0.2, zd}, {s * xs, H - 0.2, zc}),
                ns, 0.004, 0.01);
    }
  }
  if (rng.chance(0.6))
    for (double s : {-1.0, 1.0})
      b.panel(pal.vehicle_glass,
              quad({s * 0.05, yb + 0.15, zr}, {s * (W / 2 - 0.15), yb + 0.15, zr}, {s * (W / 2 - 0.15), H - 0.25, zr},
                   {s * 0.05, H - 0.25, zr}),
              {0, 0, 1}, 0.004, 0.01);
  aabox(b, pal.bumper, {-W / 2 + 0.02, c + 0.08, zf - 0.07}, {W / 2 - 0.02, c + 0.42, zf + 0.2});
  aabox(b, pal.bumper, {-W / 2 + 0.02, c + 0.08, zr - 0.2}, {W / 2 - 0.02, c + 0.40, zr + 0.07});
  add_lights_and_plates(b, pal, W, zf, zr, yb - 0.2, c + 0.27);
  add_mirrors(b, paint, W, yb + 0.1, zw + 0.1);
  m.body = b.finish("van");
  m.wheel_radius = rw;
  const double xw = W / 2 - 0.14;
  const double zfw = zf + rng.uniform(0.75, 0.9), zrw = zr - rng.uniform(0.9, 1.2);
  m.wheels = {{-xw, rw, zfw}, {xw, rw, zfw}, {-xw, rw, zrw}, {xw, rw, zrw}};
  m.length = L + 0.14, m.width = W + 0.34, m.height = H;
  finish_wheels(m, pal, 0.22);
  return m;
}

VehicleModel make_truck(Rng& rng, const Palette& pal, int paint, bool semi) {
  VehicleModel m;
  m.cls = "truck";
  const double L = semi ? rng.uniform(15.5, 16.5) : rng.uniform(7.0, 10.0), W = 2.5;
  const double cab_len = rng.uniform(1.9, 2.3), cab_h = rng.uniform(2.9, 3.3);
  const double box_h = rng.uniform(3.4, 4.0), rw = 0.5;
  const double zf = -L / 2, zr = L / 2;
  MeshBuilder b;
  b.prism_x(paint, ZY{{zf, 0.45}, {zf, cab_h - 0.3}, {zf + 0.25, cab_h}, {zf + cab_len, cab_h}, {zf + cab_len, 0.45}},
            -W / 2 + 0.03, W / 2 - 0.03);
  b.panel(pal.vehicle_glass, quad({-W / 2 + 0.2, 1.5, zf}, {W / 2 - 0.2, 1.5, zf}, {W / 2 - 0.2, cab_h - 0.45, zf},
                                  {-W / 2 + 0.2, cab_h - 0.45, zf}),
          {0, 0, -1}, 0.004, 0.012);
  for (double s : {-1.0, 1.0})
    b.panel(pal.vehicle_glass,
            quad({s * (W / 2 - 0.03), 1.6, zf + 0.3}, {s * (W / 2 - 0.03), 1.6, zf + 1.1},
                 {s * (W / 2 - 0.03), cab_h - 0.5, zf + 1.1}, {s * (W / 2 - 0.03), cab_h - 0.5, zf + 0.3}),
            {s, 0, 0}, 0.004, 0.01);
  aabox(b, pal.bumper, {-W / 2, 0.35, zf - 0.08}, {W / 2, 0.75, zf + 0.2});
  add_lights_and_plates(b, pal, W, zf, zr, 0.9, 0.55);
  add_mirrors(b, pal.chassis, W + 0.1, 2.0, zf + 0.2);
  for (double s : {-1.0, 1.0}) b.beam(pal.chassis, {s * 0.45, 0.85, zf + 0.3}, {s * 0.45, 0.85, zr - 0.1}, 0.12, 0.25);
  const double box_start = zf + cab_len + (semi ? 0.8 : 0.15);
  aabox(b, semi ? pal.facade_metal : paint, {-W / 2, semi ? 1.2 : 1.1, box_start}, {W / 2, box_h, zr});
  const double front_axle = zf + 1.35;
  std::vector<double> rear_axles;
  std::vector<double> rear_scale;
  if (semi) {
    rear_axles = {zf + 4.1, zr - 1.3, zr - 2.6, zr - 3.9};
    rear_scale = {2.0, 1.6, 1.6, 1.6};
    for (double s : {-1.0, 1.0}) b.beam(pal.chassis, {s * 0.8, 1.2, zf + 7.5}, {s * 0.8, 0.1, zf + 7.5}, 0.1, 0.1);
  } else {
    double z = zr - rng.uniform(1.8, 2.6);
    rear_axles = {z};
    rear_scale = {2.0};
    if (L > 8.5) {
      rear_axles.push_back(z - 1.35);
      rear_scale.push_back(2.0);
    }
  }
  for (double s : {-1.0, 1.0})
    b.beam(pal.chassis, {s * (W / 2 - 0.05), 0.52, front_axle + 0.8}, {s * (W / 2 - 0.05), 0.52, rear_axles.back() - 0.8},
           0.05, 0.15);
  b.beam(pal.chassis, {-W / 2 + 0.1, 0.5, zr - 0.05}, {W / 2 - 0.1, 0.5, zr - 0.05}, 0.15, 0.12);
  b.cylinder(pal.chassis, {W / 2 - 0.35, 0.75, zf + cab_len + 0.05}, {0, 0, 1}, 0.28, 1.0, 10);
  m.body = b.finish(semi ? "semi_truck" : "truck");
  m.wheel_radius = rw;
  const double xw = W / 2 - 0.3;
  m.wheels = {{-xw, rw, front_axle}, {xw, rw, front_axle}};
  m.wheel_width_scale = {1.0, 1.0};
  for (std::size_t i = 0; i < rear_axles.size(); ++i)
    for (double s : {-1.0, 1.0}) {
      m.wheels.push_back({s * (xw - 0.1 * (rear_scale[i] - 1)), rw, rear_axles[i]});
      m.wheel_width_scale.push_back(rear_scale[i]);
    }
  m.length = L + 0.1, m.width = W + 0.3, m.height = std::max(box_h, cab_h);
  finish_wheels(m, pal, 0.3);
  return m;
}

VehicleModel make_bus(Rng& rng, const Palette& pal, int paint) {
  VehicleModel m;
  m.cls = "bus";
  const double L = rng.uniform(10.5, 12.2), W = 2.55, H = rng.uniform(3.0, 3.25), c = 0.3, rw = 0.5;
  const double zf = -L / 2, zr = L / 2;
  MeshBuilder b;
  b.prism_x(paint,
            ZY{{zf + 0.05, c}, {zf, c + 0.2}, {zf, H - 0.25}, {zf + 0.2, H}, {zr - 0.15, H}, {zr, H - 0.2}, {zr, c + 0.2},
               {zr - 0.05, c}},
            -W / 2, W / 2);
  const int g = pal.vehicle_glass;
  b.panel(g, quad({-W / 2 + 0.12, 0.95, zf}, {W / 2 - 0.12, 0.95, zf}, {W / 2 - 0.12, H - 0.35, zf}, {-W / 2 + 0.12, H - 0.35, zf}),
          {0, 0, -1}, 0.004, 0.012);
  for (double s : {-1.0, 1.0}) {
    const double x = s * W / 2;
    for (double z = zf + 2.0; z + 1.18 < zr - 0.8; z += 1.3)
      b.panel(g, quad({x, 1.25, z}, {x, 1.25, z + 1.18}, {x, H - 0.35, z + 1.18}, {x, H - 0.35, z}), {s, 0, 0}, 0.004, 0.01);
  }
  for (double z : {zf + 0.4, zf + 5.2})  // doors on the right (kerb) side
    b.panel(g, quad({W / 2, 0.4, z}, {W / 2, 0.4, z + 1.2}, {W / 2, 1.2, z + 1.2}, {W / 2, 1.2, z}), {1, 0, 0}, 0.004, 0.01);
  b.panel(g, quad({-W / 2 + 0.3, 1.9, zr}, {W / 2 - 0.3, 1.9, zr}, {W / 2 - 0.3, H - 0.4, zr}, {-W / 2 + 0.3, H - 0.4, zr}),
          {0, 0, 1}, 0.004, 0.01);
  aabox(b, pal.bumper, {-W / 2, c, zf - 0.1}, {W / 2, c + 0.35, zf + 0.2});
  aabox(b, pal.bumper, {-W / 2, c, zr - 0.2}, {W / 2, c + 0.35, zr + 0.1});
  aabox(b, pal.facade_metal, {-0.9, H, zf + 3.0}, {0.9, H + 0.3, zf + 5.5});
  add_lights_and_plates(b, pal, W, zf, zr, 0.7, 0.45);
  for (double s : {-1.0, 1.0}) {
    b.beam(pal.chassis, {s * W / 2, H - 0.4, zf + 0.1}, {s * (W / 2 + 0.3), H - 0.5, zf - 0.2}, 0.04, 0.04);
    aabox(b, pal.chassis, {s * (W / 2 + 0.25), H - 0.9, zf - 0.25}, {s * (W / 2 + 0.35), H - 0.5, zf - 0.15});
  }
  m.body = b.finish("bus");
  m.wheel_radius = rw;
  const double xw = W / 2 - 0.3;
  const double zfw = zf + 2.6, zrw = zr - 3.2;
  m.wheels = {{-xw, rw, zfw}, {xw, rw, zfw}, {-xw + 0.1, rw, zrw}, {xw - 0.1, rw, zrw}};
  m.wheel_width_scale = {1.0, 1.0, 2.0, 2.0};
  m.length = L + 0.2, m.width = W + 0.7, m.height = H + 0.3;
  finish_wheels(m, pal, 0.3);
  return m;
}

namespace {
// A seated rider: hips at (0, hip_y, hip_z), feet at foot_z, hands on the bar at (+-bar_x, bar_y, bar_z).
void add_rider(MeshBuilder& b, const Palette& pal, double hip_y, double hip_z, double foot_y, double foot_z,
               double bar_x, double bar_y, double bar_z, double lean, bool helmet) {
  const double shoulder_y = hip_y + 0.55 * std::cos(lean), shoulder_z = hip_z - 0.55 * std::sin(lean);
  for (double s : {-1.0, 1.0}) {
    V3 hip{s * 0.12, hip_y, hip_z}, knee{s * 0.17, hip_y - 0.05, hip_z - 0.42}, foot{s * 0.17, foot_y, foot_z};
    b.beam(pal.human, hip, knee, 0.14, 0.14);
    b.beam(pal.human, knee, foot, 0.11, 0.11);
    b.beam(pal.human, {s * 0.2, shoulder_y - 0.04, shoulder_z}, {s * bar_x, bar_y, bar_z}, 0.09, 0.09);
  }
  b.hexahedron(pal.human, {V3{-0.16, hip_y, hip_z - 0.11}, V3{0.16, hip_y, hip_z - 0.11}, V3{0.16, hip_y, hip_z + 0.11},
                           V3{-0.16, hip_y, hip_z + 0.11}, V3{-0.21, shoulder_y, shoulder_z - 0.12},
                           V3{0.21, shoulder_y, shoulder_z - 0.12}, V3{0.21, shoulder_y, shoulder_z + 0.12},
                           V3{-0.21, shoulder_y, shoulder_z + 0.12}});
  V3 head{0, shoulder_y + 0.2, shoulder_z - 0.05};
  if (helmet)
    b.ellipsoid(pal.helmet, head, {0.14, 0.14, 0.16}, 1, 0.0, nullptr);
  else
    b.ellipsoid(pal.human, head, {0.085, 0.115, 0.1}, 1, 0.0, nullptr);
}
}  // namespace

VehicleModel make_motorbike(Rng& rng, const Palette& pal, int paint, bool with_rider) {
  VehicleModel m;
  m.cls = "motorbike";
  const double wb = rng.uniform(1.35, 1.5), rw = rng.uniform(0.29, 0.33);
  const double zf = -wb / 2;
  MeshBuilder b;
  aabox(b, pal.chassis, {-0.17, 0.28, -0.3}, {0.17, 0.62, 0.25});
  b.hexahedron(paint, {V3{-0.16, 0.62, -0.35}, V3{0.16, 0.62, -0.35}, V3{0.16, 0.62, 0.15}, V3{-0.16, 0.62, 0.15},
                       V3{-0.12, 0.88, -0.3}, V3{0.12, 0.88, -0.3}, V3{0.12, 0.88, 0.05}, V3{-0.12, 0.88, 0.05}});
  aabox(b, pal.bumper, {-0.14, 0.78, 0.05}, {0.14, 0.9, 0.55});
  b.hexahedron(paint, {V3{-0.1, 0.62, 0.4}, V3{0.1, 0.62, 0.4}, V3{0.1, 0.72, 0.78}, V3{-0.1, 0.72, 0.78},
                       V3{-0.1, 0.8, 0.4}, V3{0.1, 0.8, 0.4}, V3{0.1, 0.85, 0.78}, V3{-0.1, 0.85, 0.78}});
  for (double s : {-1.0, 1.0}) b.beam(pal.rim, {s * 0.08, rw, zf}, {s * 0.08, 0.95, zf + 0.22}, 0.05, 0.05);
  b.beam(pal.chassis, {-0.38, 1.02, zf + 0.28}, {0.38, 1.02, zf + 0.28}, 0.03, 0.03);
  aabox(b, pal.lamp_glass, {-0.1, 0.85, zf + 0.08}, {0.1, 0.98, zf + 0.16});
  if (rng.chance(0.5))
    b.hexahedron(paint, {V3{-0.2, 0.6, zf + 0.15}, V3{0.2, 0.6, zf + 0.15}, V3{0.22, 0.6, zf + 0.45}, V3{-0.22, 0.6, zf + 0.45},
                         V3{-0.15, 1.05, zf + 0.25}, V3{0.15, 1.05, zf + 0.25}, V3{0.15, 1.0, zf + 0.5}, V3{-0.15, 1.0, zf + 0.5}});
  b.cylinder(pal.rim, {0.2, 0.35, 0.0}, {0, 0.15, 1}, 0.05, 0.7, 8);
  if (with_rider) add_rider(b, pal, 0.95, 0.3, 0.35, 0.05, 0.32, 1.02, zf + 0.3, 0.45, true);
  m.body = b.finish(with_rider ? "motorbike_rider" : "motorbike");
  m.wheel_radius = rw;
  m.wheels = {{0, rw, zf}, {0, rw, -zf}};
  m.length = wb + 2 * rw, m.width = 0.8, m.height = with_rider ? 1.8 : 1.1;
  finish_wheels(m, pal, 0.14);
  return m;
}

VehicleModel make_bicycle(Rng& rng, const Palette& pal, int paint, bool with_rider) {
  VehicleModel m;
  m.cls = "bicycle";
  const double rw = rng.uniform(0.33, 0.35), half = 0.52;
  MeshBuilder b;
  const double t = 0.035;
  V3 rear{0, rw, half}, bb{0, 0.3, 0.05}, seat{0, 0.88, 0.2}, head_top{0, 0.95, -0.38}, head_bottom{0, 0.78, -0.42},
      front{0, rw, -half};
  b.beam(paint, bb, seat, t, t);
  b.beam(paint, seat, head_top, t, t);
  b.beam(paint, bb, head_bottom, t, t);
  b.beam(paint, head_bottom, head_top, t, t);
  for (double s : {-1.0, 1.0}) {
    b.beam(paint, bb + V3{s * 0.05, 0, 0}, rear + V3{s * 0.06, 0, 0}, 0.02, 0.02);
    b.beam(paint, seat + V3{s * 0.04, -0.05, 0}, rear + V3{s * 0.06, 0, 0}, 0.02, 0.02);
    b.beam(paint, head_bottom + V3{s * 0.04, 0, 0}, front + V3{s * 0.05, 0, 0}, 0.02, 0.02);
    b.beam(pal.chassis, bb, bb + V3{s * 0.12, -0.1, s * 0.12}, 0.02, 0.02);
  }
  b.beam(pal.chassis, head_top, {0, 1.0, -0.42}, 0.03, 0.03);
  b.beam(pal.chassis, {-0.3, 1.0, -0.42}, {0.3, 1.0, -0.42}, 0.025, 0.025);
  aabox(b, pal.bumper, {-0.08, 0.9, 0.08}, {0.08, 0.96, 0.34});
  if (with_rider) add_rider(b, pal, 0.98, 0.22, 0.25, 0.02, 0.3, 1.0, -0.4, 0.55, rng.chance(0.5));
  m.body = b.finish(with_rider ? "cyclist" : "bicycle");
  m.wheel_radius = rw;
  m.wheels = {{0, rw, -half}, {0, rw, half}};
  m.wheel_width_scale = {1.0, 1.0};
  m.length = 2 * half + 2 * rw, m.width = 0.65, m.height = with_rider ? 1.75 : 1.05;
  // Wheel: a tyre ring, a rim ring and a few spokes, so the spinning wheel has moving metal.
  MeshBuilder w;
  const int n = 14;
  for (int i = 0; i < n; ++i) {
    double a0 = 2 * kPi * i / n, a1 = 2 * kPi * (i + 1) / n;
    w.beam(pal.tyre, {0, rw * std::cos(a0), rw * std::sin(a0)}, {0, rw * std::cos(a1), rw * std::sin(a1)}, 0.035, 0.035,
           {1, 0, 0});
    const double rr = rw - 0.035;
    w.beam(pal.rim, {0, rr * std::cos(a0), rr * std::sin(a0)}, {0, rr * std::cos(a1), rr * std::sin(a1)}, 0.02, 0.02,
           {1, 0, 0});
  }
  for (int i = 0; i < 6; ++i) {
    double a = 2 * kPi * i / 6;
    w.beam(pal.rim, {0, 0, 0}, {0, (rw - 0.04) * std::cos(a), (rw - 0.04) * std::sin(a)}, 0.006, 0.006, {1, 0, 0});
  }
  w.cylinder(pal.rim, {-0.05, 0, 0}, {1, 0, 0}, 0.025, 0.1, 8);
  m.wheel = w.finish(m.body.name + "_wheel");
  return m;
}

HumanModel make_human(const Palette& pal) {
  HumanModel h;
  MeshBuilder b;
  aabox(b, pal.human, {-0.17, 0.86, -0.11}, {0.17, 1.0, 0.11});
  b.hexahedron(pal.human, {V3{-0.16, 1.0, -0.11}, V3{0.16, 1.0, -0.11}, V3{0.16, 1.0, 0.11}, V3{-0.16, 1.0, 0.11},
                           V3{-0.21, 1.45, -0.12}, V3{0.21, 1.45, -0.12}, V3{0.21, 1.45, 0.12}, V3{-0.21, 1.45, 0.12}});
  b.cylinder(pal.human, {0, 1.45, 0}, {0, 1, 0}, 0.05, 0.08, 8);
  b.ellipsoid(pal.human, {0, 1.64, 0}, {0.085, 0.115, 0.1}, 1, 0.0, nullptr);
  h.body = b.finish("pedestrian");
  MeshBuilder leg;
  leg.hexahedron(pal.human, {V3{-0.05, -0.84, -0.05}, V3{0.05, -0.84, -0.05}, V3{0.05, -0.84, 0.05}, V3{-0.05, -0.84, 0.05},
                             V3{-0.075, 0, -0.08}, V3{0.075, 0, -0.08}, V3{0.075, 0, 0.08}, V3{-0.075, 0, 0.08}});
  aabox(leg, pal.human, {-0.05, -0.92, -0.17}, {0.05, -0.84, 0.06});
  h.leg = leg.finish("pedestrian_leg");
  MeshBuilder arm;
  arm.hexahedron(pal.human, {V3{-0.035, -0.58, -0.04}, V3{0.035, -0.58, -0.04}, V3{0.035, -0.58, 0.04}, V3{-0.035, -0.58, 0.04},
                             V3{-0.05, 0, -0.055}, V3{0.05, 0, -0.055}, V3{0.05, 0, 0.055}, V3{-0.05, 0, 0.055}});
  arm.ellipsoid(pal.human, {0, -0.65, 0}, {0.04, 0.07, 0.05}, 0, 0.0, nullptr);
  h.arm = arm.finish("pedestrian_arm");
  h.hip_left = {-0.09, 0.92, 0};
  h.hip_right = {0.09, 0.92, 0};
  h.shoulder_left = {-0.25, 1.42, 0};
  h.shoulder_right = {0.25, 1.42, 0};
  return h;
}

SceneMesh make_tree(Rng& rng, const Palette& pal, const std::string& name) {
  MeshBuilder b;
  const double r0 = rng.uniform(0.15, 0.3), trunk = rng.uniform(1.8, 3.5);
  const bool conifer = rng.chance(0.25);
  if (conifer) {
    b.frustum(pal.bark, {0, 0, 0}, {0, 1, 0}, r0, 0.5 * r0, trunk + 1.0, 8);
    double y = trunk, r = rng.uniform(1.5, 2.5);
    for (int i = 0; i < 4; ++i) {
      const double hgt = rng.uniform(1.6, 2.4);
      b.frustum(pal.leaf, {0, y, 0}, {0, 1, 0}, r, 0.25 * r, hgt, 10);
      y += 0.7 * hgt;
      r *= 0.72;
    }
  } else {
    b.frustum(pal.bark, {0, 0, 0}, {0, 1, 0}, r0, 0.7 * r0, trunk, 8);
    const double R = rng.uniform(1.3, 3.0);
    const V3 c{0, trunk + 0.8 * R, 0};
    for (int i = 0; i < 3; ++i) {
      double a = rng.uniform(0, 2 * kPi);
      b.beam(pal.bark, {0, trunk - 0.1, 0}, c + V3{0.6 * R * std::cos(a), 0.2 * R, 0.6 * R * std::sin(a)}, 0.12, 0.12);
    }
    b.ellipsoid(pal.leaf, c, {R, R * rng.uniform(0.8, 1.3), R}, 1, 0.18, &rng);
    for (int i = 0; i < 2; ++i) {
      double a = rng.uniform(0, 2 * kPi), r = R * rng.uniform(0.5, 0.7);
      b.ellipsoid(pal.leaf, c + V3{0.7 * R * std::cos(a), rng.uniform(-0.2, 0.4) * R, 0.7 * R * std::sin(a)}, {r, r, r}, 1, 0.2,
                  &rng);
    }
  }
  return b.finish(name);
}

SceneMesh make_bush(Rng& rng, const Palette& pal, const std::string& name) {
  MeshBuilder b;
  const int n = rng.integer(2, 4);
  for (int i = 0; i < n; ++i) {
    const double r = rng.uniform(0.4, 0.9);
    b.ellipsoid(pal.leaf, {rng.uniform(-0.6, 0.6), 0.75 * r, rng.uniform(-0.4, 0.4)}, {r, 0.8 * r, r}, 1, 0.2, &rng);
  }
  return b.finish(name);
}

SceneMesh make_street_lamp(Rng& rng, const Palette& pal, double arm) {
  MeshBuilder b;
  const double h = rng.uniform(6.0, 9.0);
  aabox(b, pal.pole_metal, {-0.16, 0, -0.16}, {0.16, 0.5, 0.16});
  b.frustum(pal.pole_metal, {0, 0.5, 0}, {0, 1, 0}, 0.09, 0.06, h - 0.5, 10);
  b.beam(pal.pole_metal, {0, h - 0.35, 0}, {-arm, h, 0}, 0.08, 0.08);
  aabox(b, pal.pole_metal, {-arm - 0.35, h - 0.1, -0.15}, {-arm + 0.25, h + 0.08, 0.15});
  aabox(b, pal.lamp_glass, {-arm - 0.3, h - 0.14, -0.12}, {-arm + 0.2, h - 0.1, 0.12});
  return b.finish("street_lamp");
}

namespace {
void traffic_head(MeshBuilder& b, const Palette& pal, V3 c) {
  aabox(b, pal.bin_plastic, c + V3{-0.3, -0.55, -0.14}, c + V3{0.3, 0.55, -0.12});
  aabox(b, pal.bin_plastic, c + V3{-0.16, -0.47, -0.12}, c + V3{0.16, 0.47, 0.12});
  for (double dy : {-0.3, 0.0, 0.3}) {
    b.cylinder(pal.lamp_glass, c + V3{0, dy, 0.12}, {0, 0, 1}, 0.1, 0.025, 10);
    aabox(b, pal.bin_plastic, c + V3{-0.12, dy + 0.1, 0.12}, c + V3{0.12, dy + 0.125, 0.3});
  }
}
}  // namespace

SceneMesh make_traffic_light(const Palette& pal, double mast_arm) {
  MeshBuilder b;
  const double h = mast_arm > 0 ? 6.0 : 3.3;
  b.cylinder(pal.pole_metal, {0, 0, 0}, {0, 1, 0}, mast_arm > 0 ? 0.12 : 0.08, h, 10);
  traffic_head(b, pal, {0, 2.65, 0.05});
  if (mast_arm > 0) {
    b.beam(pal.pole_metal, {0, 5.8, 0}, {-mast_arm, 5.8, 0}, 0.12, 0.12);
    traffic_head(b, pal, {-mast_arm + 0.3, 5.15, 0.05});
  }
  return b.finish(mast_arm > 0 ? "traffic_light_mast" : "traffic_light");
}

SceneMesh make_sign(const Palette& pal, SignShape shape, double size, double height) {
  MeshBuilder b;
  b.cylinder(pal.galvanised, {0, 0, 0}, {0, 1, 0}, 0.035, height, 8);
  const double cy = height - 0.5 * size, r = 0.5 * size;
  std::vector<V3> poly;
  auto ring = [&](int n, double phase) {
    for (int i = 0; i < n; ++i) {
      double a = phase + 2 * kPi * i / n;
      poly.push_back({r * std::cos(a), cy + r * std::sin(a), 0.045});
    }
  };
  switch (shape) {
    case SignShape::Rectangle:
      poly = {{-r, cy - 0.7 * r, 0.045}, {r, cy - 0.7 * r, 0.045}, {r, cy + 0.7 * r, 0.045}, {-r, cy + 0.7 * r, 0.045}};
      break;
    case SignShape::Octagon: ring(8, kPi / 8); break;
    case SignShape::Triangle: ring(3, kPi / 2); break;
    case SignShape::Circle: ring(16, 0); break;
  }
  b.extrude(pal.sign_face, poly, {0, 0, 0.012});
  b.beam(pal.galvanised, {0, cy, 0.0}, {0, cy, 0.045}, 0.08, 0.05);
  return b.finish("sign");
}

SceneMesh make_bollard(const Palette& pal, bool concrete) {
  MeshBuilder b;
  if (concrete)
    b.frustum(pal.barrier_concrete, {0, 0, 0}, {0, 1, 0}, 0.22, 0.18, 0.6, 10);
  else
    b.cylinder(pal.pole_metal, {0, 0, 0}, {0, 1, 0}, 0.08, 0.9, 10);
  return b.finish(concrete ? "bollard_concrete" : "bollard");
}

SceneMesh make_bin(const Palette& pal) {
  MeshBuilder b;
  b.frustum(pal.bin_plastic, {0, 0, 0}, {0, 1, 0}, 0.25, 0.3, 0.9, 10);
  b.cylinder(pal.bin_plastic, {0, 0.9, 0}, {0, 1, 0}, 0.32, 0.06, 10);
  return b.finish("bin");
}

SceneMesh make_hydrant(const Palette& pal) {
  MeshBuilder b;
  b.cylinder(pal.pole_metal, {0, 0, 0}, {0, 1, 0}, 0.12, 0.6, 10);
  b.ellipsoid(pal.pole_metal, {0, 0.6, 0}, {0.13, 0.1, 0.13}, 0, 0.0, nullptr);
  b.cylinder(pal.pole_metal, {-0.2, 0.42, 0}, {1, 0, 0}, 0.05, 0.4, 8);
  return b.finish("hydrant");
}

SceneMesh make_bench(const Palette& pal) {
  MeshBuilder b;
  aabox(b, pal.wood, {-0.9, 0.42, -0.22}, {0.9, 0.47, 0.22});
  aabox(b, pal.wood, {-0.9, 0.55, 0.2}, {0.9, 0.85, 0.25});
  for (double x : {-0.8, 0.8}) {
    aabox(b, pal.pole_metal, {x - 0.03, 0, -0.2}, {x + 0.03, 0.42, -0.14});
    aabox(b, pal.pole_metal, {x - 0.03, 0, 0.18}, {x + 0.03, 0.85, 0.24});
  }
  return b.finish("bench");
}

SceneMesh make_bus_shelter(const Palette& pal) {
  MeshBuilder b;
  for (double x : {-1.5, 1.5})
    for (double z : {-0.7, 0.7}) b.beam(pal.pole_metal, {x, 0, z}, {x, 2.45, z}, 0.08, 0.08, {0, 0, 1});
  b.box(pal.shelter_glass, {-1.45, 0.1, 0.69}, {1.45, 2.3, 0.71});
  for (double x : {-1.5, 1.5}) b.box(pal.shelter_glass, {x - 0.01, 0.1, -0.2}, {x + 0.01, 2.3, 0.66});
  aabox(b, pal.facade_metal, {-1.65, 2.45, -0.85}, {1.65, 2.58, 0.85});
  aabox(b, pal.wood, {-1.2, 0.45, 0.3}, {1.2, 0.5, 0.6});
  return b.finish("bus_shelter");
}

SceneMesh make_bike_rack(const Palette& pal, int hoops, double pitch) {
  MeshBuilder b;
  for (int i = 0; i < hoops; ++i) {
    const double x = pitch * i;
    b.beam(pal.galvanised, {x - 0.35, 0, 0}, {x - 0.35, 0.78, 0}, 0.05, 0.05, {0, 0, 1});
    b.beam(pal.galvanised, {x + 0.35, 0, 0}, {x + 0.35, 0.78, 0}, 0.05, 0.05, {0, 0, 1});
    b.beam(pal.galvanised, {x - 0.38, 0.8, 0}, {x + 0.38, 0.8, 0}, 0.05, 0.05);
  }
  return b.finish("bike_rack");
}

SceneMesh make_guardrail_post(const Palette& pal) {
  MeshBuilder b;
  aabox(b, pal.galvanised, {-0.05, 0, -0.075}, {0.05, 0.72, 0.075});
  return b.finish("guardrail_post");
}

SceneMesh make_delineator(const Palette& pal) {
  MeshBuilder b;
  b.prism_y(pal.bin_plastic, {{-0.06, -0.05}, {0.06, -0.05}, {0.06, 0.05}, {0, 0.09}, {-0.06, 0.05}}, 0, 1.0);
  aabox(b, pal.plate, {-0.04, 0.75, -0.052}, {0.04, 0.9, -0.05});
  return b.finish("delineator");
}

BuildingParams draw_building(Rng& rng, const Palette& pal, double width, bool downtown) {
  BuildingParams p;
  p.width = width;
  p.depth = rng.uniform(10, 18);
  p.floors = downtown ? rng.integer(4, 10) : rng.integer(2, 6);
  p.floor_height = rng.uniform(2.9, 3.5);
  p.ground_floor_height = rng.uniform(3.4, 4.6);
  p.bay = rng.uniform(2.4, 3.8);
  p.window_ratio = rng.uniform(0.4, 0.72);
  p.window_height = rng.uniform(1.2, std::min(1.9, p.floor_height - 1.1));
  p.sill = rng.uniform(0.7, 1.0);
  if (p.sill + p.window_height > p.floor_height - 0.25) p.sill = p.floor_height - 0.25 - p.window_height;
  p.recess = rng.uniform(0.08, 0.3);
  p.curtain_wall = rng.chance(downtown ? 0.25 : 0.08);
  p.shop_front = rng.chance(downtown ? 0.7 : 0.35);
  p.balconies = !p.curtain_wall && rng.chance(0.35);
  p.facade_material = rng.pick(pal.facade);
  return p;
}

namespace {

// One wall face of a building: a point at (a along the face, v up, d into the wall) is o + u a + y v - n d.
struct Face {
  V3 o, u, n;
  double width, height;
  V3 at(double a, double v, double d = 0) const { return o + u * a + V3{0, v, 0} - n * d; }
};

void wall_rect(MeshBuilder& b, int mat, const Face& f, double a0, double a1, double v0, double v1) {
  if (a1 - a0 < 1e-3 || v1 - v0 < 1e-3) return;
  b.face(mat, {f.at(a0, v0), f.at(a1, v0), f.at(a1, v1), f.at(a0, v1)}, f.at(0.5 * (a0 + a1), 0.5 * (v0 + v1), 1.0));
}

// A recessed opening: four reveals in the wall material, glass at the back, a mullion.
void opening(MeshBuilder& b, const Palette& pal, int wall, const Face& f, double a0, double a1, double v0, double v1, double r) {
  const double am = 0.5 * (a0 + a1), vm = 0.5 * (v0 + v1);
  b.face(wall, {f.at(a0, v0), f.at(a0, v1), f.at(a0, v1, r), f.at(a0, v0, r)}, f.at(a0 - 0.5, vm, 0.5 * r));
  b.face(wall, {f.at(a1, v0), f.at(a1, v1), f.at(a1, v1, r), f.at(a1, v0, r)}, f.at(a1 + 0.5, vm, 0.5 * r));
  b.face(wall, {f.at(a0, v0), f.at(a1, v0), f.at(a1, v0, r), f.at(a0, v0, r)}, f.at(am, v0 - 0.5, 0.5 * r));
  b.face(wall, {f.at(a0, v1), f.at(a1, v1), f.at(a1, v1, r), f.at(a0, v1, r)}, f.at(am, v1 + 0.5, 0.5 * r));
  b.face(pal.window_glass, {f.at(a0, v0, r), f.at(a1, v0, r), f.at(a1, v1, r), f.at(a0, v1, r)}, f.at(am, vm, r + 1.0));
}

void mullion(MeshBuilder& b, const Palette& pal, const Face& f, double a0, double a1, double v0, double v1, double r) {
  const double am = 0.5 * (a0 + a1);
  if (a1 - a0 > 0.9) b.beam(pal.window_frame, f.at(am, v0, r - 0.03), f.at(am, v1, r - 0.03), 0.05, 0.05, f.n);
}

void punched_facade(MeshBuilder& b, Rng& rng, const Palette& pal, const BuildingParams& p, const Face& f, bool street) {
  const int wall = p.facade_material;
  const int n = std::max(1, static_cast<int>((f.width - 1.0) / p.bay));
  const double margin = 0.5 * (f.width - n * p.bay);
  const double ww = p.bay * p.window_ratio;
  const int door = rng.integer(0, n - 1);
  for (int k = 0; k < p.floors; ++k) {
    const double vb = k == 0 ? 0.0 : p.ground_floor_height + (k - 1) * p.floor_height;
    const double fl = k == 0 ? p.ground_floor_height : p.floor_height;
    double w0, w1, win_w;
    if (k == 0 && p.shop_front && street) {
      w0 = 0.45, w1 = fl - 0.7, win_w = p.bay * 0.85;
    } else {
      w0 = p.sill, w1 = p.sill + p.window_height, win_w = ww;
    }
    const bool door_floor = k == 0 && street;
    const double door_c = margin + (door + 0.5) * p.bay;
    if (door_floor) {
      wall_rect(b, wall, f, 0, door_c - 0.6, vb, vb + w0);
      wall_rect(b, wall, f, door_c + 0.6, f.width, vb, vb + w0);
    } else {
      wall_rect(b, wall, f, 0, f.width, vb, vb + w0);
    }
    wall_rect(b, wall, f, 0, f.width, vb + w1, vb + fl);
    double prev = 0;
    for (int i = 0; i < n; ++i) {
      const double c = margin + (i + 0.5) * p.bay;
      const bool is_door = door_floor && i == door;
      const double half = is_door ? 0.6 : 0.5 * win_w;
      const double a0 = c - half, a1 = c + half, v0 = vb + w0;
      wall_rect(b, wall, f, prev, a0, vb + w0, vb + w1);
      if (is_door) {
        const double door_top = std::min(2.3, w1);
        wall_rect(b, wall, f, a0, a1, vb + door_top, vb + w1);
        opening(b, pal, wall, f, a0, a1, vb, vb + door_top, p.recess + 0.3);
      } else {
        opening(b, pal, wall, f, a0, a1, v0, vb + w1, p.recess);
        if (street) mullion(b, pal, f, a0, a1, v0, vb + w1, p.recess);
        if (k > 0 && street) {  // sill ledge, 6 cm proud of the wall
          V3 s0 = f.at(a0 - 0.05, v0 - 0.06, -0.06), s1 = f.at(a1 + 0.05, v0, 0.0);
          b.box(wall, {std::min(s0.x, s1.x), std::min(s0.y, s1.y), std::min(s0.z, s1.z)},
                {std::max(s0.x, s1.x), std::max(s0.y, s1.y), std::max(s0.z, s1.z)});
        }
      }
      if (k > 0 && street && p.balconies && i % 2 == 0) {
        const double bw0 = a0 - 0.3, bw1 = a1 + 0.3, depth = 1.2;
        V3 q0 = f.at(bw0, vb - 0.15, 0.0), q1 = f.at(bw1, vb, 0.0) + f.n * depth;
        b.box(pal.wall_concrete, {std::min(q0.x, q1.x), std::min(q0.y, q1.y), std::min(q0.z, q1.z)},
              {std::max(q0.x, q1.x), std::max(q0.y, q1.y), std::max(q0.z, q1.z)});
        V3 e0 = f.at(bw0, vb + 1.0) + f.n * depth, e1 = f.at(bw1, vb + 1.0) + f.n * depth;
        b.beam(pal.window_frame, e0, e1, 0.05, 0.05);
        b.beam(pal.window_frame, f.at(bw0, vb + 1.0), e0, 0.05, 0.05);
        b.beam(pal.window_frame, f.at(bw1, vb + 1.0), e1, 0.05, 0.05);
        for (double a = bw0; a <= bw1 + 1e-9; a += 0.5 * (bw1 - bw0))
          b.beam(pal.window_frame, f.at(a, vb) + f.n * depth, f.at(a, vb + 1.0) + f.n * depth, 0.04, 0.04);
      }
      prev = a1;
    }
    wall_rect(b, wall, f, prev, f.width, vb + w0, vb + w1);
  }
}

void curtain_facade(MeshBuilder& b, const Palette& pal, const BuildingParams& p, const Face& f) {
  const double top = f.height;
  for (int k = 0; k < p.floors; ++k) {
    const double vb = k == 0 ? 0.0 : p.ground_floor_height + (k - 1) * p.floor_height;
    const double fl = k == 0 ? p.ground_floor_height : p.floor_height;
    wall_rect(b, pal.window_glass, f, 0, f.width, vb, vb + fl - 0.45);
    wall_rect(b, pal.facade_metal, f, 0, f.width, vb + fl - 0.45, vb + fl);
    b.beam(pal.window_frame, f.at(0, vb + fl - 0.45) + f.n * 0.04, f.at(f.width, vb + fl - 0.45) + f.n * 0.04, 0.08, 0.08);
  }
  const int n = std::max(1, static_cast<int>(f.width / (0.5 * p.bay)));
  for (int i = 0; i <= n; ++i) {
    const double a = f.width * i / n;
    b.beam(pal.window_frame, f.at(a, 0) + f.n * 0.06, f.at(a, top) + f.n * 0.06, 0.08, 0.12, f.n);
  }
}

}  // namespace

SceneMesh make_building(Rng& rng, const Palette& pal, const BuildingParams& p, const std::string& name) {
  MeshBuilder b;
  const double H = p.ground_floor_height + (p.floors - 1) * p.floor_height;
  const double W = p.width, D = p.depth;
  // Faces seen from outside: street (z = 0, facing -Z), right end (x = W), back (z = D), left end (x = 0).
  Face street{{0, 0, 0}, {1, 0, 0}, {0, 0, -1}, W, H};
  Face right{{W, 0, 0}, {0, 0, 1}, {1, 0, 0}, D, H};
  Face back{{W, 0, D}, {-1, 0, 0}, {0, 0, 1}, W, H};
  Face left{{0, 0, D}, {0, 0, -1}, {-1, 0, 0}, D, H};
  if (p.curtain_wall)
    curtain_facade(b, pal, p, street);
  else
    punched_facade(b, rng, pal, p, street, true);
  for (const Face* f : {&right, &left}) {
    if (rng.chance(0.35)) {
      BuildingParams side = p;
      side.shop_front = false;
      side.balconies = false;
      punched_facade(b, rng, pal, side, *f, false);
    } else {
      wall_rect(b, p.facade_material, *f, 0, f->width, 0, H);
    }
  }
  wall_rect(b, p.facade_material, back, 0, W, 0, H);
  b.face(pal.roof, {V3{0, H, 0}, V3{W, H, 0}, V3{W, H, D}, V3{0, H, D}}, V3{0.5 * W, H - 1, 0.5 * D});
  // Parapet and cornice.
  const double t = 0.25, ph = rng.uniform(0.3, 0.9);
  b.box(p.facade_material, {-0.15, H, -0.15}, {W + 0.15, H + ph, t - 0.15});
  b.box(p.facade_material, {-0.15, H, D - t + 0.15}, {W + 0.15, H + ph, D + 0.15});
  b.box(p.facade_material, {-0.15, H, t - 0.15}, {t - 0.15, H + ph, D - t + 0.15});
  b.box(p.facade_material, {W - t + 0.15, H, t - 0.15}, {W + 0.15, H + ph, D - t + 0.15});
  if (!p.curtain_wall) b.box(p.facade_material, {-0.05, p.ground_floor_height - 0.25, -0.25}, {W + 0.05, p.ground_floor_height, 0.0});
  const int units = rng.integer(0, 3);
  for (int i = 0; i < units; ++i) {
    const double x = rng.uniform(1, std::max(1.5, W - 3)), z = rng.uniform(1, std::max(1.5, D - 3));
    b.box(pal.facade_metal, {x, H, z}, {x + rng.uniform(1, 2.5), H + rng.uniform(0.8, 2.0), z + rng.uniform(1, 2)});
  }
  return b.finish(name);
}

}  // namespace r2s2::scenes::procgen
