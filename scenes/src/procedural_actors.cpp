// Procedural scenes: the vehicle catalogue, vehicles and people on lane paths (with wheel and limb
// animation), traffic streams that never close on the vehicle ahead, and the ego radar.
#include <algorithm>
#include <cmath>

#include "procedural_generator.h"
#include "r2s2/core/error.h"

namespace r2s2::scenes::procgen {

// ---- animation

void Generator::key_times(const LanePath& p, std::vector<double>& times) const {
  times.clear();
  if (std::abs(p.cl->curvature) < 1e-12 || p.speed == 0) {
    times = {0.0, T_};
    return;
  }
  const int n = std::max(1, static_cast<int>(std::ceil(T_ / opt_.key_interval_s)));
  for (int i = 0; i <= n; ++i) times.push_back(T_ * i / n);
}

void Generator::spin_wheel(int node, double omega) {
  // Keys every 120 degrees of rotation: LINEAR slerp takes the short arc, so steps must stay under 180.
  const double step = 2.0 * kPi / 3.0;
  const double dt = step / omega;
  AnimationTrack t;
  t.node = node;
  t.path = AnimationPath::Rotation;
  const int n = static_cast<int>(std::ceil(T_ / dt));
  for (int i = 0; i <= n; ++i) {
    const double time = std::min(T_, i * dt);
    if (!t.times.empty() && static_cast<float>(time) <= static_cast<float>(t.times.back())) continue;
    t.times.push_back(time);
    // Rolling forward (local -Z) turns the wheel negatively about +X.
    Quatd q = axis_angle({1, 0, 0}, -omega * time);
    t.values.insert(t.values.end(), q.begin(), q.end());
  }
  anim_.tracks.push_back(std::move(t));
}

void Generator::swing_limb(int node, double freq, double amplitude, double phase) {
  AnimationTrack t;
  t.node = node;
  t.path = AnimationPath::Rotation;
  const int per_cycle = 8;
  const int n = std::max(2, static_cast<int>(std::ceil(T_ * freq * per_cycle)));
  for (int i = 0; i <= n; ++i) {
    const double time = T_ * i / n;
    Quatd q = axis_angle({1, 0, 0}, amplitude * std::sin(2 * kPi * freq * time + phase));
    t.times.push_back(time);
    t.values.insert(t.values.end(), q.begin(), q.end());
  }
  anim_.tracks.push_back(std::move(t));
}

void add_path_tracks(SceneAnimation& anim, int node, const LanePath& p, const std::vector<double>& times, bool rotate,
                     const Quatd* local) {
  AnimationTrack tr, rot;
  tr.node = rot.node = node;
  tr.path = AnimationPath::Translation;
  rot.path = AnimationPath::Rotation;
  tr.times = rot.times = times;
  for (double t : times) {
    V3 x = p.position(t);
    tr.values.insert(tr.values.end(), {x.x, x.y, x.z});
    const Quatd heading = heading_quat(p.heading(t));
    const Quatd q = local ? quat_multiply(heading, *local) : heading;
    rot.values.insert(rot.values.end(), q.begin(), q.end());
  }
  anim.tracks.push_back(std::move(tr));
  if (rotate) anim.tracks.push_back(std::move(rot));
}

// ---- vehicles and people

int Generator::place_vehicle(const CatalogueEntry& v, const LanePath& p, const std::string& role, int lane_index) {
  const bool moving = role == "moving";
  SceneNode n;
  n.name = v.model.cls + "_" + std::to_string(next_id_);
  n.mesh = v.body_mesh;
  V3 x0 = p.position(0);
  n.translation = {x0.x, x0.y, x0.z};
  n.rotation = heading_quat(p.heading(0));
  json e = object_extras(v.model.cls, role);
  e["size_m"] = {v.model.width, v.model.height, v.model.length};
  e["speed_mps"] = moving ? p.speed : 0.0;
  e["wheel_radius_m"] = v.model.wheel_radius;
  if (lane_index >= 0) e["lane"] = lane_index;
  n.extras_json = e.dump();
  const int node = add_node(std::move(n), true);
  for (std::size_t i = 0; i < v.model.wheels.size(); ++i) {
    SceneNode w;
    w.name = scene_.nodes[static_cast<std::size_t>(node)].name + "_wheel" + std::to_string(i);
    w.mesh = v.wheel_mesh;
    w.translation = {v.model.wheels[i].x, v.model.wheels[i].y, v.model.wheels[i].z};
    w.scale = {v.model.wheel_width_scale[i], 1, 1};
    const int wi = add_node(std::move(w), false);
    scene_.nodes[static_cast<std::size_t>(node)].children.push_back(wi);
    if (moving && opt_.wheel_spin && p.speed > 0) spin_wheel(wi, p.speed / v.model.wheel_radius);
  }
  if (moving && p.speed > 0) {
    std::vector<double> times;
    key_times(p, times);
    add_path_tracks(anim_, node, p, times, std::abs(p.cl->curvature) > 1e-12);
    ++moving_;
  } else if (role == "parked") {
    ++parked_;
  }
  return node;
}

int Generator::place_person(const LanePath& p, double height, const std::string& role) {
  const bool moving = role == "moving" && p.speed > 0;
  const double scale = height / 1.75;
  SceneNode n;
  n.name = "pedestrian_" + std::to_string(next_id_);
  n.mesh = human_body_;
  V3 x0 = p.position(0);
  n.translation = {x0.x, x0.y, x0.z};
  n.rotation = heading_quat(p.heading(0));
  n.scale = {scale, scale, scale};
  json e = object_extras("pedestrian", moving ? "moving" : "static");
  e["size_m"] = {0.5 * scale, height, 0.35 * scale};
  e["speed_mps"] = moving ? p.speed : 0.0;
  n.extras_json = e.dump();
  const int node = add_node(std::move(n), true);
  const double stride = height * std::clamp(0.8 + 0.25 * (p.speed - 1.4), 0.7, 1.3);  // m per gait cycle
  const double freq = p.speed / stride;
  const double amp = (p.speed > 2.2 ? 35.0 : 25.0) * kPi / 180.0;
  const double phase = rng_.fork("gait/" + std::to_string(node)).uniform(0, 2 * kPi);
  struct Limb {
    V3 pivot;
    int mesh;
    double amp;
    double phase;
  };
  const Limb limbs[] = {{human_.hip_left, human_leg_, amp, phase},
                        {human_.hip_right, human_leg_, amp, phase + kPi},
                        {human_.shoulder_left, human_arm_, 0.7 * amp, phase + kPi},
                        {human_.shoulder_right, human_arm_, 0.7 * amp, phase}};
  const char* names[] = {"_leg_l", "_leg_r", "_arm_l", "_arm_r"};
  for (int i = 0; i < 4; ++i) {
    SceneNode l;
    l.name = scene_.nodes[static_cast<std::size_t>(node)].name + names[i];
    l.mesh = limbs[i].mesh;
    l.translation = {limbs[i].pivot.x, limbs[i].pivot.y, limbs[i].pivot.z};
    const int li = add_node(std::move(l), false);
    scene_.nodes[static_cast<std::size_t>(node)].children.push_back(li);
    if (moving && opt_.limb_motion) swing_limb(li, freq, limbs[i].amp, limbs[i].phase);
  }
  if (moving) {
    std::vector<double> times;
    key_times(p, times);
    add_path_tracks(anim_, node, p, times, std::abs(p.cl->curvature) > 1e-12);
    ++moving_;
  }
  return node;
}

// ---- catalogue

void Generator::build_catalogue(Rng& rng) {
  auto add = [&](VehicleModel m, std::vector<CatalogueEntry>& list) {
    const std::string suffix = "_" + std::to_string(list.size());
    m.body.name += suffix;
    m.wheel.name += suffix;
    CatalogueEntry e;
    e.body_mesh = add_mesh(m.body);
    e.wheel_mesh = add_mesh(m.wheel);
    e.model = std::move(m);
    list.push_back(std::move(e));
  };
  const bool hw = opt_.kind == SceneKind::Highway;
  auto paint = [&]() { return rng.pick(pal_.car_paint); };
  for (int i = 0; i < 6; ++i)
    add(make_car(rng, pal_, i % 3 == 0 ? CarStyle::Sedan : (i % 3 == 1 ? CarStyle::Hatchback : CarStyle::Suv), paint()), cars_);
  for (int i = 0; i < 2; ++i) add(make_van(rng, pal_, paint()), vans_);
  for (int i = 0; i < 2; ++i) add(make_truck(rng, pal_, paint(), false), trucks_);
  if (hw) add(make_truck(rng, pal_, paint(), true), semis_);
  add(make_bus(rng, pal_, paint()), buses_);
  for (int i = 0; i < 2; ++i) add(make_motorbike(rng, pal_, paint(), true), motorbikes_);
  if (!hw) {
    add(make_motorbike(rng, pal_, paint(), false), motorbikes_);  // parked: index 2
    for (int i = 0; i < 2; ++i) add(make_bicycle(rng, pal_, paint(), false), bicycles_);
    for (int i = 0; i < 2; ++i) add(make_bicycle(rng, pal_, paint(), true), cyclists_);
    human_ = make_human(pal_);
    human_body_ = add_mesh(human_.body);
    human_leg_ = add_mesh(human_.leg);
    human_arm_ = add_mesh(human_.arm);
  }
  for (int i = 0; i < 4; ++i) tree_meshes_.push_back(add_mesh(make_tree(rng, pal_, "tree_" + std::to_string(i))));
  for (int i = 0; i < 3; ++i) bush_meshes_.push_back(add_mesh(make_bush(rng, pal_, "bush_" + std::to_string(i))));
}

// Vehicle mix by class (cumulative shares); heavy vehicles keep to the kerb-side lane.
const CatalogueEntry& Generator::pick_vehicle(Rng& rng, bool moving, bool rightmost, bool highway) {
  const double u = rng.uniform();
  const auto& bike = motorbikes_[static_cast<std::size_t>(rng.integer(0, 1))];
  if (highway) {
    if (rightmost) {
      if (u < 0.12) return rng.pick(semis_);
      if (u < 0.24) return rng.pick(trucks_);
      if (u < 0.27) return rng.pick(buses_);
      if (u < 0.29) return bike;
      if (u < 0.40) return rng.pick(vans_);
      return rng.pick(cars_);
    }
    if (u < 0.04) return rng.pick(trucks_);
    if (u < 0.05) return rng.pick(buses_);
    if (u < 0.08) return bike;
    if (u < 0.18) return rng.pick(vans_);
    return rng.pick(cars_);
  }
  if (!moving) {
    if (u < 0.12) return rng.pick(vans_);
    if (u < 0.14) return rng.pick(trucks_);
    if (u < 0.18) return motorbikes_.back();
    return rng.pick(cars_);
  }
  if (rightmost) {
    if (u < 0.06) return rng.pick(buses_);
    if (u < 0.11) return rng.pick(trucks_);
    if (u < 0.16) return bike;
    if (u < 0.28) return rng.pick(vans_);
    return rng.pick(cars_);
  }
  if (u < 0.02) return rng.pick(trucks_);
  if (u < 0.08) return bike;
  if (u < 0.20) return rng.pick(vans_);
  return rng.pick(cars_);
}

// ---- traffic

// Fills one lane with a traffic stream: spacing from the density, speeds around the lane speed, then
// followers are slowed so that no one closes on the vehicle ahead within the scene.
void Generator::fill_lane(Rng& rng, const LaneInfo& lane, int lane_index, double density) {
  const bool hw = opt_.kind == SceneKind::Highway;
  struct Car {
    const CatalogueEntry* e;
    double s;  // centre at t = 0
    double v;
    bool ego;
  };
  std::vector<Car> cars;
  const double v_max = lane.speed * 1.1 + 1;
  const double lo = s_min_ - v_max * T_ - 20, hi = s_max_ + v_max * T_ + 20;
  const double mean_spacing = 1000.0 / std::max(density, 1e-3);
  const bool stopped_lane = lane.ego_lane && ego_stationary_;
  double front = (stopped_lane ? s_min_ : lo) + rng.uniform(0, stopped_lane ? 3.0 : mean_spacing);
  // A stopped ego lane is a queue up to the intersection stop line (or a short way past the ego).
  const double end = stopped_lane ? (has_intersection_ ? intersection_s_ - intersection_half_ - 1.5 : rng.uniform(15, 60)) : hi;
  while (true) {
    const CatalogueEntry& e = pick_vehicle(rng, true, lane.rightmost, hw);
    if (front + e.model.length > end) break;
    double v = lane.speed * rng.uniform(0.9, 1.1);
    if (e.model.cls == "bus") v = std::min(v, hw ? 26.0 : 11.0);
    if (e.model.cls == "truck") v = std::min(v, hw ? 25.0 : 12.0);
    cars.push_back({&e, front + 0.5 * e.model.length, stopped_lane ? 0.0 : v, false});
    const double min_gap = stopped_lane ? rng.uniform(1.5, 3.5) : 2.0 + 0.9 * lane.speed;
    const double gap = stopped_lane ? min_gap : min_gap + mean_spacing * (-std::log(std::max(1e-9, 1.0 - rng.uniform())));
    front += e.model.length + gap;
  }
  // Travel order: leaders first.
  std::sort(cars.begin(), cars.end(), [&](const Car& a, const Car& b) { return a.s * lane.dir > b.s * lane.dir; });
  if (lane.ego_lane) {
    // Clear a slot around the ego (s = 0), keep it as a fixed-speed member of the lane.
    const double ego_half = 0.5 * kEgoLength, clear = stopped_lane ? 2.0 : 4.0 + 0.9 * ego_speed_;
    cars.erase(std::remove_if(cars.begin(), cars.end(),
                              [&](const Car& c) {
                                return std::abs(c.s) < ego_half + 0.5 * c.e->model.length + clear;
                              }),
               cars.end());
    for (auto& c : cars)
      if (c.s * lane.dir > 0 && !stopped_lane) c.v = std::max(c.v, ego_speed_ * rng.uniform(1.0, 1.12));
    Car ego{nullptr, 0.0, ego_speed_, true};
    auto pos = std::find_if(cars.begin(), cars.end(), [&](const Car& c) { return c.s * lane.dir < 0; });
    cars.insert(pos, ego);
  }
  const double stretch = road_.lane_stretch(lane.lateral);
  for (std::size_t i = 1; i < cars.size(); ++i) {
    Car& f = cars[i];
    const Car& l = cars[i - 1];
    if (f.ego) continue;
    const double lf = f.e->model.length, ll = l.ego ? kEgoLength : l.e->model.length;
    const double gap0 = std::abs(l.s - f.s) * stretch - 0.5 * (lf + ll);
    const double slack = (gap0 - 2.0) / T_;
    f.v = std::max(0.0, std::min(f.v, l.v + slack));
  }
  for (const auto& c : cars) {
    if (c.ego) continue;
    LanePath p{&road_, lane.lateral, lane.dir, c.s, c.v, 0.0};
    // Keep only vehicles that are on the modelled road at some time of the scene.
    const double sa = p.s_at(0), sb = p.s_at(T_);
    if (std::max(sa, sb) < s_min_ || std::min(sa, sb) > s_max_) continue;
    place_vehicle(*c.e, p, c.v > 0 ? "moving" : "stopped", lane_index);
  }
}

// The first draw of the "traffic" stream, shared by both layouts; the caller's option overrides it.
double Generator::draw_traffic_density(Rng& tr) {
  const double density = opt_.traffic_density_per_km ? *opt_.traffic_density_per_km : draw(tr, R_.traffic_density_per_km);
  draws_["traffic_density_per_km"] = density;
  return density;
}

void Generator::fill_lanes(Rng& tr, double density) {
  for (std::size_t i = 0; i < lanes_.size(); ++i) fill_lane(tr, lanes_[i], static_cast<int>(i), density);
}

// ---- the ego

void Generator::place_ego() {
  Rng r = rng_.fork("ego/mount");
  radar_height_ = opt_.radar_height_m ? *opt_.radar_height_m : draw(r, R_.radar_height_m);
  radar_pitch_deg_ = opt_.radar_pitch_deg ? *opt_.radar_pitch_deg : draw(r, R_.radar_pitch_deg);
  radar_yaw_deg_ = draw(r, R_.radar_yaw_deg);
  if (!(radar_height_ > 0)) throw Error("scene: radar height must be positive");
  LanePath p{&road_, ego_lateral_, 1, 0.0, ego_speed_, radar_height_};
  const bool curved = std::abs(road_.curvature) > 1e-12 && ego_speed_ > 0;
  const Quatd mount = quat_multiply(axis_angle({0, 1, 0}, -radar_yaw_deg_ * kPi / 180),
                                    axis_angle({1, 0, 0}, radar_pitch_deg_ * kPi / 180));
  auto add_sensor = [&](const std::string& name, double height, const Quatd& local, int camera, const json& extras) {
    LanePath q = p;
    q.y = height;
    SceneNode n;
    n.name = name;
    n.camera = camera;
    V3 x0 = q.position(0);
    n.translation = {x0.x, x0.y, x0.z};
    n.rotation = quat_multiply(heading_quat(q.heading(0)), local);
    n.extras_json = extras.dump();
    const int node = add_node(std::move(n), true);
    if (ego_speed_ > 0) {
      std::vector<double> times;
      key_times(q, times);
      add_path_tracks(anim_, node, q, times, curved, &local);
    }
  };
  // The ego occupies a car-sized slot of its lane around the radar (lane -1: on the shoulder).
  int ego_lane = -1;
  for (std::size_t i = 0; i < lanes_.size(); ++i)
    if (lanes_[i].ego_lane) ego_lane = static_cast<int>(i);
  json radar = {{"sensor", "radar"}, {"role", ego_speed_ > 0 ? "moving" : "static"}, {"speed_mps", ego_speed_},
                {"height_m", radar_height_}, {"pitch_deg", radar_pitch_deg_}, {"yaw_deg", radar_yaw_deg_},
                {"lane", ego_lane}, {"size_m", {1.9, 1.5, kEgoLength}}};
  add_sensor("radar", radar_height_, mount, -1, radar);
  if (opt_.camera) {
    SceneCamera cam;
    cam.name = "camera";
    cam.yfov_rad = 50.0 * kPi / 180.0;
    cam.aspect_ratio = 16.0 / 9.0;
    cam.znear_m = 0.1;
    cam.zfar_m = 500.0;
    scene_.cameras.push_back(cam);
    json c = {{"sensor", "camera"}, {"role", ego_speed_ > 0 ? "moving" : "static"}, {"speed_mps", ego_speed_}, {"height_m", 1.4}};
    add_sensor("camera", 1.4, axis_angle({1, 0, 0}, -2.0 * kPi / 180), 0, c);
  }
}

}  // namespace r2s2::scenes::procgen
