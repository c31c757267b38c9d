// `r2s2 sim` (simulator.h): frames of one scene traced, synthesised and written as a resumable,
// shardable dataset part.
#include "r2s2/sim/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <utility>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include "camera_output.h"
#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/sim/synthesis.h"
#include "r2s2/sim/trace.h"
#include "scene_impl.h"

namespace r2s2::sim {

using r2s2::detail::json;

namespace {

constexpr double kDefaultFrameRate_hz = 10.0;  // when neither the job nor the radar gives one

enum SeedPurpose : std::uint64_t { kTraceSeed = 11, kDeviceSeed = 12 };

json vec(const Vec3& v) { return json::array({v[0], v[1], v[2]}); }
json quat(const std::array<double, 4>& q) { return json::array({q[0], q[1], q[2], q[3]}); }

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot3(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Quaternion product a * b (x, y, z, w).
std::array<double, 4> qmul(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  return {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1], a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
          a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3], a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
}

std::string labels_json(const Scene& scene, const RadarConfig& radar, int index, double t, const std::vector<Path>& paths,
                        const std::string& radar_node) {
  const Pose ego = scene.radar_pose(t);
  json j;
  j["frame"] = index;
  j["time_s"] = t;
  j["scene"] = scene.name();
  j["ego"] = {{"node", radar_node},
              {"position_m", vec(ego.position_m)},
              {"rotation_xyzw", quat(ego.rotation_xyzw)},
              {"velocity_mps", vec(ego.velocity_mps)},
              {"angular_velocity_radps", vec(ego.angular_velocity_radps)}};
  std::vector<int> scatterers(scene.objects().size() + 1, 0);
  for (const Path& p : paths)
    if (p.object_id > 0 && p.object_id < static_cast<int>(scatterers.size())) scatterers[p.object_id]++;
  const std::array<double, 4> ego_inv = {-ego.rotation_xyzw[0], -ego.rotation_xyzw[1], -ego.rotation_xyzw[2], ego.rotation_xyzw[3]};
  const double half_az = 0.5 * radar.antenna.azimuth_fov_deg, half_el = 0.5 * radar.antenna.elevation_fov_deg;
  json objects = json::array();
  for (const ObjectState& st : scene.object_states(t)) {
    const SceneObject& o = scene.objects()[static_cast<std::size_t>(st.id - 1)];
    const Vec3 rel = ego.to_local(sub(st.centre_m, ego.position_m));
    const Vec3 rel_v_world = sub(st.velocity_mps, ego.velocity_mps);
    const Vec3 rel_v = ego.to_local(rel_v_world);
    const double range = std::sqrt(dot3(rel, rel));
    const double az = std::atan2(rel[0], -rel[2]) * 180 / kPi;
    const double el = range > 0 ? std::asin(std::max(-1.0, std::min(1.0, rel[1] / range))) * 180 / kPi : 0.0;
    const double radial = range > 0 ? dot3(rel, rel_v) / range : 0.0;
    json oj;
    oj["id"] = st.id;
    oj["name"] = o.name;
    oj["class"] = o.object_class;
    oj["moving"] = o.moving;
    oj["position_m"] = vec(st.centre_m);
    oj["velocity_mps"] = vec(st.velocity_mps);
    oj["box"] = {{"centre_m", vec(st.centre_m)}, {"size_m", vec(st.size_m)}, {"rotation_xyzw", quat(st.rotation_xyzw)}};
    oj["radar"] = {{"position_m", vec(rel)},
                   {"velocity_mps", vec(rel_v)},
                   {"range_m", range},
                   {"azimuth_deg", az},
                   {"elevation_deg", el},
                   {"radial_velocity_mps", radial},
                   {"box_rotation_xyzw", quat(qmul(ego_inv, st.rotation_xyzw))},
                   {"in_fov", std::abs(az) <= half_az && std::abs(el) <= half_el && range <= radar.max_range_m()}};
    oj["scatterers"] = scatterers[static_cast<std::size_t>(st.id)];
    objects.push_back(oj);
  }
  j["objects"] = objects;
  j["paths"] = paths.size();
  return j.dump(1) + "\n";
}

std::string paths_json(const Scene& scene, int index, const std::vector<Path>& paths) {
  json arr = json::array();
  for (const Path& p : paths) {
    json pj;
    pj["length_m"] = p.length_m;
    pj["length_rate_mps"] = p.length_rate_mps;
    pj["range_m"] = p.range_m();
    pj["radial_velocity_mps"] = p.radial_velocity_mps();
    pj["departure"] = vec(p.departure);
    pj["arrival"] = vec(p.arrival);
    pj["amplitude_v"] = json::array({p.amplitude_v.real(), p.amplitude_v.imag()});
    pj["power_w"] = p.power_w;
    pj["bounces"] = p.bounces;
    pj["object_id"] = p.object_id;
    pj["material"] = p.material >= 0 ? scene.materials()[static_cast<std::size_t>(p.material)].name : "";
    pj["incidence_deg"] = p.incidence_rad * 180 / kPi;
    pj["reciprocal"] = p.reciprocal;
    arr.push_back(pj);
  }
  json j = {{"frame", index}, {"paths", arr}};
  return j.dump(1) + "\n";
}

// Scene-generator hardware draws (asset.extras.r2s2.hardware) over the options; unknown keys are left alone
// because the generator owns that schema.
HardwareOptions apply_scene_hardware(HardwareOptions h, const std::string& text, const RadarConfig& radar,
                                     std::uint64_t& device_seed, const std::string& source, bool channel_errors) {
  if (text.empty()) return h;
  json j = r2s2::detail::parse_json(text, source + ": asset.extras.r2s2.hardware");
  if (!j.is_object()) throw Error(source + ": asset.extras.r2s2.hardware must be an object");
  auto num = [&](const char* key, double& field) {
    if (!j.contains(key)) return false;
    if (!j[key].is_number()) throw Error(source + ": asset.extras.r2s2.hardware." + key + " must be a number");
    field = j[key].get<double>();
    return true;
  };
  num("noise_figure_db", h.noise_figure_db);
  num("phase_noise_dbc_per_hz", h.phase_noise_dbc_per_hz);
  if (channel_errors) {
    if (num("channel_gain_error_db", h.channel_gain_error_db) | num("channel_phase_error_deg", h.channel_phase_error_deg))
      h.channel_errors = h.channel_gain_error_db > 0 || h.channel_phase_error_deg > 0;
    if (j.contains("channel_error_seed") && j["channel_error_seed"].is_number_unsigned())
      device_seed = mix_seed(device_seed, j["channel_error_seed"].get<std::uint64_t>());
  }
  if (num("iq_gain_imbalance_db", h.iq_gain_imbalance_db) | num("iq_phase_imbalance_deg", h.iq_phase_imbalance_deg))
    h.iq_imbalance = radar.waveform.sampling == Sampling::Complex &&
                     (h.iq_gain_imbalance_db != 0 || h.iq_phase_imbalance_deg != 0);
  if (num("dc_offset_fraction", h.dc_offset_fraction)) h.dc_offset = h.dc_offset_fraction > 0;
  num("tx_rx_leakage_db", h.tx_rx_leakage_db);
  return h;
}

std::string hex64(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::uint64_t file_hash(const std::string& path) {
  std::vector<std::uint8_t> bytes = read_binary_file(path);
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a 64
  for (std::uint8_t b : bytes) {
    h ^= b;
    h *= 1099511628211ULL;
  }
  return h;
}

std::string safe_name(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  return out.empty() ? std::string("scene") : out;
}

// Holds an exclusive flock on a file for its lifetime.
class FileLock {
 public:
  explicit FileLock(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd_ < 0) throw Error(path + ": cannot open lock file");
    if (::flock(fd_, LOCK_EX) != 0) {
      ::close(fd_);
      throw Error(path + ": cannot lock");
    }
  }
  ~FileLock() {
    ::flock(fd_, LOCK_UN);
    ::close(fd_);
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace

std::uint64_t device_seed(std::uint64_t dataset_seed) { return mix_seed(dataset_seed, kDeviceSeed); }

std::uint64_t frame_seed(std::uint64_t dataset_seed, int frame_index) {
  return mix_seed(mix_seed(dataset_seed, 0x72327332ULL), static_cast<std::uint64_t>(frame_index));
}

// ---- FrameSimulator -------------------------------------------------------------------------------------

struct FrameSimulator::Impl {
  const Scene* scene = nullptr;
  RadarConfig radar;
  SimOptions options;
  HardwareOptions hardware;
  std::uint64_t dataset_seed = 0;
  std::uint64_t device_seed = 0;
  std::unique_ptr<Tracer> tracer;
};

FrameSimulator::FrameSimulator(const Scene& scene, const RadarConfig& radar, const SimOptions& options,
                               std::uint64_t dataset_seed)
    : impl_(std::make_unique<Impl>()) {
  radar.validate();
  impl_->scene = &scene;
  impl_->radar = radar;
  impl_->options = options;
  impl_->dataset_seed = dataset_seed;
  impl_->device_seed = device_seed(dataset_seed);
  impl_->hardware = options.hardware;
  if (options.scene_hardware)
    impl_->hardware = apply_scene_hardware(options.hardware, scene.scene_hardware_json(), radar, impl_->device_seed,
                                           scene.source(), options.scene_channel_errors);
  impl_->tracer = std::make_unique<Tracer>(scene);
}
FrameSimulator::~FrameSimulator() = default;
const HardwareOptions& FrameSimulator::hardware() const { return impl_->hardware; }
DeviceDraw FrameSimulator::device() const { return resolve_device(impl_->radar, impl_->hardware, impl_->device_seed); }
const SimOptions& FrameSimulator::options() const { return impl_->options; }

FrameResult FrameSimulator::simulate(int frame_index, double time_s, int threads) {
  Impl& im = *impl_;
  const std::uint64_t seed = frame_seed(im.dataset_seed, frame_index);
  FrameResult r;
  TraceOptions to = im.options.trace;
  to.threads = threads;
  r.paths = im.tracer->trace(im.radar, time_s, to, mix_seed(seed, kTraceSeed), &r.trace);

  SynthesisOptions so = im.options.synthesis;
  so.threads = threads;
  so.analytic = false;  // the hardware model restores the analytic signal of a real cube where it needs it
  if (im.hardware.thermal_noise) {
    // Truncation error below the noise by noise_margin_db even after full coherent integration: the error
    // adds coherently over samples x chirps x channels, the noise in power.
    const double nf = im.hardware.noise_figure_db >= 0 ? im.hardware.noise_figure_db : im.radar.hardware.noise_figure_db;
    const double cells = static_cast<double>(im.radar.waveform.samples_per_chirp) * im.radar.waveform.chirp_loops_per_frame *
                         im.radar.num_virtual_channels();
    so.absolute_tolerance_v = thermal_noise_sigma_v(im.radar, nf) * std::pow(10.0, -im.options.noise_margin_db / 20.0) / std::sqrt(cells);
  }
  r.adc = synthesize(im.radar, r.paths, so, &r.synthesis);
  const auto t0 = std::chrono::steady_clock::now();
  double strongest = 0, strongest_power = -1;
  for (const Path& p : r.paths)
    if (p.power_w > strongest_power) {
      strongest_power = p.power_w;
      strongest = p.length_m;
    }
  apply_hardware(r.adc, im.radar, im.hardware, seed, im.device_seed, strongest, threads);
  r.hardware_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.labels_json = labels_json(*im.scene, im.radar, frame_index, time_s, r.paths, im.scene->impl().options.radar_node);
  return r;
}

CameraImage FrameSimulator::render_camera(double time_s, int threads) {
  return impl_->tracer->render(time_s, impl_->options.output.camera_options, threads);
}

// ---- datasets -------------------------------------------------------------------------------------------

int merge_part_manifests(const std::string& out_dir) {
  namespace fs = std::filesystem;
  make_directories(out_dir);
  FileLock lock(out_dir + "/.manifest.lock");
  const fs::path dir = fs::path(out_dir) / "manifests";
  std::vector<std::string> files;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw Error(out_dir + ": no part manifests in " + dir.string());
  std::vector<DatasetManifest> parts;
  json part_prov = json::array();
  for (const std::string& f : files) {
    parts.push_back(dataset_manifest_from_json(read_text_file(f), f));
    part_prov.push_back(r2s2::detail::parse_json(parts.back().provenance_json, f));
  }
  DatasetManifest merged = merge_dataset_manifests(parts, files);
  json prov = {{"kind", "simulation"}, {"tool", "r2s2 sim"}, {"tool_version", R2S2_VERSION}, {"parts", part_prov}};
  bool same = true;
  for (const json& p : part_prov) same = same && p.value("scene", "") == part_prov[0].value("scene", "") && p.value("seed", json()) == part_prov[0].value("seed", json());
  if (same) {
    prov["scene"] = part_prov[0].value("scene", "");
    prov["seed"] = part_prov[0].value("seed", json());
  }
  // One device for the whole dataset when every part has the same draw (r2s2 dataset's default); a per-scene
  // draw leaves it in the parts only.
  bool one_device = part_prov[0].contains("device");
  for (const json& p : part_prov) one_device = one_device && p.value("device", json()) == part_prov[0]["device"];
  if (one_device) prov["device"] = part_prov[0]["device"];
  // What the range-Doppler preprocessing of this dataset should do (core RangeDopplerOptions).
  prov["preprocessing"] = {{"tdm_disambiguation", merged.radar.num_tx_in_order() > 1}};
  merged.provenance_json = prov.dump();
  save_dataset_manifest(out_dir, merged);
  return static_cast<int>(merged.frames.size());
}

namespace {

// An absolute path with `.`, `..` and symlinks resolved, so `./x`, `x` and `/abs/x` are one scene.
std::string canonical_path(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::weakly_canonical(std::filesystem::absolute(path), ec);
  return ec ? path : p.string();
}

// Checks the job and returns its frame rate (Hz): the job's, else the radar's frame period, else the default.
double checked_frame_rate(const SimulationJob& job) {
  if (job.frames < 1) throw Error("sim: --frames must be at least 1");
  if (job.first_index < 0 || static_cast<long long>(job.first_index) + job.frames > 1000000)
    throw Error("sim: frame indices must lie in 0.." + std::to_string(kMaxFrameIndex) + " (dataset format)");
  if (job.shard_count < 1 || job.shard_index < 0 || job.shard_index >= job.shard_count)
    throw Error("sim: shard " + std::to_string(job.shard_index) + "/" + std::to_string(job.shard_count) +
                " is invalid (need 0 <= i < n)");
  int in_shard = 0;
  for (int i = 0; i < job.frames; ++i) in_shard += (job.first_index + i) % job.shard_count == job.shard_index;
  if (in_shard == 0)
    throw Error("sim: shard " + std::to_string(job.shard_index) + "/" + std::to_string(job.shard_count) + " of frames " +
                std::to_string(job.first_index) + ".." + std::to_string(job.first_index + job.frames - 1) +
                " holds no frame; use at most " + std::to_string(job.frames) + " shards for " + std::to_string(job.frames) +
                " frames");
  if (job.out_dir.empty()) throw Error("sim: no output directory");
  job.radar.validate();
  if (!std::isfinite(job.frame_rate_hz) || job.frame_rate_hz < 0)
    throw Error("sim: frame rate " + std::to_string(job.frame_rate_hz) + " Hz must be positive (0 = the radar's frame period)");
  double rate = job.frame_rate_hz;
  if (rate <= 0) rate = job.radar.waveform.frame_period_s > 0 ? 1.0 / job.radar.waveform.frame_period_s : kDefaultFrameRate_hz;
  if (!std::isfinite(rate) || rate <= 0) throw Error("sim: frame rate must be positive");
  if (job.radar.waveform.frame_period_s > 0 && 1.0 / rate + 1e-12 < job.radar.waveform.chirp_loops_per_frame * job.radar.loop_period_s())
    throw Error("sim: frame rate " + std::to_string(rate) + " Hz is faster than the radar's chirps allow");
  return rate;
}

// Everything the frames depend on: a rerun with other settings is refused by comparing it.
json simulation_provenance(const SimulationJob& job, const Scene& scene, const FrameSimulator& sim,
                           const std::string& group, double rate) {
  json prov;
  prov["kind"] = "simulation";
  prov["tool"] = "r2s2 sim";
  prov["tool_version"] = R2S2_VERSION;
  prov["scene"] = canonical_path(job.scene_path);
  prov["scene_name"] = scene.name();
  prov["scene_hash_fnv1a64"] = hex64(file_hash(job.scene_path));
  prov["radar_node"] = job.scene_options.radar_node;
  prov["camera_node"] = job.scene_options.camera_node;
  prov["materials"] = job.scene_options.materials_path.empty() ? "built-in" : canonical_path(job.scene_options.materials_path);
  prov["seed"] = job.seed;
  prov["frame_seed"] = "splitmix64(seed, frame index)";
  prov["frame_rate_hz"] = rate;
  prov["start_time_s"] = job.start_time_s;
  prov["first_index"] = job.first_index;
  prov["frames"] = job.frames;
  prov["group"] = group;
  prov["split"] = split_name(job.split);
  prov["shard"] = {{"index", job.shard_index}, {"count", job.shard_count}};
  prov["options"] = r2s2::detail::parse_json(sim_options_to_json(job.options), "options");
  prov["device"] = r2s2::detail::parse_json(device_draw_json(sim.device()), "device");
  prov["scene_hardware"] = scene.scene_hardware_json().empty() || !job.options.scene_hardware
                               ? json()
                               : r2s2::detail::parse_json(scene.scene_hardware_json(), "scene hardware");
  return prov;
}

// An existing part's provenance with its paths made canonical: parts written before paths were stored
// canonically hold them as given (relative to the directory the run started in, taken to be this one).
json canonical_paths_of(json prov) {
  if (prov.contains("scene") && prov["scene"].is_string()) prov["scene"] = canonical_path(prov["scene"].get<std::string>());
  if (prov.contains("materials") && prov["materials"].is_string() && prov["materials"] != "built-in")
    prov["materials"] = canonical_path(prov["materials"].get<std::string>());
  return prov;
}

// "key: old (existing part) vs new (this run)" for every leaf where two JSON documents differ.
void json_differences(const json& old_doc, const json& new_doc, const std::string& prefix, std::vector<std::string>& out) {
  if (old_doc.is_object() && new_doc.is_object()) {
    std::set<std::string> keys;
    for (auto it = old_doc.begin(); it != old_doc.end(); ++it) keys.insert(it.key());
    for (auto it = new_doc.begin(); it != new_doc.end(); ++it) keys.insert(it.key());
    for (const std::string& k : keys) {
      const std::string key = prefix.empty() ? k : prefix + "." + k;
      if (!old_doc.contains(k)) out.push_back(key + ": absent in the existing part, " + new_doc[k].dump() + " in this run");
      else if (!new_doc.contains(k)) out.push_back(key + ": " + old_doc[k].dump() + " in the existing part, absent in this run");
      else json_differences(old_doc[k], new_doc[k], key, out);
    }
  } else if (old_doc != new_doc) {
    out.push_back((prefix.empty() ? std::string("document") : prefix) + ": " + old_doc.dump() + " in the existing part, " +
                  new_doc.dump() + " in this run");
  }
}

// The frame indices a part's provenance claims: [first_index, first_index + frames).
std::pair<long long, long long> claimed_indices(const json& prov) {
  const long long first = prov.value("first_index", 0LL);
  return {first, first + prov.value("frames", 0LL)};
}

// Another scene (or another run's settings) whose frame indices overlap this job's would share frame files:
// refused before anything is written. Shards of this same job (same settings bar the shard) are fine.
void refuse_index_collisions(const SimulationJob& job, const std::string& part_path, const json& prov) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(job.out_dir) / "manifests";
  json mine = prov;
  mine.erase("shard");
  const auto [lo, hi] = claimed_indices(prov);
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().string();
    if (!e.is_regular_file() || e.path().extension() != ".json" || fs::equivalent(e.path(), fs::path(part_path))) continue;
    const DatasetManifest other = dataset_manifest_from_json(read_text_file(f), f);
    json theirs = canonical_paths_of(r2s2::detail::parse_json(other.provenance_json, f));
    const auto [olo, ohi] = claimed_indices(theirs);
    theirs.erase("shard");
    if (theirs == mine || std::max(lo, olo) >= std::min(hi, ohi)) continue;
    throw Error(job.out_dir + ": frames " + std::to_string(std::max(lo, olo)) + ".." + std::to_string(std::min(hi, ohi) - 1) +
                " are already claimed by " + f + " (scene " + theirs.value("scene", std::string("?")) +
                "); nothing was written. Simulate this scene with --first-index " + std::to_string(ohi) +
                " or more, into another --out directory, or delete that part manifest and its frames");
  }
}

// The part manifest's path; an existing part made with other settings is refused.
std::string part_manifest_path(const SimulationJob& job, const std::string& group, const json& prov) {
  make_directories(job.out_dir + "/frames");
  make_directories(job.out_dir + "/manifests");
  char shard_tag[64];
  std::snprintf(shard_tag, sizeof shard_tag, ".shard-%04d-of-%04d.json", job.shard_index, job.shard_count);
  const std::string part_path = job.out_dir + "/manifests/" + safe_name(group) + shard_tag;
  if (file_exists(part_path)) {
    DatasetManifest old = dataset_manifest_from_json(read_text_file(part_path), part_path);
    std::vector<std::string> diff;
    json_differences(r2s2::detail::parse_json(radar_config_to_json(old.radar), part_path),
                     r2s2::detail::parse_json(radar_config_to_json(job.radar), "radar"), "radar", diff);
    json_differences(canonical_paths_of(r2s2::detail::parse_json(old.provenance_json, part_path)), prov, "", diff);
    if (!diff.empty()) {
      // The device draw follows from the seed: list the settings a user gave first.
      std::stable_partition(diff.begin(), diff.end(), [](const std::string& d) { return d.rfind("device", 0) != 0; });
      std::string list;
      for (std::size_t i = 0; i < diff.size() && i < 5; ++i) list += (i ? "; " : "") + diff[i];
      if (diff.size() > 5) list += "; and " + std::to_string(diff.size() - 5) + " more";
      throw Error(part_path + ": this dataset part was made with different settings: " + list +
                  ". Use another --out directory, rerun with the part's settings, or delete the part to start over");
    }
  }
  refuse_index_collisions(job, part_path, prov);
  return part_path;
}

// Simulates and writes frame `index` (ADC, optional paths and camera, then labels last: a frame is finished
// when its labels exist), adding its timings to the summary.
void write_simulated_frame(const SimulationJob& job, const Scene& scene, FrameSimulator& sim, int index, double t,
                           SimulationSummary& sum) {
  FrameResult fr = sim.simulate(index, t, job.threads);
  const auto tw = std::chrono::steady_clock::now();
  write_dataset_frame(job.out_dir, job.radar, index, fr.adc);
  const std::string stem = dataset_frame_path(job.out_dir, index).substr(0, dataset_frame_path(job.out_dir, index).size() - 8);
  if (job.options.output.paths) write_text_atomic(stem + ".paths.json", paths_json(scene, index, fr.paths));
  if (job.options.output.camera) detail::write_camera_frame(stem, sim.render_camera(t, job.threads));
  write_text_atomic(dataset_labels_path(job.out_dir, index), fr.labels_json);
  sum.write_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  sum.trace_s += fr.trace.seconds;
  sum.synthesis_s += fr.synthesis.seconds;
  sum.hardware_s += fr.hardware_seconds;
  sum.rays += static_cast<double>(fr.trace.rays);
  sum.paths += static_cast<double>(fr.paths.size());
  ++sum.frames_written;
}

}  // namespace

SimulationSummary run_simulation(const SimulationJob& job) {
  const auto t_run = std::chrono::steady_clock::now();
  const double rate = checked_frame_rate(job);
  Scene scene = Scene::load(job.scene_path, job.scene_options);
  const std::string group = job.group.empty() ? scene.name() : job.group;
  FrameSimulator sim(scene, job.radar, job.options, job.seed);
  const json prov = simulation_provenance(job, scene, sim, group, rate);
  const std::string part_path = part_manifest_path(job, group, prov);

  DatasetManifest part;
  part.radar = job.radar;
  part.provenance_json = prov.dump();
  std::vector<int> mine;
  for (int i = 0; i < job.frames; ++i)
    if ((job.first_index + i) % job.shard_count == job.shard_index) mine.push_back(i);
  auto frame_entry = [&](int local) {
    DatasetFrame f;
    f.index = job.first_index + local;
    f.split = job.split;
    f.group = group;
    f.time_s = job.start_time_s + local / rate;
    f.has_labels = true;
    return f;
  };
  // Labels are written last, and the frame file must be whole: a torn or damaged cube is simulated again.
  auto finished = [&](int index) {
    return file_exists(dataset_labels_path(job.out_dir, index)) && dataset_frame_complete(job.out_dir, job.radar, index);
  };
  // Record the part (and its settings) before the first frame, so a concurrent rerun sees the same job.
  for (int local : mine)
    if (finished(job.first_index + local)) part.frames.push_back(frame_entry(local));
  part.radar.validate();
  write_text_atomic(part_path, dataset_manifest_to_json(part));

  SimulationSummary sum;
  sum.part_manifest = part_path;
  SimulationProgress prog;
  prog.total = static_cast<int>(mine.size());
  const auto t_frames = std::chrono::steady_clock::now();
  for (int local : mine) {
    const int index = job.first_index + local;
    if (finished(index)) {
      ++sum.frames_skipped;
      ++prog.skipped;
    } else {
      write_simulated_frame(job, scene, sim, index, job.start_time_s + local / rate, sum);
      ++prog.done;
      part.frames.push_back(frame_entry(local));
    }
    prog.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_frames).count();
    prog.frames_per_s = prog.elapsed_s > 0 ? prog.done / prog.elapsed_s : 0.0;
    const int left = prog.total - prog.done - prog.skipped;
    prog.eta_s = prog.frames_per_s > 0 ? left / prog.frames_per_s : 0.0;
    if (job.progress) job.progress(prog);
  }
  std::sort(part.frames.begin(), part.frames.end(), [](const DatasetFrame& a, const DatasetFrame& b) { return a.index < b.index; });
  part.frames.erase(std::unique(part.frames.begin(), part.frames.end(),
                                [](const DatasetFrame& a, const DatasetFrame& b) { return a.index == b.index; }),
                    part.frames.end());
  write_text_atomic(part_path, dataset_manifest_to_json(part));
  merge_part_manifests(job.out_dir);
  sum.manifest_complete = true;
  sum.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_run).count();
  return sum;
}

}  // namespace r2s2::sim
