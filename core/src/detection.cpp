// Target detection (detection.h): CFAR on the range-Doppler power, peak grouping and angle estimates.
#include "r2s2/core/constants.h"
#include "r2s2/core/detection.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

namespace {

std::string shape_text(std::size_t a, std::size_t b, std::size_t c) {
  return "(" + std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c) + ")";
}
}  // namespace

Array2<std::uint8_t> local_peak_mask(const Array2<float>& power, const Array2<std::uint8_t>& detected) {
  if (power.rows() != detected.rows() || power.cols() != detected.cols())
    throw Error("peak grouping: power map is " + std::to_string(power.rows()) + " x " + std::to_string(power.cols()) +
                " but the detection mask is " + std::to_string(detected.rows()) + " x " + std::to_string(detected.cols()));
  const long R = static_cast<long>(power.rows()), D = static_cast<long>(power.cols());
  Array2<std::uint8_t> peaks(power.rows(), power.cols(), 0);
  for (long r = 0; r < R; ++r)
    for (long d = 0; d < D; ++d) {
      if (!detected(r, d)) continue;
      const float p = power(r, d);
      bool peak = true;
      for (long dr = -1; dr <= 1 && peak; ++dr) {
        const long nr = r + dr;
        if (nr < 0 || nr >= R) continue;
        for (long dd = -1; dd <= 1; ++dd) {
          if (dr == 0 && dd == 0) continue;
          const long nd = ((d + dd) % D + D) % D;
          if (nr == r && nd == d) continue;  // a 1- or 2-bin Doppler axis wraps onto the cell itself
          const float q = power(nr, nd);
          const bool earlier = nr < r || (nr == r && nd < d);
          if (q > p || (earlier && q == p)) {
            peak = false;
            break;
          }
        }
      }
      peaks(r, d) = peak ? 1 : 0;
    }
  return peaks;
}

std::vector<Detection> detect_targets(const RangeDopplerCube& rd, const RadarConfig& radar,
                                      const AngleEstimator& estimator, const DetectionOptions& options) {
  const std::size_t C = static_cast<std::size_t>(radar.num_virtual_channels());
  const std::size_t R = static_cast<std::size_t>(radar.range_bins());
  const std::size_t D = static_cast<std::size_t>(radar.waveform.chirp_loops_per_frame);
  if (rd.dim(0) != C || rd.dim(1) != R || rd.dim(2) != D)
    throw Error("detection: range-Doppler cube has shape " + shape_text(rd.dim(0), rd.dim(1), rd.dim(2)) +
                " but radar '" + radar.name + "' gives (virtual channels, range bins, Doppler bins) = " +
                shape_text(C, R, D));
  if (!estimator) throw Error("detection: no angle estimator given");
  if (options.max_targets_per_cell < 1)
    throw Error("detection: max_targets_per_cell must be >= 1, got " + std::to_string(options.max_targets_per_cell));

  const Array2<float> power = range_doppler_power(rd, options.threads);
  CfarOptions cfar = options.cfar;
  cfar.looks = static_cast<int>(C);  // each channel adds one exponential look of the receiver noise
  cfar.threads = options.threads;
  const CfarResult found = cfar_2d(power, cfar);
  const Array2<std::uint8_t> keep = options.group_peaks ? local_peak_mask(power, found.detected) : found.detected;

  struct Cell {
    std::size_t r, d;
  };
  std::vector<Cell> cells;
  for (std::size_t r = 0; r < R; ++r)
    for (std::size_t d = 0; d < D; ++d)
      if (keep(r, d)) cells.push_back({r, d});

  std::vector<std::vector<double>> azimuths(cells.size());
  parallel_for(cells.size(), options.threads, [&](std::size_t i0, std::size_t i1) {
    std::vector<cfloat> values(C);
    for (std::size_t i = i0; i < i1; ++i) {
      for (std::size_t ch = 0; ch < C; ++ch) values[ch] = rd(ch, cells[i].r, cells[i].d);
      azimuths[i] = estimator(values);
    }
  });

  std::vector<Detection> out;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const Cell& c = cells[i];
    const std::size_t n = std::min(azimuths[i].size(), static_cast<std::size_t>(options.max_targets_per_cell));
    for (std::size_t t = 0; t < n; ++t) {
      const double az = azimuths[i][t];
      if (!std::isfinite(az))
        throw Error("detection: the angle estimator returned a non-finite azimuth at range bin " +
                    std::to_string(c.r) + ", Doppler bin " + std::to_string(c.d));
      Detection det;
      det.range_bin = static_cast<int>(c.r);
      det.doppler_bin = static_cast<int>(c.d);
      det.range_m = radar.range_of_bin(static_cast<double>(c.r));
      det.velocity_mps = radar.velocity_of_bin(static_cast<double>(c.d));
      det.azimuth_deg = az * 180.0 / kPi;
      det.x_m = det.range_m * std::sin(az);
      det.y_m = det.range_m * std::cos(az);
      const double p = power(c.r, c.d), noise = found.noise(c.r, c.d);
      det.power_db = 10.0 * std::log10(p);
      det.snr_db = noise > 0.0 ? 10.0 * std::log10(p / noise) : std::numeric_limits<double>::infinity();
      out.push_back(det);
    }
  }
  return out;
}

std::string detections_to_json(const std::vector<Detection>& detections) {
  nlohmann::ordered_json array = nlohmann::ordered_json::array();
  for (const Detection& d : detections) {
    nlohmann::ordered_json o;
    o["range_bin"] = d.range_bin;
    o["doppler_bin"] = d.doppler_bin;
    o["range_m"] = d.range_m;
    o["azimuth_deg"] = d.azimuth_deg;
    o["x_m"] = d.x_m;
    o["y_m"] = d.y_m;
    o["velocity_mps"] = d.velocity_mps;
    o["doppler_alias"] = d.doppler_alias;
    o["snr_db"] = d.snr_db;
    o["power_db"] = d.power_db;
    array.push_back(o);
  }
  return array.dump(2) + "\n";
}

}  // namespace r2s2
