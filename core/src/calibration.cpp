// Per-channel gain and phase calibration from a corner-reflector capture (calibration.h).
#include "r2s2/core/constants.h"
#include "r2s2/core/calibration.h"

#include <algorithm>
#include <cmath>

#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/range_doppler.h"

namespace r2s2 {

using detail::json;
using detail::ObjectReader;

namespace {
constexpr int kCalibrationFormatVersion = 1;
}  // namespace

double ChannelCalibration::phase_deg(std::size_t channel) const { return std::arg(gains.at(channel)) / kDeg; }

ChannelCalibration estimate_channel_calibration(const AdcCube& adc, const RadarConfig& radar,
                                                const CalibrationOptions& options) {
  RangeDopplerOptions rdo;
  rdo.threads = options.threads;
  // The reflector is static (no alias), and the array is not calibrated yet: an alias hypothesis chosen by
  // coherence would absorb part of the very Tx phase offsets being measured.
  rdo.disambiguate_tdm = false;
  RangeDopplerProcessor proc(radar, rdo);  // checks the cube shape
  const RangeDopplerCube rd = proc.process(adc);
  const int channels = static_cast<int>(rd.dim(0)), bins = static_cast<int>(rd.dim(1)),
            doppler = static_cast<int>(rd.dim(2));
  const int zero_doppler = doppler / 2;
  if (options.reference_channel < 0 || options.reference_channel >= channels)
    throw Error("calibration: reference channel " + std::to_string(options.reference_channel) + " is not one of the " +
                std::to_string(channels) + " virtual channels");
  if (!std::isfinite(options.azimuth_deg) || !std::isfinite(options.elevation_deg) ||
      std::abs(options.azimuth_deg) > 90.0 || std::abs(options.elevation_deg) > 90.0)
    throw Error("calibration: reflector azimuth and elevation must be finite angles within +-90 deg");

  // Non-coherent power over channels at zero Doppler, per range bin.
  std::vector<double> power(static_cast<std::size_t>(bins), 0.0);
  for (int c = 0; c < channels; ++c)
    for (int r = 0; r < bins; ++r) power[r] += std::norm(rd(c, r, zero_doppler));

  int bin = options.range_bin;
  if (bin < 0) {
    if (options.min_range_bin < 0 || options.min_range_bin >= bins)
      throw Error("calibration: min_range_bin " + std::to_string(options.min_range_bin) + " is outside 0.." +
                  std::to_string(bins - 1));
    bin = options.min_range_bin;
    for (int r = options.min_range_bin; r < bins; ++r)
      if (power[r] > power[bin]) bin = r;
  } else if (bin >= bins) {
    throw Error("calibration: range bin " + std::to_string(bin) + " is outside 0.." + std::to_string(bins - 1));
  }

  std::vector<double> sorted = power;
  std::nth_element(sorted.begin(), sorted.begin() + bins / 2, sorted.end());
  const double median = sorted[bins / 2];

  const double az = options.azimuth_deg * kDeg, el = options.elevation_deg * kDeg;
  const double ux = std::sin(az) * std::cos(el), uy = std::sin(el), uz = -std::cos(az) * std::cos(el);
  const double lambda = radar.wavelength_m();
  const std::vector<VirtualChannel> va = radar.virtual_array();

  ChannelCalibration cal;
  cal.radar_name = radar.name;
  cal.range_bin = bin;
  cal.doppler_bin = zero_doppler;
  cal.azimuth_deg = options.azimuth_deg;
  cal.elevation_deg = options.elevation_deg;
  cal.peak_to_median_db = median > 0 ? 10.0 * std::log10(power[bin] / median) : 0.0;
  for (int c = 0; c < channels; ++c) {
    const cdouble x(rd(c, bin, zero_doppler).real(), rd(c, bin, zero_doppler).imag());
    if (!(std::abs(x) > 0.0) || !std::isfinite(std::abs(x)))
      throw Error("calibration: channel " + std::to_string(c) + " (tx " + std::to_string(va[c].tx) + ", rx " +
                  std::to_string(va[c].rx) + ") has no signal at range bin " + std::to_string(bin));
    const Vec3& p = va[c].position_m;
    const double steering_phase = -2.0 * kPi * (p[0] * ux + p[1] * uy + p[2] * uz) / lambda;
    cal.gains.push_back(x * std::polar(1.0, -steering_phase));
    cal.tx.push_back(va[c].tx);
    cal.rx.push_back(va[c].rx);
  }
  const cdouble ref = cal.gains[options.reference_channel];
  double mean_magnitude = 0.0;
  for (const cdouble& g : cal.gains) mean_magnitude += std::abs(g);
  mean_magnitude /= channels;
  const cdouble normaliser = std::polar(1.0 / mean_magnitude, -std::arg(ref));
  for (cdouble& g : cal.gains) g *= normaliser;
  return cal;
}

void check_calibration_matches(const ChannelCalibration& cal, const RadarConfig& radar) {
  const std::vector<VirtualChannel> va = radar.virtual_array();
  if (cal.radar_name != radar.name)
    throw Error("calibration was made for radar '" + cal.radar_name + "', not for radar '" + radar.name + "'");
  if (cal.channels() != va.size())
    throw Error("calibration for radar '" + cal.radar_name + "' holds " + std::to_string(cal.channels()) +
                " channels, but radar '" + radar.name + "' has " + std::to_string(va.size()));
  for (std::size_t c = 0; c < va.size(); ++c)
    if (cal.tx[c] != va[c].tx || cal.rx[c] != va[c].rx)
      throw Error("calibration for radar '" + cal.radar_name + "': channel " + std::to_string(c) + " is tx " +
                  std::to_string(cal.tx[c]) + " rx " + std::to_string(cal.rx[c]) + ", but radar '" + radar.name +
                  "' has tx " + std::to_string(va[c].tx) + " rx " + std::to_string(va[c].rx) + " there");
}

void apply_channel_calibration(Array3<cfloat>& cube, const ChannelCalibration& cal) {
  if (cube.dim(0) != cal.channels())
    throw Error("calibration for radar '" + cal.radar_name + "' holds " + std::to_string(cal.channels()) +
                " channels, but the cube has " + std::to_string(cube.dim(0)));
  const std::size_t plane = cube.dim(1) * cube.dim(2);
  for (std::size_t c = 0; c < cal.channels(); ++c) {
    const cdouble inv = 1.0 / cal.gains[c];
    const cfloat k(static_cast<float>(inv.real()), static_cast<float>(inv.imag()));
    cfloat* p = cube.plane(c);
    for (std::size_t i = 0; i < plane; ++i) p[i] *= k;
  }
}

std::string channel_calibration_to_json(const ChannelCalibration& cal) {
  json j;
  j["format"] = "r2s2-channel-calibration";
  j["format_version"] = kCalibrationFormatVersion;
  j["radar"] = cal.radar_name;
  j["reflector"] = {{"range_bin", cal.range_bin},         {"doppler_bin", cal.doppler_bin},
                    {"azimuth_deg", cal.azimuth_deg},     {"elevation_deg", cal.elevation_deg},
                    {"peak_to_median_db", cal.peak_to_median_db}, {"source", cal.source}};
  json ch = json::array();
  for (std::size_t c = 0; c < cal.channels(); ++c)
    ch.push_back({{"tx", cal.tx[c]}, {"rx", cal.rx[c]}, {"magnitude", std::abs(cal.gains[c])},
                  {"phase_deg", cal.phase_deg(c)}});
  j["channels"] = ch;
  return j.dump(2) + "\n";
}

ChannelCalibration channel_calibration_from_json(const std::string& text, const std::string& source) {
  json doc = detail::parse_json(text, source);
  ObjectReader top(doc, source, "");
  if (top.get<std::string>("format") != "r2s2-channel-calibration")
    top.fail("format", "must be \"r2s2-channel-calibration\"");
  const int version = top.get<int>("format_version");
  if (version != kCalibrationFormatVersion)
    top.fail("format_version", "is " + std::to_string(version) + "; this build reads version " +
                                   std::to_string(kCalibrationFormatVersion));
  ChannelCalibration cal;
  cal.radar_name = top.get<std::string>("radar");
  {
    ObjectReader r = top.child("reflector");
    cal.range_bin = r.get<int>("range_bin");
    cal.doppler_bin = r.get<int>("doppler_bin");
    cal.azimuth_deg = r.get<double>("azimuth_deg");
    cal.elevation_deg = r.get<double>("elevation_deg");
    cal.peak_to_median_db = r.get_or<double>("peak_to_median_db", 0.0);
    cal.source = r.get_or<std::string>("source", "");
    r.finish();
  }
  const json& list = top.raw("channels");
  if (!list.is_array() || list.empty()) top.fail("channels", "must be a non-empty array");
  for (std::size_t i = 0; i < list.size(); ++i) {
    ObjectReader c(list[i], source, "channels[" + std::to_string(i) + "]");
    cal.tx.push_back(c.get<int>("tx"));
    cal.rx.push_back(c.get<int>("rx"));
    const double magnitude = c.get<double>("magnitude");
    if (!(magnitude > 0.0)) c.fail("magnitude", "must be positive (a zero gain cannot be divided out)");
    cal.gains.push_back(std::polar(magnitude, c.get<double>("phase_deg") * kDeg));
    c.finish();
  }
  top.finish();
  return cal;
}

ChannelCalibration load_channel_calibration(const std::string& path) {
  return channel_calibration_from_json(read_text_file(path), path);
}

void save_channel_calibration(const ChannelCalibration& cal, const std::string& path) {
  if (cal.gains.empty() || cal.tx.size() != cal.gains.size() || cal.rx.size() != cal.gains.size())
    throw Error(path + ": calibration has inconsistent channel lists");
  write_text_atomic(path, channel_calibration_to_json(cal));
}

}  // namespace r2s2
