// The radar description (radar_config.h): its strict JSON reader and writer, validation and the
// derived quantities.
#include "r2s2/core/constants.h"
#include "r2s2/core/radar_config.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {

using detail::json;
using detail::ObjectReader;

namespace {

// Two virtual phase centres closer than this are the same element (1 um is far below any array pitch).
constexpr double kCoincidenceTolerance_m = 1e-6;
// Positions within this of a common line or grid step count as uniform (0.1 % of a 77 GHz half-wavelength).
constexpr double kUniformTolerance_m = 2e-6;

[[noreturn]] void bad(const std::string& key, const std::string& reason) {
  throw Error("radar config: key '" + key + "': " + reason);
}

std::string num(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

}  // namespace

double RadarConfig::sampling_time_s() const { return waveform.samples_per_chirp / waveform.sample_rate_hz; }
double RadarConfig::centre_frequency_hz() const {
  return waveform.start_frequency_hz +
         waveform.chirp_slope_hz_per_s * (waveform.adc_start_time_s + 0.5 * sampling_time_s());
}
double RadarConfig::wavelength_m() const { return kSpeedOfLight / centre_frequency_hz(); }
double RadarConfig::sampled_bandwidth_hz() const { return waveform.chirp_slope_hz_per_s * sampling_time_s(); }
double RadarConfig::range_resolution_m() const { return kSpeedOfLight / (2.0 * sampled_bandwidth_hz()); }
double RadarConfig::max_range_m() const {
  double factor = waveform.sampling == Sampling::Real ? 4.0 : 2.0;
  return waveform.sample_rate_hz * kSpeedOfLight / (factor * waveform.chirp_slope_hz_per_s);
}
int RadarConfig::range_bins() const {
  return waveform.sampling == Sampling::Real ? waveform.samples_per_chirp / 2 : waveform.samples_per_chirp;
}
double RadarConfig::chirp_period_s() const { return waveform.idle_time_s + waveform.ramp_end_time_s; }
double RadarConfig::loop_period_s() const { return chirp_period_s() * std::max(1, num_tx_in_order()); }
double RadarConfig::velocity_resolution_mps() const {
  return wavelength_m() / (2.0 * waveform.chirp_loops_per_frame * loop_period_s());
}
double RadarConfig::max_velocity_mps() const { return wavelength_m() / (4.0 * loop_period_s()); }
double RadarConfig::range_of_bin(double k) const { return k * range_resolution_m(); }
double RadarConfig::velocity_of_bin(double k) const {
  return (k - waveform.chirp_loops_per_frame / 2) * velocity_resolution_mps();
}

std::vector<VirtualChannel> RadarConfig::virtual_array() const {
  std::vector<VirtualChannel> out;
  for (int slot = 0; slot < num_tx_in_order(); ++slot) {
    int tx = array.tdm_tx_order[slot];
    for (int rx = 0; rx < num_rx(); ++rx) {
      VirtualChannel v;
      v.tx = tx;
      v.rx = rx;
      v.tdm_slot = slot;
      for (int a = 0; a < 3; ++a) v.position_m[a] = array.tx_positions_m[tx][a] + array.rx_positions_m[rx][a];
      out.push_back(v);
    }
  }
  return out;
}

UniformLine RadarConfig::azimuth_ula() const {
  std::vector<VirtualChannel> va = virtual_array();
  // Group channels sharing y and z.
  std::vector<std::vector<int>> rows;
  for (int i = 0; i < static_cast<int>(va.size()); ++i) {
    bool placed = false;
    for (auto& row : rows) {
      const Vec3& p = va[row.front()].position_m;
      if (std::abs(p[1] - va[i].position_m[1]) < kUniformTolerance_m &&
          std::abs(p[2] - va[i].position_m[2]) < kUniformTolerance_m) {
        row.push_back(i);
        placed = true;
        break;
      }
    }
    if (!placed) rows.push_back({i});
  }
  UniformLine best;
  for (auto& row : rows) {
    std::sort(row.begin(), row.end(), [&](int a, int b) { return va[a].position_m[0] < va[b].position_m[0]; });
    if (row.size() == 1) {
      if (best.channels.empty()) best.channels = row;
      continue;
    }
    // Grid step: the smallest gap in the row; the line is the longest run with that step.
    double step = 1e30;
    for (std::size_t i = 1; i < row.size(); ++i)
      step = std::min(step, va[row[i]].position_m[0] - va[row[i - 1]].position_m[0]);
    std::size_t run_start = 0;
    for (std::size_t i = 1; i <= row.size(); ++i) {
      bool continues = i < row.size() &&
                       std::abs(va[row[i]].position_m[0] - va[row[i - 1]].position_m[0] - step) < kUniformTolerance_m;
      if (!continues) {
        std::size_t len = i - run_start;
        if (len > best.channels.size()) {
          best.channels.assign(row.begin() + static_cast<long>(run_start), row.begin() + static_cast<long>(i));
          best.spacing_m = step;
        }
        run_start = i;
      }
    }
  }
  return best;
}

double RadarConfig::element_pattern(double az, double el) const {
  const double half_az = 0.5 * antenna.azimuth_fov_deg * kPi / 180.0;
  const double half_el = 0.5 * antenna.elevation_fov_deg * kPi / 180.0;
  if (std::abs(az) > half_az || std::abs(el) > half_el) return 0.0;
  if (antenna.pattern == AntennaPattern::Isotropic) return 1.0;
  return std::pow(std::max(0.0, std::cos(az)), antenna.azimuth_exponent) *
         std::pow(std::max(0.0, std::cos(el)), antenna.elevation_exponent);
}

void RadarConfig::validate() const {
  const Waveform& w = waveform;
  auto positive = [](const std::string& key, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) bad(key, "must be positive and finite (got " + num(v) + ")");
  };
  auto non_negative = [](const std::string& key, double v) {
    if (!(v >= 0.0) || !std::isfinite(v)) bad(key, "must be non-negative and finite (got " + num(v) + ")");
  };
  positive("waveform.start_frequency_hz", w.start_frequency_hz);
  positive("waveform.chirp_slope_hz_per_s", w.chirp_slope_hz_per_s);
  positive("waveform.sample_rate_hz", w.sample_rate_hz);
  if (w.samples_per_chirp < 2) bad("waveform.samples_per_chirp", "must be at least 2 (got " + num(w.samples_per_chirp) + ")");
  if (w.sampling == Sampling::Real && w.samples_per_chirp % 2 != 0)
    bad("waveform.samples_per_chirp", "must be even for real sampling (got " + num(w.samples_per_chirp) + ")");
  non_negative("waveform.adc_start_time_s", w.adc_start_time_s);
  non_negative("waveform.idle_time_s", w.idle_time_s);
  positive("waveform.ramp_end_time_s", w.ramp_end_time_s);
  non_negative("waveform.frame_period_s", w.frame_period_s);
  if (w.chirp_loops_per_frame < 1)
    bad("waveform.chirp_loops_per_frame", "must be at least 1 (got " + num(w.chirp_loops_per_frame) + ")");
  const double adc_end = w.adc_start_time_s + w.samples_per_chirp / w.sample_rate_hz;
  // 1 ns of slack absorbs rounding in configs written to the microsecond.
  if (adc_end > w.ramp_end_time_s + 1e-9)
    bad("waveform.ramp_end_time_s", "the ADC window (start " + num(w.adc_start_time_s * 1e6) + " us + " +
                                        num(w.samples_per_chirp / w.sample_rate_hz * 1e6) +
                                        " us of samples) is longer than the ramp (" + num(w.ramp_end_time_s * 1e6) +
                                        " us)");
  if (w.frame_period_s > 0.0 && w.frame_period_s + 1e-12 < w.chirp_loops_per_frame * loop_period_s())
    bad("waveform.frame_period_s", "is shorter than the chirps it holds (" +
                                       num(w.chirp_loops_per_frame * loop_period_s()) + " s)");

