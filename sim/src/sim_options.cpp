// Simulator options (sim_options.h): the strict JSON reader and writer of trace, synthesis and
// hardware settings.
#include "r2s2/sim/sim_options.h"

#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2::sim {

using r2s2::detail::json;
using r2s2::detail::ObjectReader;

namespace {

template <class T>
void read(ObjectReader& r, const char* key, T& field) {
  field = r.get_or<T>(key, field);
}

void positive(ObjectReader& r, const char* key, double v) {
  if (!(v > 0)) r.fail(key, "must be positive");
}
void non_negative(ObjectReader& r, const char* key, double v) {
  if (!(v >= 0)) r.fail(key, "must be non-negative");
}

}  // namespace

SimOptions sim_options_from_json(const std::string& text, const std::string& source) {
  json doc = r2s2::detail::parse_json(text, source);
  ObjectReader top(doc, source, "");
  SimOptions o;
  if (top.has("$schema")) top.get<std::string>("$schema");
  if (top.has("description")) top.get<std::string>("description");
  if (top.has("trace")) {
    ObjectReader r = top.child("trace");
    TraceOptions& t = o.trace;
    read(r, "ray_spacing_deg", t.ray_spacing_deg);
    non_negative(r, "ray_spacing_deg", t.ray_spacing_deg);
    read(r, "azimuth_fov_deg", t.azimuth_fov_deg);
    non_negative(r, "azimuth_fov_deg", t.azimuth_fov_deg);
    read(r, "elevation_fov_deg", t.elevation_fov_deg);
    non_negative(r, "elevation_fov_deg", t.elevation_fov_deg);
    read(r, "azimuth_centre_deg", t.azimuth_centre_deg);
    read(r, "elevation_centre_deg", t.elevation_centre_deg);
    read(r, "jitter", t.jitter);
    read(r, "max_bounces", t.max_bounces);
    if (t.max_bounces < 1 || t.max_bounces > kMaxBounces) r.fail("max_bounces", "must be between 1 and " + std::to_string(kMaxBounces));
    read(r, "merge_resolution_fraction", t.merge_resolution_fraction);
    positive(r, "merge_resolution_fraction", t.merge_resolution_fraction);
    read(r, "merge_range_m", t.merge_range_m);
    non_negative(r, "merge_range_m", t.merge_range_m);
    read(r, "merge_cells", t.merge_cells);
    read(r, "min_range_m", t.min_range_m);
    non_negative(r, "min_range_m", t.min_range_m);
    read(r, "max_range_m", t.max_range_m);
    non_negative(r, "max_range_m", t.max_range_m);
    read(r, "min_specular_fraction", t.min_specular_fraction);
    non_negative(r, "min_specular_fraction", t.min_specular_fraction);
    read(r, "reciprocal_paths", t.reciprocal_paths);
    read(r, "cull_below_noise_db", t.cull_below_noise_db);
    r.finish();
  }
  if (top.has("synthesis")) {
    ObjectReader r = top.child("synthesis");
    SynthesisOptions& s = o.synthesis;
    read(r, "relative_tolerance", s.relative_tolerance);
    positive(r, "relative_tolerance", s.relative_tolerance);
    read(r, "max_group_phase_rad", s.max_group_phase_rad);
    positive(r, "max_group_phase_rad", s.max_group_phase_rad);
    read(r, "block_paths", s.block_paths);
    if (s.block_paths < 1) r.fail("block_paths", "must be at least 1");
    r.finish();
  }
  if (top.has("hardware")) {
    ObjectReader r = top.child("hardware");
    HardwareOptions& h = o.hardware;
    read(r, "thermal_noise", h.thermal_noise);
    read(r, "noise_figure_db", h.noise_figure_db);
    read(r, "phase_noise", h.phase_noise);
    read(r, "phase_noise_dbc_per_hz", h.phase_noise_dbc_per_hz);
    if (!(h.phase_noise_dbc_per_hz < 0)) r.fail("phase_noise_dbc_per_hz", "must be negative (dBc/Hz)");
    read(r, "quantisation", h.quantisation);
    read(r, "iq_imbalance", h.iq_imbalance);
    read(r, "iq_gain_imbalance_db", h.iq_gain_imbalance_db);
    read(r, "iq_phase_imbalance_deg", h.iq_phase_imbalance_deg);
    read(r, "dc_offset", h.dc_offset);
    read(r, "dc_offset_fraction", h.dc_offset_fraction);
    non_negative(r, "dc_offset_fraction", h.dc_offset_fraction);
    read(r, "leakage", h.leakage);
    read(r, "tx_rx_leakage_db", h.tx_rx_leakage_db);
    read(r, "leakage_length_m", h.leakage_length_m);
    non_negative(r, "leakage_length_m", h.leakage_length_m);
    read(r, "channel_errors", h.channel_errors);
    read(r, "channel_gain_error_db", h.channel_gain_error_db);
    non_negative(r, "channel_gain_error_db", h.channel_gain_error_db);
    read(r, "channel_phase_error_deg", h.channel_phase_error_deg);
    non_negative(r, "channel_phase_error_deg", h.channel_phase_error_deg);
    read(r, "channel_gains_db", h.channel_gains_db);
    read(r, "channel_phases_deg", h.channel_phases_deg);
    read(r, "leakage_gains_db", h.leakage_gains_db);
    read(r, "leakage_phases_deg", h.leakage_phases_deg);
    const std::pair<const char*, const std::vector<double>*> lists[] = {{"channel_gains_db", &h.channel_gains_db},
                                                                         {"channel_phases_deg", &h.channel_phases_deg},
                                                                         {"leakage_gains_db", &h.leakage_gains_db},
                                                                         {"leakage_phases_deg", &h.leakage_phases_deg}};
    for (const auto& [key, list] : lists)
      for (double v : *list)
        if (!std::isfinite(v)) r.fail(key, "must hold finite numbers");
    r.finish();
  }
  read(top, "scene_hardware", o.scene_hardware);
  read(top, "scene_channel_errors", o.scene_channel_errors);
  read(top, "noise_margin_db", o.noise_margin_db);
  if (top.has("output")) {
    ObjectReader r = top.child("output");
    read(r, "paths", o.output.paths);
    read(r, "camera", o.output.camera);
    read(r, "camera_width", o.output.camera_options.width);
    read(r, "camera_height", o.output.camera_options.height);
    if (o.output.camera_options.width < 1 || o.output.camera_options.height < 1)
      r.fail("camera_width", "camera_width and camera_height must be positive");
    if (static_cast<std::int64_t>(o.output.camera_options.width) * o.output.camera_options.height > kMaxCameraPixels)
      r.fail("camera_width", "camera_width x camera_height must be at most " + std::to_string(kMaxCameraPixels) +
                                 " pixels (kMaxCameraPixels in sim/trace.h)");
    read(r, "camera_vertical_fov_deg", o.output.camera_options.vertical_fov_deg);
    non_negative(r, "camera_vertical_fov_deg", o.output.camera_options.vertical_fov_deg);
    r.finish();
  }
  top.finish();
  return o;
}

