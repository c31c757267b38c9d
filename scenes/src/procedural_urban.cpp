// Procedural urban scenes, the street itself: a straight street with a cross-section drawn per seed
// (lanes, median, bike lanes, parking, sidewalks, front yards), building rows, sidewalk furniture and an
// optional intersection. Its occupants are placed by procedural_urban_traffic.cpp.
#include <algorithm>
#include <cmath>

#include "procedural_generator.h"

namespace r2s2::scenes::procgen {

// The "layout" stream draws the street, in this order: cross-section, extent, then block by block (front
// yards, buildings, furniture, median planting) and the intersection. Parking, traffic, cyclists and
// pedestrians have streams of their own, so their densities leave the buildings of a seed unchanged.
void Generator::build_urban() {
  Rng r = rng_.fork("layout");
  UrbanLayout street = draw_street_cross_section(r);
  add_street_lanes(street);
  draw_street_extent(r, street);
  lay_street_surface(street);
  for (auto [a, c] : street.blocks) build_block(r, street, a, c);
  if (has_intersection_) build_intersection(r, street);
  Rng pr = rng_.fork("parking");
  fill_parking_lanes(pr, street);
  maybe_add_bus_stop(pr, street);
  drive_street_traffic();
  ride_bike_lanes(street);
  walk_sidewalks(street);
}

// ---- cross-section and extent

UrbanLayout Generator::draw_street_cross_section(Rng& r) {
  UrbanLayout street;
  json u;
  street.lane_width = r.uniform(3.0, 3.5);
  street.lanes_per_dir = r.chance(0.4) ? 1 : 2;
  street.raised_median = r.chance(0.35);
  street.median_width = street.raised_median ? r.uniform(1.5, 4.0) : 0.3;
  street.bike_lane = r.chance(0.45);
  street.parking_right = r.chance(0.85);
  street.parking_left = r.chance(0.75);
  street.parking_width = r.uniform(2.1, 2.5);
  street.bike_width = 1.5;
  kerb_height_ = r.uniform(0.11, 0.16);
  street.sidewalk_width = r.uniform(2.5, 5.0);
  street.setback_right = r.chance(0.5) ? 0.0 : r.uniform(1.0, 4.0);
  street.setback_left = r.chance(0.5) ? 0.0 : r.uniform(1.0, 4.0);
  const double hm = 0.5 * street.median_width, lane_w = street.lane_width;
  const double bike_w = street.bike_width, park_w = street.parking_width;
  const int lanes_per_dir = street.lanes_per_dir;
  street.half_median = hm;
  street.kerb_right = hm + lanes_per_dir * lane_w + (street.bike_lane ? bike_w : 0) + (street.parking_right ? park_w : 0);
  street.kerb_left = hm + lanes_per_dir * lane_w + (street.bike_lane ? bike_w : 0) + (street.parking_left ? park_w : 0);
  u["lane_width"] = lane_w, u["lanes_per_direction"] = lanes_per_dir, u["raised_median"] = street.raised_median;
  u["median_width"] = street.median_width, u["bike_lane"] = street.bike_lane, u["parking_right"] = street.parking_right;
  u["parking_left"] = street.parking_left, u["kerb_height"] = kerb_height_, u["sidewalk_width"] = street.sidewalk_width;
  u["kerb_right"] = street.kerb_right, u["kerb_left"] = street.kerb_left;
  u["setback_right"] = street.setback_right, u["setback_left"] = street.setback_left;
  street.downtown = r.chance(0.5);
  u["downtown"] = street.downtown;
  // Trees in pits at the kerb need a wide sidewalk.
  street.kerb_trees_right = street.sidewalk_width >= 3.5 && r.chance(0.7);
  street.kerb_trees_left = street.sidewalk_width >= 3.5 && r.chance(0.7);
  u["kerb_trees_right"] = street.kerb_trees_right, u["kerb_trees_left"] = street.kerb_trees_left;
  draws_["urban"] = u;
  return street;
}

// Lanes: index 0.. from the centre outward on the right (ego direction), then the left.
void Generator::add_street_lanes(const UrbanLayout& street) {
  const double hm = street.half_median, lane_w = street.lane_width;
  const int lanes_per_dir = street.lanes_per_dir;
  for (int i = 0; i < lanes_per_dir; ++i)
    lanes_.push_back({hm + (i + 0.5) * lane_w, 1, lane_w, i == lanes_per_dir - 1, false, 0});
  for (int i = 0; i < lanes_per_dir; ++i)
    lanes_.push_back({-(hm + (i + 0.5) * lane_w), -1, lane_w, i == lanes_per_dir - 1, false, 0});
  const int ego_lane = lanes_per_dir - 1;  // kerb-side lane
  lanes_[static_cast<std::size_t>(ego_lane)].ego_lane = true;
  ego_lateral_ = lanes_[static_cast<std::size_t>(ego_lane)].lateral;
}

void Generator::draw_street_extent(Rng& r, UrbanLayout& street) {
  // Road extent: behind the ego, and well past the farthest the ego sees at the end of the scene.
  s_min_ = -60;
  s_max_ = ego_speed_ * T_ + 140;
  has_intersection_ = r.chance(0.75);
  street.side_road_width = r.uniform(7, 10);  // drawn even without an intersection: later draws follow it
  intersection_half_ = 0.5 * street.side_road_width + street.sidewalk_width + 0.3;
  intersection_s_ = r.uniform(25, std::max(30.0, ego_speed_ * T_ + 60));
  draws_["intersection"] =
      has_intersection_ ? json{{"s", intersection_s_}, {"side_road_width", street.side_road_width}} : json(nullptr);
  if (has_intersection_) {
    street.blocks = {{s_min_, intersection_s_ - intersection_half_}, {intersection_s_ + intersection_half_, s_max_}};
  } else {
    street.blocks = {{s_min_, s_max_}};
  }
}

// ---- road surface

// Carriageway, lane dashes and bike-lane lines; markings stop short of the intersection.
void Generator::lay_street_surface(const UrbanLayout& street) {
  MeshBuilder& b = road_mesh_;
  const double hm = street.half_median, lane_w = street.lane_width;
  const int lanes_per_dir = street.lanes_per_dir;
  sweep(b, pal_.asphalt, road_, s_min_, s_max_, rect(-street.kerb_left, street.kerb_right, -0.25, 0.0), 10);
  auto dashed = [&](double lat, double on, double off) {
    for (double s = s_min_; s < s_max_ - on; s += on + off) {
      if (has_intersection_ && std::abs(s - intersection_s_) < intersection_half_ + on) continue;
      sweep(b, pal_.road_paint, road_, s, s + on, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
    }
  };
  auto solid = [&](double lat) {
    if (!has_intersection_) {
      sweep(b, pal_.road_paint, road_, s_min_, s_max_, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
      return;
    }
    sweep(b, pal_.road_paint, road_, s_min_, intersection_s_ - intersection_half_, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
    sweep(b, pal_.road_paint, road_, intersection_s_ + intersection_half_, s_max_, rect(lat - 0.06, lat + 0.06, 0.0, 0.004), 10);
  };
  for (int i = 1; i < lanes_per_dir; ++i) {
    dashed(hm + i * lane_w, 3, 6);
    dashed(-(hm + i * lane_w), 3, 6);
  }
  if (street.bike_lane) {
    solid(hm + lanes_per_dir * lane_w);
    solid(-(hm + lanes_per_dir * lane_w));
  }
}

// A raised, planted median between kerbs, or a painted double line.
void Generator::lay_median_strip(const UrbanLayout& street, double a, double c) {
  MeshBuilder& b = road_mesh_;
  const double hm = street.half_median;
  if (street.raised_median) {
    sweep(b, pal_.curb, road_, a, c, rect(-hm, -hm + 0.15, 0.0, kerb_height_), 10);
    sweep(b, pal_.curb, road_, a, c, rect(hm - 0.15, hm, 0.0, kerb_height_), 10);
    sweep(b, pal_.grass, road_, a, c, rect(-hm + 0.15, hm - 0.15, 0.0, kerb_height_ - 0.02), 10);
  } else {
    sweep(b, pal_.road_paint, road_, a, c, rect(-0.16, -0.04, 0.0, 0.004), 10);
    sweep(b, pal_.road_paint, road_, a, c, rect(0.04, 0.16, 0.0, 0.004), 10);
  }
}

// ---- blocks

// One block [a, c] of the main road: median, then each side's kerb, sidewalk, yard, buildings and furniture.
void Generator::build_block(Rng& r, const UrbanLayout& street, double a, double c) {
  // The median stops 2 m short of the intersection for turning traffic.
  lay_median_strip(street, a + (has_intersection_ && a > s_min_ ? 2.0 : 0.0), c - (has_intersection_ && c < s_max_ ? 2.0 : 0.0));
  for (int side : {1, -1}) build_street_side(r, street, side, a, c);
  if (street.raised_median) plant_median(r, a, c);
}

void Generator::build_street_side(Rng& r, const UrbanLayout& street, int side, double a, double c) {
  MeshBuilder& b = road_mesh_;
  const double k = street.kerb(side);
  const double setback = street.setback(side);
  const double walk = street.sidewalk_width;
  const double s0 = side > 0 ? k : -(k + 0.15);
  sweep(b, pal_.curb, road_, a, c, rect(s0, s0 + 0.15, -0.1, kerb_height_), 10);
  const double w0 = side > 0 ? k + 0.15 : -(k + 0.15 + walk);
  sweep(b, pal_.sidewalk, road_, a, c, rect(w0, w0 + walk, -0.1, kerb_height_), 10);
  if (setback > 0.3) build_front_yard(r, street, side, a, c);
  // Buildings behind the sidewalk and front yard; the facade faces the road.
  const double line = k + 0.15 + walk + setback;
  if (side > 0)
    building_row(r, road_.point(a, line, kerb_height_), {0, 0, -1}, c - a, street.downtown);
  else
    building_row(r, road_.point(c, -line, kerb_height_), {0, 0, 1}, c - a, street.downtown);
  sidewalk_furniture(r, street, side, a, c);
}

// Lawn between sidewalk and facades, a low wall, fence or hedge along the sidewalk, and a few bushes.
void Generator::build_front_yard(Rng& r, const UrbanLayout& street, int side, double a, double c) {
  MeshBuilder& b = road_mesh_;
  const double k = street.kerb(side);
  const double setback = street.setback(side);
  const double walk = street.sidewalk_width;
  const double g0 = side > 0 ? k + 0.15 + walk : -(k + 0.15 + walk + setback);
  sweep(b, pal_.grass, road_, a, c, rect(g0, g0 + setback, -0.1, kerb_height_ + 0.02), 10);
  const double line = side * (k + 0.15 + walk + 0.15);
  const double u2 = r.uniform();
  if (u2 < 0.35) {
    sweep(b, r.chance(0.5) ? pal_.wall_brick : pal_.wall_concrete, road_, a + 1, c - 1,
          rect(line - 0.12, line + 0.12, kerb_height_, kerb_height_ + r.uniform(0.5, 1.3)), 10);
  } else if (u2 < 0.65) {
    const double h = r.uniform(0.9, 1.6);
    for (double s = a + 1; s < c - 1; s += 2.5)
      b.beam(pal_.galvanised, road_.point(s, line, kerb_height_), road_.point(s, line, kerb_height_ + h), 0.05, 0.05, {1, 0, 0});
    for (double hh : {0.15, h - 0.1})
      sweep(b, pal_.galvanised, road_, a + 1, c - 1, rect(line - 0.02, line + 0.02, kerb_height_ + hh - 0.03, kerb_height_ + hh), 10);
  } else {
    sweep(b, pal_.leaf, road_, a + 1, c - 1, rect(line - 0.4, line + 0.4, kerb_height_, kerb_height_ + r.uniform(0.8, 1.6)), 10);
  }
  for (double s = a + r.uniform(2, 8); s < c - 2; s += r.uniform(6, 15))
    add_static("bush", r.pick(bush_meshes_), road_.point(s, side * (k + 0.15 + walk + 0.5 * setback + 0.3), kerb_height_),
               r.uniform(0, 2 * kPi));
}

// Trees and shrubs along the centre of a raised median.
void Generator::plant_median(Rng& r, double a, double c) {
  const double pitch = r.uniform(10, 20) / clutter_density();
  for (double s = a + r.uniform(3, 8); s < c - 3; s += pitch) {
    if (r.chance(0.5))
      add_static("tree", r.pick(tree_meshes_), road_.point(s, 0, kerb_height_), r.uniform(0, 2 * kPi));
    else
      add_static("bush", r.pick(bush_meshes_), road_.point(s, 0, kerb_height_), r.uniform(0, 2 * kPi), {0.7, 0.7, 0.7});
  }
}

void Generator::building_row(Rng& rng, V3 start, V3 along, double length, bool downtown) {
  double x = rng.uniform(0, 3);
  int i = 0;
  while (x < length - 6) {
    const double w = std::min(length - x, rng.uniform(8, 28));
    if (w < 6) break;
    BuildingParams bp = draw_building(rng, pal_, w, downtown);
    const std::string name = "building_" + std::to_string(next_id_);
    const int mesh = add_mesh(make_building(rng, pal_, bp, name));
    const double H = bp.ground_floor_height + (bp.floors - 1) * bp.floor_height;
    V3 pos = start + along * x;
    SceneNode n;
    n.name = name;
    n.mesh = mesh;
    n.translation = {pos.x, pos.y, pos.z};
    n.rotation = frame_rotation(along);
    json e = object_extras("building", "static");
    e["size_m"] = {bp.width, H, bp.depth};
    e["floors"] = bp.floors;
    e["curtain_wall"] = bp.curtain_wall;
    n.extras_json = e.dump();
    add_node(std::move(n), true);
    x += w + (rng.chance(0.3) ? rng.uniform(1.0, 5.0) : 0.0);
    ++i;
  }
}

void Generator::sidewalk_furniture(Rng& rng, const UrbanLayout& street, int side, double s0, double s1) {
  // side: +1 right of the road (x > 0 at s = 0), -1 left. Furniture faces the road.
  const double kerb = street.kerb(side);
  const double walk = street.sidewalk_width;
  const double clutter = clutter_density();
  const double y = kerb_height_;
  auto at = [&](double s, double off) { return road_.point(s, side * (kerb + off), y); };
  // Street lamps at the kerb, arms over the road.
  const double lamp_pitch = rng.uniform(25, 40) / clutter;
  for (double s = s0 + rng.uniform(2, lamp_pitch); s < s1 - 2; s += lamp_pitch) {
    const int mesh = cached_mesh("lamp", [&] { return make_street_lamp(rng, pal_, 1.8); });
    add_static("street_lamp", mesh, at(s, 0.5), side > 0 ? 0.0 : kPi);
  }
  // Trees in pits at the kerb when the sidewalk is wide enough.
  if (street.kerb_trees(side)) {
    const double pitch = rng.uniform(8, 16) / clutter;
    for (double s = s0 + rng.uniform(3, pitch); s < s1 - 3; s += pitch * rng.uniform(0.8, 1.2)) {
      const double sc = rng.uniform(0.8, 1.2);
      add_static("tree", rng.pick(tree_meshes_), at(s, 1.2), rng.uniform(0, 2 * kPi), {sc, rng.uniform(0.85, 1.15), sc});
    }
  }
  // Signs, bins, hydrants, bollards, benches.
  const int n_items = static_cast<int>(std::round((s1 - s0) / 12.0 * clutter));
  for (int i = 0; i < n_items; ++i) {
    const double s = rng.uniform(s0 + 1, s1 - 1);
    const double u = rng.uniform();
    if (u < 0.3) {
      const auto shape = static_cast<SignShape>(rng.integer(0, 3));
      const std::string key = "sign" + std::to_string(static_cast<int>(shape));
      const int mesh = cached_mesh(key, [&] { return make_sign(pal_, shape, 0.7, 2.6); });
      // Signs face oncoming traffic of their side: right side faces +Z (toward the ego).
      add_static("sign", mesh, at(s, 0.4), side > 0 ? 0.0 : kPi);
    } else if (u < 0.5) {
      add_static("bin", cached_mesh("bin", [&] { return make_bin(pal_); }), at(s, walk - 0.5), 0);
    } else if (u < 0.6) {
      add_static("hydrant", cached_mesh("hydrant", [&] { return make_hydrant(pal_); }), at(s, 0.6), 0);
    } else if (u < 0.8) {
      const int mesh = cached_mesh("bollard", [&] { return make_bollard(pal_, false); });
      for (int k = 0; k < 3; ++k) add_static("bollard", mesh, at(s + 1.5 * k, 0.35), 0);
    } else if (u < 0.9) {
      // The sitter looks along local -Z: toward the road.
      add_static("bench", cached_mesh("bench", [&] { return make_bench(pal_); }), at(s, walk - 0.6), side > 0 ? -kPi / 2 : kPi / 2);
    } else {
      // Bike rack with a few parked bicycles.
      const int hoops = rng.integer(2, 5);
      const int rack = cached_mesh("rack" + std::to_string(hoops), [&] { return make_bike_rack(pal_, hoops, kBikeRackPitch); });
      // A rail of hoops along the road by the buildings, bicycles parked beside it, out of the walkers' way.
      add_static("bike_rack", rack, at(s, walk - 0.7), -kPi / 2);
      for (int k = 0; k < hoops; ++k) {
        if (!rng.chance(0.7)) continue;
        const CatalogueEntry& b = rng.pick(bicycles_);
        LanePath p{&road_, side * (kerb + walk - 0.3), rng.chance(0.5) ? 1 : -1, s + kBikeRackPitch * k, 0.0, y};
        place_vehicle(b, p, "parked", -1);
      }
    }
  }
}

// ---- intersection

void Generator::build_intersection(Rng& r, const UrbanLayout& street) {
  for (int side : {1, -1}) build_side_road_arm(r, street, side);
  paint_intersection_markings(street);
  put_up_traffic_lights(street);
}

// A side road along +-X from the main road's kerb line: sidewalks, corner squares, buildings, parked cars.
void Generator::build_side_road_arm(Rng& r, const UrbanLayout& street, int side) {
  MeshBuilder& b = road_mesh_;
  const double hw = 0.5 * street.side_road_width;
  const double walk = street.sidewalk_width;
  const double k = street.kerb(side);
  const double arm = 60;
  Centreline arm_cl;
  arm_cl.origin = road_.point(intersection_s_, side * k);
  arm_cl.heading0 = side > 0 ? kPi / 2 : -kPi / 2;
  sweep(b, pal_.asphalt, arm_cl, 0, arm, rect(-hw, hw, -0.25, 0.0), 10);
  for (int e : {1, -1}) {
    const double l0 = e > 0 ? hw : -(hw + 0.15);
    sweep(b, pal_.curb, arm_cl, 0.15 + walk, arm, rect(l0, l0 + 0.15, -0.1, kerb_height_), 10);
    const double w0 = e > 0 ? hw + 0.15 : -(hw + 0.15 + walk);
    sweep(b, pal_.sidewalk, arm_cl, 0.15 + walk, arm, rect(w0, w0 + walk, -0.1, kerb_height_), 10);
    // Corner sidewalk squares join the main sidewalks.
    sweep(b, pal_.sidewalk, arm_cl, 0.0, 0.15 + walk, rect(e > 0 ? hw + 0.15 : -(hw + 0.15 + walk), e > 0 ? hw + 0.15 + walk : -(hw + 0.15), -0.1, kerb_height_), 10);
    // Buildings along the side road, beyond the main road's corner buildings.
    const double start = 0.15 + walk + 24;
    V3 along = {side > 0 ? 1.0 : -1.0, 0, 0};
    const double line = hw + 0.15 + walk;
    // Rows on the right of the arm run outward, rows on its left run back in, so facades face the road.
    V3 dir = e > 0 ? along : along * -1.0;
    V3 row_start = e > 0 ? arm_cl.point(start, e * line, kerb_height_) : arm_cl.point(arm, e * line, kerb_height_);
    building_row(r, row_start, dir, arm - start, street.downtown);
  }
  // Parked cars along the side road arm.
  for (double s = 0.15 + walk + 8; s < arm - 5; s += r.uniform(5.5, 9)) {
    if (!r.chance(0.5)) continue;
    const CatalogueEntry& c = pick_vehicle(r, false, true, false);
    LanePath p{&arm_cl, hw - 1.1, r.chance(0.5) ? 1 : -1, s, 0.0, 0.0};
    place_vehicle(c, p, "parked", -1);
  }
}

// Stop lines and zebra crossings on both approaches.
void Generator::paint_intersection_markings(const UrbanLayout& street) {
  MeshBuilder& b = road_mesh_;
  const double hm = street.half_median, kerb_r = street.kerb_right, kerb_l = street.kerb_left;
  for (int dir : {1, -1}) {
    const double edge = intersection_s_ - dir * intersection_half_;
    const double kerb = dir > 0 ? kerb_r : kerb_l;
    const double lat0 = dir > 0 ? hm : -kerb, lat1 = dir > 0 ? kerb : -hm;
    const double stop = edge - dir * 1.0;
    sweep(b, pal_.road_paint, road_, std::min(stop, stop - dir * 0.4), std::max(stop, stop - dir * 0.4),
          rect(lat0, lat1, 0.0, 0.004), 10);
    for (double lat = -kerb_l + 0.3; lat < kerb_r - 0.5; lat += 1.0) {
      const double z0 = edge + dir * 0.5, z1 = edge + dir * 3.5;
      sweep(b, pal_.road_paint, road_, std::min(z0, z1), std::max(z0, z1), rect(lat, lat + 0.5, 0.0, 0.004), 10);
    }
  }
}

// Mast arms over the approach lanes, pole lights on the far corners (and on a raised median).
void Generator::put_up_traffic_lights(const UrbanLayout& street) {
  const double si = intersection_s_, kerb_r = street.kerb_right, kerb_l = street.kerb_left;
  const int mast = cached_mesh("mast_light", [&] { return make_traffic_light(pal_, 5.0); });
  const int pole = cached_mesh("pole_light", [&] { return make_traffic_light(pal_, 0.0); });
  add_static("traffic_light", mast, road_.point(si - intersection_half_ + 1.0, kerb_r + 0.5, kerb_height_), 0.0);
  add_static("traffic_light", mast, road_.point(si + intersection_half_ - 1.0, -(kerb_l + 0.5), kerb_height_), kPi);
  add_static("traffic_light", pole, road_.point(si + intersection_half_ - 1.0, kerb_r + 0.5, kerb_height_), 0.0);
  add_static("traffic_light", pole, road_.point(si - intersection_half_ + 1.0, -(kerb_l + 0.5), kerb_height_), kPi);
  if (street.raised_median)
    add_static("traffic_light", pole, road_.point(si - intersection_half_ - 2.0, 0, kerb_height_), 0.0);
}

}  // namespace r2s2::scenes::procgen