  if (array.tx_positions_m.empty()) bad("array.tx_positions_m", "needs at least one transmitter");
  if (array.rx_positions_m.empty()) bad("array.rx_positions_m", "needs at least one receiver");
  for (const auto* list : {&array.tx_positions_m, &array.rx_positions_m})
    for (const Vec3& p : *list)
      for (double c : p)
        if (!std::isfinite(c))
          bad(list == &array.tx_positions_m ? "array.tx_positions_m" : "array.rx_positions_m", "holds a non-finite coordinate");
  if (array.tdm_tx_order.empty()) bad("array.tdm_tx_order", "needs at least one transmitter");
  std::vector<bool> seen(array.tx_positions_m.size(), false);
  for (int tx : array.tdm_tx_order) {
    if (tx < 0 || tx >= static_cast<int>(array.tx_positions_m.size()))
      bad("array.tdm_tx_order", "index " + num(tx) + " is not a transmitter (have " +
                                    num(static_cast<double>(array.tx_positions_m.size())) + ")");
    if (seen[tx]) bad("array.tdm_tx_order", "transmitter " + num(tx) + " fires twice in one loop");
    seen[tx] = true;
  }
  std::vector<VirtualChannel> va = virtual_array();
  for (std::size_t i = 0; i < va.size(); ++i)
    for (std::size_t j = i + 1; j < va.size(); ++j) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) d2 += (va[i].position_m[a] - va[j].position_m[a]) * (va[i].position_m[a] - va[j].position_m[a]);
      if (std::sqrt(d2) < kCoincidenceTolerance_m)
        bad("array", "virtual channels " + num(static_cast<double>(i)) + " (tx " + num(va[i].tx) + ", rx " +
                         num(va[i].rx) + ") and " + num(static_cast<double>(j)) + " (tx " + num(va[j].tx) + ", rx " +
                         num(va[j].rx) + ") coincide");
    }

  // Resource and plausibility limits, checked before anything sized by the radar is allocated.
  if (w.sample_rate_hz > kMaxSampleRate_hz)
    bad("waveform.sample_rate_hz", num(w.sample_rate_hz) + " Hz is above the limit of " + num(kMaxSampleRate_hz) +
                                       " Hz (no FMCW radar ADC samples faster)");
  const double frame_samples = static_cast<double>(va.size()) * w.chirp_loops_per_frame * w.samples_per_chirp;
  if (frame_samples > static_cast<double>(kMaxAdcSamplesPerFrame))
    bad("waveform.samples_per_chirp", "a frame of " + num(static_cast<double>(va.size())) + " virtual channels x " +
                                          num(w.chirp_loops_per_frame) + " chirps x " + num(w.samples_per_chirp) +
                                          " samples exceeds the limit of " +
                                          num(static_cast<double>(kMaxAdcSamplesPerFrame)) +
                                          " ADC samples per frame (kMaxAdcSamplesPerFrame, core/radar_config.h)");

  if (!(antenna.azimuth_fov_deg > 0 && antenna.azimuth_fov_deg <= 180))
    bad("antenna.azimuth_fov_deg", "must be in (0, 180] (got " + num(antenna.azimuth_fov_deg) + ")");
  if (!(antenna.elevation_fov_deg > 0 && antenna.elevation_fov_deg <= 180))
    bad("antenna.elevation_fov_deg", "must be in (0, 180] (got " + num(antenna.elevation_fov_deg) + ")");
  non_negative("antenna.azimuth_exponent", antenna.azimuth_exponent);
  non_negative("antenna.elevation_exponent", antenna.elevation_exponent);
  if (!std::isfinite(antenna.tx_gain_dbi)) bad("antenna.tx_gain_dbi", "must be finite");
  if (!std::isfinite(antenna.rx_gain_dbi)) bad("antenna.rx_gain_dbi", "must be finite");
  if (!std::isfinite(hardware.tx_power_dbm)) bad("hardware.tx_power_dbm", "must be finite");
  non_negative("hardware.noise_figure_db", hardware.noise_figure_db);
  if (!std::isfinite(hardware.receiver_gain_db)) bad("hardware.receiver_gain_db", "must be finite");
  if (hardware.adc_bits < 2 || hardware.adc_bits > 24)
    bad("hardware.adc_bits", "must be between 2 and 24 (got " + num(hardware.adc_bits) + ")");
  positive("hardware.adc_full_scale_v", hardware.adc_full_scale_v);
  positive("hardware.system_impedance_ohm", hardware.system_impedance_ohm);
}

