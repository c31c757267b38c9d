// Procedural urban scenes, the street's occupants: parked vehicles and construction zones, a bus stop
// (drawn from the parking stream), lane traffic, cyclists in the bike lanes and pedestrians on the
// sidewalks. Each group has its own Rng stream, so its density leaves the street layout of a seed unchanged.
#include <algorithm>
#include <cmath>

#include "procedural_generator.h"

namespace r2s2::scenes::procgen {

// ---- parking

// Parking lanes: parked vehicles by occupancy, a construction zone now and then.
void Generator::fill_parking_lanes(Rng& pr, const UrbanLayout& street) {
  const double occupancy = draw(pr, R_.parking_occupancy);
  draws_["parking_occupancy"] = occupancy;
  for (int side : {1, -1}) {
    if (!street.parking(side)) continue;
    for (auto [a, c] : street.blocks) fill_parking_block(pr, street, side, a, c, occupancy);
  }
}

void Generator::fill_parking_block(Rng& pr, const UrbanLayout& street, int side, double a, double c, double occupancy) {
  const double lat = side * (street.kerb(side) - 0.5 * street.parking_width);
  const int dir = side;  // parked with the traffic of that side
  double s = a + pr.uniform(1, 4);
  bool construction_done = false;
  while (s < c - 6) {
    const CatalogueEntry& e = pick_vehicle(pr, false, true, false);
    const double len = e.model.length;
    if (!construction_done && pr.chance(0.02 * clutter_density())) {
      construction_done = true;
      s = place_construction_zone(s, c, lat);
      continue;
    }
    if (pr.chance(occupancy)) {
      LanePath p{&road_, lat + side * pr.uniform(-0.15, 0.1), dir, s + 0.5 * len, 0.0, 0.0};
      place_vehicle(e, p, "parked", -1);
    }
    s += len + pr.uniform(0.8, 2.5);
  }
}

// Concrete barriers along the parking lane from s, up to four segments; returns the s past the last one.
double Generator::place_construction_zone(double s, double c, double lat) {
  for (int i = 0; i < 4 && s < c - 4; ++i) {
    const int seg = cached_mesh("jersey", [&] {
      MeshBuilder jb;
      jb.prism_x(pal_.barrier_concrete, {{-1.5, 0}, {1.5, 0}, {1.5, 0.08}, {1.5, 0.8}, {-1.5, 0.8}, {-1.5, 0.08}},
                 -0.15, 0.15);
      jb.prism_x(pal_.barrier_concrete, {{-1.5, 0}, {1.5, 0}, {1.5, 0.08}, {-1.5, 0.08}}, -0.3, 0.3);
      return jb.finish("barrier_segment");
    });
    add_static("barrier", seg, road_.point(s + 1.5, lat, 0.0), 0.0);
    s += 3.05;
  }
  return s;
}

// A bus stop on the right, clear of the intersection.
void Generator::maybe_add_bus_stop(Rng& pr, const UrbanLayout& street) {
  if (!pr.chance(0.5)) return;
  const double s = pr.uniform(20, std::max(25.0, s_max_ - 30));
  const bool clear = !has_intersection_ || std::abs(s - intersection_s_) > intersection_half_ + 4;
  if (!clear) return;
  add_static("bus_shelter", cached_mesh("shelter", [&] { return make_bus_shelter(pal_); }),
             road_.point(s, street.kerb_right + 0.15 + street.sidewalk_width - 1.0, kerb_height_), -kPi / 2);
  add_static("sign", cached_mesh("sign3", [&] { return make_sign(pal_, SignShape::Circle, 0.6, 2.8); }),
             road_.point(s - 3, street.kerb_right + 0.5, kerb_height_), 0.0);
}

// ---- traffic, cyclists, pedestrians

void Generator::drive_street_traffic() {
  Rng tr = rng_.fork("traffic");
  const double density = draw_traffic_density(tr);
  json lane_speeds = json::array();
  for (std::size_t i = 0; i < lanes_.size(); ++i) {
    lanes_[i].speed = draw(tr, R_.vehicle_speed_mps);
    lane_speeds.push_back(lanes_[i].speed);
  }
  draws_["lane_speeds_mps"] = lane_speeds;
  fill_lanes(tr, density);
}

// Cyclists in the bike lanes. The density is drawn and recorded even without bike lanes.
void Generator::ride_bike_lanes(const UrbanLayout& street) {
  Rng cr = rng_.fork("cyclists");
  const double cyc = draw(cr, R_.cyclist_density_per_100m);
  draws_["cyclist_density_per_100m"] = cyc;
  if (!street.bike_lane) return;
  for (int side : {1, -1}) {
    const double lat = side * (street.half_median + street.lanes_per_dir * street.lane_width + 0.5 * street.bike_width);
    const double v = draw(cr, R_.cyclist_speed_mps);
    const int n = static_cast<int>(std::round(0.5 * cyc * (s_max_ - s_min_) / 100.0));
    // One speed per bike lane keeps the riders from running into each other.
    std::vector<double> starts;
    for (int i = 0; i < n; ++i) starts.push_back(cr.uniform(s_min_ + v * T_, s_max_ - v * T_));
    std::sort(starts.begin(), starts.end());
    double last = -1e9;
    for (double s0 : starts) {
      if (s0 - last < 4) continue;
      last = s0;
      LanePath p{&road_, lat, side, s0, v * cr.uniform(0.97, 1.0), 0.0};
      place_vehicle(cr.pick(cyclists_), p, "moving", -1);
    }
  }
}

// Pedestrians on the sidewalks, within a block for the whole scene.
void Generator::walk_sidewalks(const UrbanLayout& street) {
  Rng ped = rng_.fork("pedestrians");
  const double pd = opt_.pedestrian_density_per_100m ? *opt_.pedestrian_density_per_100m : draw(ped, R_.pedestrian_density_per_100m);
  draws_["pedestrian_density_per_100m"] = pd;
  for (auto [a, c] : street.blocks)
    for (int side : {1, -1}) {
      const double k = street.kerb(side);
      const int n = static_cast<int>(std::round(pd * (c - a) / 100.0));
      // Walkers of one side share their offsets in two files (one per direction) to avoid collisions.
      for (int i = 0; i < n; ++i) {
        const int dir = ped.chance(0.5) ? 1 : -1;
        double v = draw(ped, R_.pedestrian_speed_mps);
        const double u2 = ped.uniform();
        if (u2 < 0.12) v = 0;
        else if (u2 < 0.2) v = ped.uniform(2.5, 3.5);
        const double travel = v * T_;
        if (c - a < travel + 4) continue;
        const double s_start = dir > 0 ? ped.uniform(a + 1, c - 1 - travel) : ped.uniform(a + 1 + travel, c - 1);
        // The walkers' corridor (offsets from the kerb line) stays clear of the kerb-side poles and trees
        // and of the benches, bins and racks by the buildings: one file per direction.
        const double c0 = street.kerb_trees(side) ? 1.6 : 0.9, c1 = std::max(c0 + 0.3, street.sidewalk_width - 0.95);
        const double file = c1 - c0 < 0.6 ? 0.5 : (dir > 0 ? 0.25 : 0.75);
        const double off = c0 + (c1 - c0) * (file + ped.uniform(-0.1, 0.1));
        LanePath p{&road_, side * (k + off), dir, s_start, v, kerb_height_};
        const double h = ped.chance(0.1) ? ped.uniform(1.1, 1.45) : ped.uniform(1.55, 1.95);
        place_person(p, h, v > 0 ? "moving" : "static");
      }
    }
}

}  // namespace r2s2::scenes::procgen
