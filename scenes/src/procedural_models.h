#pragma once
// Private to the procedural scene generator: radar-scale models of vehicles, people, street furniture,
// vegetation and buildings, built from convex parts. Local frames: metres, +Y up, forward along -Z, origin
// on the ground under the object's centre (buildings: see make_building).
#include <string>
#include <vector>

#include "procedural_geometry.h"

namespace r2s2::scenes::procgen {

// Material indices into the scene's material list.
struct Palette {
  int asphalt = -1, asphalt_patch = -1, road_paint = -1, curb = -1, sidewalk = -1, soil = -1, grass = -1;
  std::vector<int> facade;  // concrete and brick variants
  int facade_metal = -1, window_glass = -1, window_frame = -1, roof = -1;
  int pole_metal = -1, galvanised = -1, sign_face = -1, barrier_concrete = -1, wall_concrete = -1, wall_brick = -1;
  std::vector<int> car_paint;
  int vehicle_glass = -1, tyre = -1, rim = -1, bumper = -1, lamp_glass = -1, tail_light = -1, plate = -1, chassis = -1;
  int human = -1, helmet = -1, leaf = -1, bark = -1, wood = -1, bin_plastic = -1, shelter_glass = -1;
};

struct VehicleModel {
  std::string cls;           // car, van, truck, bus, motorbike, bicycle
  SceneMesh body;            // everything that moves rigidly with the vehicle
  SceneMesh wheel;           // one wheel, axle along X, centred on the origin
  std::vector<V3> wheels;    // wheel centres in the body frame
  std::vector<double> wheel_width_scale;  // per wheel: X scale of the wheel node (twin tyres = 2)
  double wheel_radius = 0.3;
  double length = 4.0, width = 1.8, height = 1.5;
};

struct HumanModel {
  SceneMesh body;  // torso, pelvis, neck and head
  SceneMesh leg;   // hangs down from its hip pivot (origin), along -Y
  SceneMesh arm;   // hangs down from its shoulder pivot
  V3 hip_left, hip_right, shoulder_left, shoulder_right;  // pivots in the body frame
  double height = 1.75;
};

enum class CarStyle { Sedan, Hatchback, Suv };

VehicleModel make_car(Rng& rng, const Palette& pal, CarStyle style, int paint);
VehicleModel make_van(Rng& rng, const Palette& pal, int paint);
VehicleModel make_truck(Rng& rng, const Palette& pal, int paint, bool semi_trailer);
VehicleModel make_bus(Rng& rng, const Palette& pal, int paint);
VehicleModel make_motorbike(Rng& rng, const Palette& pal, int paint, bool with_rider);
VehicleModel make_bicycle(Rng& rng, const Palette& pal, int paint, bool with_rider);
HumanModel make_human(const Palette& pal);

SceneMesh make_tree(Rng& rng, const Palette& pal, const std::string& name);
SceneMesh make_bush(Rng& rng, const Palette& pal, const std::string& name);
SceneMesh make_street_lamp(Rng& rng, const Palette& pal, double arm_length);  // arm reaches toward -X
SceneMesh make_traffic_light(const Palette& pal, double mast_arm);  // heads face +Z; arm reaches toward -X
enum class SignShape { Rectangle, Octagon, Triangle, Circle };
SceneMesh make_sign(const Palette& pal, SignShape shape, double size, double height);  // face toward +Z
SceneMesh make_bollard(const Palette& pal, bool concrete);
SceneMesh make_bin(const Palette& pal);
SceneMesh make_hydrant(const Palette& pal);
SceneMesh make_bench(const Palette& pal);
SceneMesh make_bus_shelter(const Palette& pal);       // open side toward +Z... the street; 3 m x 1.5 m
SceneMesh make_bike_rack(const Palette& pal, int hoops, double pitch);  // hoops in a row along X, `pitch` apart
SceneMesh make_guardrail_post(const Palette& pal);
SceneMesh make_delineator(const Palette& pal);

struct BuildingParams {
  double width = 15, depth = 12;   // m, facade length (local +X) and depth (local +Z)
  int floors = 4;
  double floor_height = 3.2, ground_floor_height = 4.0;  // m
  double bay = 3.0;                // m, window pitch along the facade
  double window_ratio = 0.55;      // window width / bay
  double window_height = 1.5;      // m
  double sill = 0.9;               // m, sill height above the floor
  double recess = 0.15;            // m, glass set back from the wall face
  bool curtain_wall = false;       // glass facade with metal mullions instead of punched windows
  bool shop_front = false;         // ground floor with large glass shop windows
  bool balconies = false;
  int facade_material = -1;
};
// The street facade is the plane z = 0, facing -Z; the footprint is x in [0, width], z in [0, depth].
SceneMesh make_building(Rng& rng, const Palette& pal, const BuildingParams& p, const std::string& name);
BuildingParams draw_building(Rng& rng, const Palette& pal, double width, bool downtown);

}  // namespace r2s2::scenes::procgen