SimOptions load_sim_options(const std::string& path) { return sim_options_from_json(read_text_file(path), path); }

std::string sim_options_to_json(const SimOptions& o) {
  const TraceOptions& t = o.trace;
  const SynthesisOptions& s = o.synthesis;
  const HardwareOptions& h = o.hardware;
  json j;
  j["trace"] = {{"ray_spacing_deg", t.ray_spacing_deg},     {"azimuth_fov_deg", t.azimuth_fov_deg},
                {"elevation_fov_deg", t.elevation_fov_deg}, {"azimuth_centre_deg", t.azimuth_centre_deg},
                {"elevation_centre_deg", t.elevation_centre_deg}, {"jitter", t.jitter},
                {"max_bounces", t.max_bounces},             {"merge_resolution_fraction", t.merge_resolution_fraction},
                {"merge_range_m", t.merge_range_m},         {"merge_cells", t.merge_cells},
                {"min_range_m", t.min_range_m},
                {"max_range_m", t.max_range_m},             {"min_specular_fraction", t.min_specular_fraction},
                {"reciprocal_paths", t.reciprocal_paths},   {"cull_below_noise_db", t.cull_below_noise_db}};
  j["synthesis"] = {{"relative_tolerance", s.relative_tolerance},
                    {"max_group_phase_rad", s.max_group_phase_rad},
                    {"block_paths", s.block_paths}};
  j["hardware"] = {{"thermal_noise", h.thermal_noise},
                   {"noise_figure_db", h.noise_figure_db},
                   {"phase_noise", h.phase_noise},
                   {"phase_noise_dbc_per_hz", h.phase_noise_dbc_per_hz},
                   {"quantisation", h.quantisation},
                   {"iq_imbalance", h.iq_imbalance},
                   {"iq_gain_imbalance_db", h.iq_gain_imbalance_db},
                   {"iq_phase_imbalance_deg", h.iq_phase_imbalance_deg},
                   {"dc_offset", h.dc_offset},
                   {"dc_offset_fraction", h.dc_offset_fraction},
                   {"leakage", h.leakage},
                   {"tx_rx_leakage_db", h.tx_rx_leakage_db},
                   {"leakage_length_m", h.leakage_length_m},
                   {"channel_errors", h.channel_errors},
                   {"channel_gain_error_db", h.channel_gain_error_db},
                   {"channel_phase_error_deg", h.channel_phase_error_deg},
                   {"channel_gains_db", h.channel_gains_db},
                   {"channel_phases_deg", h.channel_phases_deg}};
  // Only when given, so the options (and the part manifests that compare them) of runs without stay as before.
  if (!h.leakage_gains_db.empty()) j["hardware"]["leakage_gains_db"] = h.leakage_gains_db;
  if (!h.leakage_phases_deg.empty()) j["hardware"]["leakage_phases_deg"] = h.leakage_phases_deg;
  j["scene_hardware"] = o.scene_hardware;
  j["scene_channel_errors"] = o.scene_channel_errors;
  j["noise_margin_db"] = o.noise_margin_db;
  j["output"] = {{"paths", o.output.paths},
                 {"camera", o.output.camera},
                 {"camera_width", o.output.camera_options.width},
                 {"camera_height", o.output.camera_options.height},
                 {"camera_vertical_fov_deg", o.output.camera_options.vertical_fov_deg}};
  return j.dump(2) + "\n";
}

}  // namespace r2s2::sim
