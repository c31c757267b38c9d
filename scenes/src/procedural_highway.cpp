// Procedural highway scenes: a divided, possibly curved carriageway with shoulders, a barrier or grass
// median, guard rails, delineators, noise walls, lamps, signs, gantries and overpasses, roadside vegetation
// and lane traffic that is faster toward the median.
#include <algorithm>
#include <cmath>

#include "procedural_generator.h"

namespace r2s2::scenes::procgen {
namespace {

constexpr double kSweepStep = 8.0;  // m, longest straight piece of a swept section (curves stay smooth)

}  // namespace

// The "layout" stream draws the highway in the order of the steps below; the vegetation and the traffic
// have streams of their own.
void Generator::build_highway() {
  Rng r = rng_.fork("layout");
  const HighwayLayout highway = draw_highway_cross_section(r);
  add_highway_lanes(r, highway);
  lay_carriageways(r, highway);
  lay_highway_median(highway);
  put_up_guardrails(r, highway);
  put_up_delineators(r, highway);
  put_up_noise_walls(r, highway);
  light_highway(r, highway);
  put_up_highway_signs(r, highway);
  maybe_add_gantry(r, highway);
  maybe_add_overpass(r, highway);
  plant_verges(highway);
  maybe_add_broken_down_car(r, highway);
  drive_highway_traffic(highway);
}

// ---- cross-section and lanes

HighwayLayout Generator::draw_highway_cross_section(Rng& r) {
  HighwayLayout highway;
  json h;
  highway.lanes_per_dir = r.integer(2, 4);
  highway.lane_width = r.uniform(3.5, 3.75);
  highway.barrier_median = r.chance(0.55);
  highway.median_width = highway.barrier_median ? r.uniform(0.8, 1.6) : r.uniform(4.0, 12.0);
  highway.inner_shoulder = r.uniform(0.5, 1.0);
  highway.outer_shoulder = r.uniform(2.5, 3.2);
  highway.outer_guardrail = r.chance(0.75);
  highway.noise_wall = r.chance(0.4);
  highway.verge_width = r.uniform(3, 8);
  h["lanes_per_direction"] = highway.lanes_per_dir, h["lane_width"] = highway.lane_width;
  h["barrier_median"] = highway.barrier_median, h["median_width"] = highway.median_width;
  h["inner_shoulder"] = highway.inner_shoulder, h["outer_shoulder"] = highway.outer_shoulder;
  h["outer_guardrail"] = highway.outer_guardrail, h["noise_wall"] = highway.noise_wall;
  h["verge_width"] = highway.verge_width;
  const double k = R_.road_curvature_per_km.max > R_.road_curvature_per_km.min && r.chance(0.7)
                       ? draw(r, R_.road_curvature_per_km) / 1000.0
                       : 0.0;
  road_.curvature = k;
  h["curvature_per_km"] = k * 1000.0;
  draws_["highway"] = h;
  const double hm = 0.5 * highway.median_width;
  highway.half_median = hm;
  highway.edge = hm + highway.inner_shoulder + highway.lanes_per_dir * highway.lane_width;
  highway.pave = highway.edge + highway.outer_shoulder;
  return highway;
}

// Lanes: index 0.. from the median outward in the ego direction, then the other carriageway. A stationary
// ego waits on the hard shoulder, outside every lane.
void Generator::add_highway_lanes(Rng& r, const HighwayLayout& highway) {
  const int lanes = highway.lanes_per_dir;
  const double lane_w = highway.lane_width, inner_edge = highway.half_median + highway.inner_shoulder;
  for (int i = 0; i < lanes; ++i) lanes_.push_back({inner_edge + (i + 0.5) * lane_w, 1, lane_w, i == lanes - 1, false, 0});
  for (int i = 0; i < lanes; ++i) lanes_.push_back({-(inner_edge + (i + 0.5) * lane_w), -1, lane_w, i == lanes - 1, false, 0});
  if (ego_stationary_) {
    ego_lateral_ = highway.edge + 0.5 * highway.outer_shoulder;
  } else {
    const int ego_lane = r.integer(0, lanes - 1);
    lanes_[static_cast<std::size_t>(ego_lane)].ego_lane = true;
    ego_lateral_ = lanes_[static_cast<std::size_t>(ego_lane)].lateral;
  }
  s_min_ = -80;
  s_max_ = ego_speed_ * T_ + 220;
}

// ---- road surface

// Carriageways with shoulders, the verges beyond, edge lines and lane dashes (6 m on, 12 m off).
void Generator::lay_carriageways(Rng& r, const HighwayLayout& highway) {
  MeshBuilder& b = road_mesh_;
  const double hm = highway.half_median, pave = highway.pave, verge = highway.verge_width;
  for (int side : {1, -1}) {
    const double a = side > 0 ? hm : -pave, c = side > 0 ? pave : -hm;
    sweep(b, pal_.asphalt, road_, s_min_, s_max_, rect(a, c, -0.3, 0.0), kSweepStep);
    const double v0 = side > 0 ? pave : -(pave + verge + 30), v1 = side > 0 ? pave + verge + 30 : -pave;
    sweep(b, pal_.soil, road_, s_min_, s_max_, rect(v0, v1, -0.4, -0.05), kSweepStep);
    for (double lat : {hm + highway.inner_shoulder, highway.edge}) {
      const double l = side * lat;
      sweep(b, pal_.road_paint, road_, s_min_, s_max_, rect(l - 0.1, l + 0.1, 0.0, 0.004), kSweepStep);
    }
    for (int i = 1; i < highway.lanes_per_dir; ++i) {
      const double l = side * (hm + highway.inner_shoulder + i * highway.lane_width);
      for (double s = s_min_ + r.uniform(0, 18); s < s_max_ - 6; s += 18)
        sweep(b, pal_.road_paint, road_, s, s + 6, rect(l - 0.08, l + 0.08, 0.0, 0.004), kSweepStep);
    }
  }
}

// A paved median under a concrete safety barrier (New Jersey profile), or a grass strip.
void Generator::lay_highway_median(const HighwayLayout& highway) {
  MeshBuilder& b = road_mesh_;
  const double hm = highway.half_median;
  if (highway.barrier_median) {
    sweep(b, pal_.asphalt, road_, s_min_, s_max_, rect(-hm, hm, -0.3, 0.0), kSweepStep);
    sweep(b, pal_.barrier_concrete, road_, s_min_, s_max_,
          {{-0.305, 0}, {0.305, 0}, {0.305, 0.076}, {0.152, 0.33}, {0.076, 0.81}, {-0.076, 0.81}, {-0.152, 0.33}, {-0.305, 0.076}},
          kSweepStep);
  } else {
    sweep(b, pal_.grass, road_, s_min_, s_max_, rect(-hm, hm, -0.3, -0.02), kSweepStep);
  }
}

// ---- roadside equipment

// Outside the hard shoulders, and on both edges of a grass median (a barrier median needs none).
void Generator::put_up_guardrails(Rng& r, const HighwayLayout& highway) {
  const double hm = highway.half_median, pave = highway.pave;
  if (highway.outer_guardrail) {
    guardrail(r, pave + 0.6, -1);
    guardrail(r, -(pave + 0.6), 1);
  }
  if (!highway.barrier_median) {
    guardrail(r, hm - 0.8, 1);
    guardrail(r, -(hm - 0.8), -1);
  }
}

// A W-beam (two slanted metal strips) on posts at lateral `lat`, facing the traffic on side `face`.
void Generator::guardrail(Rng& r, double lat, int face) {
  const double d = face * 0.05;
  sweep(rail_mesh_, pal_.galvanised, road_, s_min_, s_max_,
        {{lat + 0.15 * face, 0.45}, {lat + 0.15 * face + d, 0.6}, {lat + 0.15 * face + d + 0.004 * face, 0.6},
         {lat + 0.15 * face + 0.004 * face, 0.45}},
        kSweepStep);
  sweep(rail_mesh_, pal_.galvanised, road_, s_min_, s_max_,
        {{lat + 0.15 * face + d, 0.6}, {lat + 0.15 * face, 0.76}, {lat + 0.15 * face + 0.004 * face, 0.76},
         {lat + 0.15 * face + d + 0.004 * face, 0.6}},
        kSweepStep);
  const double pitch = r.uniform(2.0, 4.0);
  for (double s = s_min_ + 0.5; s < s_max_; s += pitch) {
    V3 p = road_.point(s, lat, 0);
    const double psi = road_.heading(s);
    V3 n{std::cos(psi), 0, std::sin(psi)};
    V3 along{std::sin(psi), 0, -std::cos(psi)};
    rail_mesh_.hexahedron(pal_.galvanised,
                          {p - n * 0.05 - along * 0.075, p + n * 0.05 - along * 0.075, p + n * 0.05 + along * 0.075,
                           p - n * 0.05 + along * 0.075, p - n * 0.05 - along * 0.075 + V3{0, 0.72, 0},
                           p + n * 0.05 - along * 0.075 + V3{0, 0.72, 0}, p + n * 0.05 + along * 0.075 + V3{0, 0.72, 0},
                           p - n * 0.05 + along * 0.075 + V3{0, 0.72, 0}});
    // Blockout between post and beam.
    V3 q = road_.point(s, lat + 0.05 * face, 0);
    rail_mesh_.beam(pal_.galvanised, q + V3{0, 0.6, 0}, road_.point(s, lat + 0.15 * face, 0.6), 0.1, 0.25);
  }
}

// Delineator posts every 50 m on both verges.
void Generator::put_up_delineators(Rng& r, const HighwayLayout& highway) {
  const double pave = highway.pave;
  const int delin = cached_mesh("delineator", [&] { return make_delineator(pal_); });
  for (int side : {1, -1})
    for (double s = s_min_ + r.uniform(0, 50); s < s_max_; s += 50)
      add_static("delineator", delin, road_.point(s, side * (pave + 1.2), -0.05), road_.heading(s) + (side > 0 ? 0 : kPi));
}

// Noise walls beyond the verges: a concrete wall with steel posts on its road side.
void Generator::put_up_noise_walls(Rng& r, const HighwayLayout& highway) {
  if (!highway.noise_wall) return;
  MeshBuilder& b = road_mesh_;
  for (int side : {1, -1}) {
    const double l = side * (highway.pave + highway.verge_width);
    const double hgt = r.uniform(3, 5);
    sweep(b, pal_.wall_concrete, road_, s_min_, s_max_, rect(l - 0.12, l + 0.12, -0.05, hgt), kSweepStep);
    for (double s = s_min_; s < s_max_; s += 4.0)
      b.beam(pal_.pole_metal, road_.point(s, l - side * 0.2, -0.05), road_.point(s, l - side * 0.2, hgt + 0.1), 0.2, 0.15,
             {1, 0, 0});
  }
}

// Street lamps on the median barrier (alternating sides) or staggered along both verges.
void Generator::light_highway(Rng& r, const HighwayLayout& highway) {
  const double pave = highway.pave;
  // The lamp mesh is built (and its draws taken) whether or not the highway is lit.
  const int lamp = cached_mesh("lamp", [&] { return make_street_lamp(r, pal_, 2.5); });
  if (!r.chance(0.6)) return;
  const double pitch = r.uniform(40, 60);
  for (double s = s_min_ + r.uniform(0, pitch); s < s_max_; s += pitch) {
    if (highway.barrier_median) {
      const bool flip = static_cast<int>(std::floor((s - s_min_) / pitch)) % 2 == 1;
      add_static("street_lamp", lamp, road_.point(s, 0, 0.81), road_.heading(s) + (flip ? kPi : 0.0));
    } else {
      add_static("street_lamp", lamp, road_.point(s, pave + 1.5, -0.05), road_.heading(s));
      add_static("street_lamp", lamp, road_.point(s + 0.5 * pitch, -(pave + 1.5), -0.05), road_.heading(s) + kPi);
    }
  }
}

// Direction signs on two posts beside the ego carriageway.
void Generator::put_up_highway_signs(Rng& r, const HighwayLayout& highway) {
  const int big_sign = cached_mesh("highway_sign", [&] {
    MeshBuilder sb;
    for (double x : {-1.4, 1.4}) sb.cylinder(pal_.galvanised, {x, 0, 0}, {0, 1, 0}, 0.06, 4.0, 8);
    sb.box(pal_.sign_face, {-1.8, 2.2, 0.07}, {1.8, 4.0, 0.09});
    return sb.finish("highway_sign");
  });
  for (double s = s_min_ + r.uniform(20, 150); s < s_max_; s += r.uniform(150, 300) / clutter_density())
    add_static("sign", big_sign, road_.point(s, highway.pave + 2.5, -0.05), road_.heading(s));
}

// Sometimes a sign gantry across the ego carriageway.
void Generator::maybe_add_gantry(Rng& r, const HighwayLayout& highway) {
  if (!r.chance(0.5)) return;
  const double hm = highway.half_median;
  const double s = r.uniform(40, std::max(50.0, s_max_ - 40));
  const double span = highway.pave + 1.5 - (hm + 0.5);
  const int g = add_mesh([&] {
    MeshBuilder gb;
    for (double x : {0.0, span}) gb.box(pal_.galvanised, {x - 0.2, 0, -0.2}, {x + 0.2, 7.6, 0.2});
    for (double y : {6.6, 7.5}) gb.beam(pal_.galvanised, {0, y, 0}, {span, y, 0}, 0.15, 0.15);
    for (double x = 0.5; x < span; x += 1.5) gb.beam(pal_.galvanised, {x, 6.6, 0}, {x + 0.75, 7.5, 0}, 0.08, 0.08);
    for (double x = 1.0; x + 3.5 < span; x += 4.5) gb.box(pal_.sign_face, {x, 5.0, 0.25}, {x + 3.5, 7.4, 0.28});
    return gb.finish("gantry");
  }());
  // The mesh spans local +X, which the road's heading turns to the right across the carriageway.
  add_static("gantry", g, road_.point(s, hm + 0.5, 0), road_.heading(s));
}

// Sometimes an overpass: a concrete deck with parapets on piers beyond the shoulders (and in a wide median).
void Generator::maybe_add_overpass(Rng& r, const HighwayLayout& highway) {
  if (!r.chance(0.4)) return;
  const double hm = highway.half_median, pave = highway.pave;
  const double s = r.uniform(60, std::max(70.0, s_max_ - 30));
  const double half = pave + 12;
  const int ov = add_mesh([&] {
    MeshBuilder ob;
    ob.box(pal_.barrier_concrete, {-half, 5.6, -6}, {half, 6.8, 6});
    for (double z : {-5.9, 5.9}) ob.box(pal_.barrier_concrete, {-half, 6.8, z - 0.1}, {half, 7.8, z + 0.1});
    for (double x : {-(pave + 2.0), pave + 2.0}) ob.box(pal_.barrier_concrete, {x - 0.6, -0.05, -4}, {x + 0.6, 5.6, 4});
    if (!highway.barrier_median && hm > 1.5) ob.box(pal_.barrier_concrete, {-0.6, -0.05, -4}, {0.6, 5.6, 4});
    return ob.finish("overpass");
  }());
  add_static("overpass", ov, road_.point(s, 0, 0), road_.heading(s));
}

// ---- vegetation, a breakdown and the traffic

// Trees and bushes scattered over the verges, short of a noise wall or well beyond an open verge.
void Generator::plant_verges(const HighwayLayout& highway) {
  Rng vr = rng_.fork("vegetation");
  const double pave = highway.pave, clutter = clutter_density();
  for (int side : {1, -1}) {
    const double start = pave + (highway.outer_guardrail ? 1.5 : 1.0);
    const double end = pave + highway.verge_width - (highway.noise_wall ? 0.8 : -20.0);
    for (double s = s_min_ + vr.uniform(0, 10); s < s_max_; s += vr.uniform(6, 20) / clutter) {
      const double lat = vr.uniform(start + 0.5, std::max(start + 1.0, end));
      if (vr.chance(0.5))
        add_static("tree", vr.pick(tree_meshes_), road_.point(s, side * lat, -0.05), vr.uniform(0, 2 * kPi));
      else
        add_static("bush", vr.pick(bush_meshes_), road_.point(s, side * lat, -0.05), vr.uniform(0, 2 * kPi));
    }
  }
}

// Now and then a broken-down car on the far hard shoulder. Its model comes from the scene's root stream,
// which only seeds the forks (they hash its seed, not its state), so the draw shifts nothing else.
void Generator::maybe_add_broken_down_car(Rng& r, const HighwayLayout& highway) {
  if (!r.chance(0.2)) return;
  LanePath p{&road_, -(highway.edge + 0.5 * highway.outer_shoulder), -1, r.uniform(30, std::max(40.0, s_max_ - 20)), 0.0, 0.0};
  place_vehicle(rng_.pick(cars_), p, "parked", -1);
}

void Generator::drive_highway_traffic(const HighwayLayout& highway) {
  Rng tr = rng_.fork("traffic");
  const double density = draw_traffic_density(tr);
  const int lanes = highway.lanes_per_dir;
  json lane_speeds = json::array();
  for (int side = 0; side < 2; ++side)
    for (int i = 0; i < lanes; ++i) {
      // Faster lanes toward the median.
      LaneInfo& l = lanes_[static_cast<std::size_t>(side * lanes + i)];
      const Range vr = R_.vehicle_speed_mps;
      const double frac = lanes > 1 ? 1.0 - static_cast<double>(i) / (lanes - 1) : 0.5;
      l.speed = vr.min + (vr.max - vr.min) * std::clamp(0.35 * frac + 0.65 * tr.uniform() * (0.6 + 0.4 * frac), 0.0, 1.0);
      lane_speeds.push_back(l.speed);
    }
  draws_["lane_speeds_mps"] = lane_speeds;
  fill_lanes(tr, density);
}

}  // namespace r2s2::scenes::procgen