namespace {

std::vector<Vec3> read_positions(ObjectReader& r, const std::string& key) {
  const json& v = r.raw(key);
  if (!v.is_array()) r.fail(key, "must be an array of [x, y, z] positions in metres");
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const json& p = v[i];
    if (!p.is_array() || p.size() != 3)
      r.fail(key, "entry " + std::to_string(i) + " must be [x, y, z] in metres");
    Vec3 q{};
    for (int a = 0; a < 3; ++a) {
      if (!p[a].is_number()) r.fail(key, "entry " + std::to_string(i) + " holds a non-number");
      q[a] = p[a].get<double>();
    }
    out.push_back(q);
  }
  return out;
}

}  // namespace

RadarConfig radar_config_from_json(const std::string& json_text, const std::string& source) {
  json doc = detail::parse_json(json_text, source);
  ObjectReader top(doc, source, "");
  RadarConfig c;
  c.name = top.get_or<std::string>("name", "");
  if (top.has("$schema")) top.get<std::string>("$schema");
  if (top.has("description")) top.get<std::string>("description");
  {
    ObjectReader w = top.child("waveform");
    c.waveform.start_frequency_hz = w.get<double>("start_frequency_hz");
    c.waveform.chirp_slope_hz_per_s = w.get<double>("chirp_slope_hz_per_s");
    c.waveform.sample_rate_hz = w.get<double>("sample_rate_hz");
    c.waveform.samples_per_chirp = w.get<int>("samples_per_chirp");
    c.waveform.adc_start_time_s = w.get<double>("adc_start_time_s");
    c.waveform.idle_time_s = w.get<double>("idle_time_s");
    c.waveform.ramp_end_time_s = w.get<double>("ramp_end_time_s");
    c.waveform.chirp_loops_per_frame = w.get<int>("chirp_loops_per_frame");
    std::string s = w.get<std::string>("sampling");
    if (s == "real") c.waveform.sampling = Sampling::Real;
    else if (s == "complex") c.waveform.sampling = Sampling::Complex;
    else w.fail("sampling", "must be \"real\" or \"complex\" (got \"" + s + "\")");
    c.waveform.frame_period_s = w.get_or<double>("frame_period_s", 0.0);
    w.finish();
  }
  {
    ObjectReader a = top.child("array");
    c.array.tx_positions_m = read_positions(a, "tx_positions_m");
    c.array.rx_positions_m = read_positions(a, "rx_positions_m");
    c.array.tdm_tx_order = a.get<std::vector<int>>("tdm_tx_order");
    a.finish();
  }
  if (top.has("antenna")) {
    ObjectReader a = top.child("antenna");
    std::string p = a.get_or<std::string>("pattern", "cosine_power");
    if (p == "isotropic") c.antenna.pattern = AntennaPattern::Isotropic;
    else if (p == "cosine_power") c.antenna.pattern = AntennaPattern::CosinePower;
    else a.fail("pattern", "must be \"isotropic\" or \"cosine_power\" (got \"" + p + "\")");
    c.antenna.azimuth_exponent = a.get_or<double>("azimuth_exponent", c.antenna.azimuth_exponent);
    c.antenna.elevation_exponent = a.get_or<double>("elevation_exponent", c.antenna.elevation_exponent);
    c.antenna.azimuth_fov_deg = a.get_or<double>("azimuth_fov_deg", c.antenna.azimuth_fov_deg);
    c.antenna.elevation_fov_deg = a.get_or<double>("elevation_fov_deg", c.antenna.elevation_fov_deg);
    c.antenna.tx_gain_dbi = a.get_or<double>("tx_gain_dbi", c.antenna.tx_gain_dbi);
    c.antenna.rx_gain_dbi = a.get_or<double>("rx_gain_dbi", c.antenna.rx_gain_dbi);
    a.finish();
  }
  if (top.has("hardware")) {
    ObjectReader h = top.child("hardware");
    c.hardware.tx_power_dbm = h.get_or<double>("tx_power_dbm", c.hardware.tx_power_dbm);
    c.hardware.noise_figure_db = h.get_or<double>("noise_figure_db", c.hardware.noise_figure_db);
    c.hardware.receiver_gain_db = h.get_or<double>("receiver_gain_db", c.hardware.receiver_gain_db);
    c.hardware.adc_bits = h.get_or<int>("adc_bits", c.hardware.adc_bits);
    c.hardware.adc_full_scale_v = h.get_or<double>("adc_full_scale_v", c.hardware.adc_full_scale_v);
    c.hardware.system_impedance_ohm = h.get_or<double>("system_impedance_ohm", c.hardware.system_impedance_ohm);
    h.finish();
  }
  top.finish();
  try {
    c.validate();
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  return c;
}

RadarConfig load_radar_config(const std::string& path) { return radar_config_from_json(read_text_file(path), path); }

std::string radar_config_to_json(const RadarConfig& c) {
  auto positions = [](const std::vector<Vec3>& v) {
    json a = json::array();
    for (const Vec3& p : v) a.push_back({p[0], p[1], p[2]});
    return a;
  };
  json j;
  j["name"] = c.name;
  j["waveform"] = {
      {"start_frequency_hz", c.waveform.start_frequency_hz},
      {"chirp_slope_hz_per_s", c.waveform.chirp_slope_hz_per_s},
      {"sample_rate_hz", c.waveform.sample_rate_hz},
      {"samples_per_chirp", c.waveform.samples_per_chirp},
      {"adc_start_time_s", c.waveform.adc_start_time_s},
      {"idle_time_s", c.waveform.idle_time_s},
      {"ramp_end_time_s", c.waveform.ramp_end_time_s},
      {"chirp_loops_per_frame", c.waveform.chirp_loops_per_frame},
      {"sampling", c.waveform.sampling == Sampling::Real ? "real" : "complex"},
      {"frame_period_s", c.waveform.frame_period_s},
  };
  j["array"] = {{"tx_positions_m", positions(c.array.tx_positions_m)},
                {"rx_positions_m", positions(c.array.rx_positions_m)},
                {"tdm_tx_order", c.array.tdm_tx_order}};
  j["antenna"] = {{"pattern", c.antenna.pattern == AntennaPattern::Isotropic ? "isotropic" : "cosine_power"},
                  {"azimuth_exponent", c.antenna.azimuth_exponent},
                  {"elevation_exponent", c.antenna.elevation_exponent},
                  {"azimuth_fov_deg", c.antenna.azimuth_fov_deg},
                  {"elevation_fov_deg", c.antenna.elevation_fov_deg},
                  {"tx_gain_dbi", c.antenna.tx_gain_dbi},
                  {"rx_gain_dbi", c.antenna.rx_gain_dbi}};
  j["hardware"] = {{"tx_power_dbm", c.hardware.tx_power_dbm},
                   {"noise_figure_db", c.hardware.noise_figure_db},
                   {"receiver_gain_db", c.hardware.receiver_gain_db},
                   {"adc_bits", c.hardware.adc_bits},
                   {"adc_full_scale_v", c.hardware.adc_full_scale_v},
                   {"system_impedance_ohm", c.hardware.system_impedance_ohm}};
  return j.dump(2) + "\n";
}

void save_radar_config(const RadarConfig& radar, const std::string& path) {
  radar.validate();
  write_text_atomic(path, radar_config_to_json(radar));
}

}  // namespace r2s2
