// Accuracy of TDM disambiguation (bench/tdm/alias_share.sh).
//
//   bench_tdm DATASET [MIN_COHERENCE ...]     against the simulator's paths
//   bench_tdm --points RADAR.json             on closed-form point targets, per SNR
//
// --points: per per-channel cell SNR, 8 cubes of 8 point targets (aliases -1, 0, +1 in turn, azimuths -50..41
// deg, Doppler bins away from the edges) in unit noise; prints one JSON line per SNR with the share of targets
// whose strongest cell got the right hypothesis, and the same share among the targets above the power gate.
//
// DATASET must hold frames/NNNNNN.paths.json (r2s2 dataset with output.paths). Each path lands in the
// range-Doppler cell of its beat frequency and measured (wrapped) Doppler, with its true alias k; a signal
// cell (> 10 dB above the noise) has a clear truth when one class k mod N_tx holds >= 80 % of the path power
// landing in it. For each min_coherence, prints one JSON line: the share of clear-truth cells given the right
// hypothesis, of unaliased ones given a nonzero one, and of aliased ones given the right one or left at 0.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "r2s2/core/constants.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/core/tdm.h"
#include "r2s2/core/window.h"

namespace {

constexpr double kSignalOverNoiseDb = 10.0;  // signal cells, as tdm_alias_stats
constexpr double kClearTruthShare = 0.8;     // power share of the dominant alias class for a clear truth

struct Counts {
  long clear = 0, right = 0, unaliased = 0, unaliased_nonzero = 0, aliased = 0, aliased_right = 0, aliased_zero = 0;
};


// Cell amplitude and noise gains of the default (Hann) range-Doppler processing, for a given per-channel SNR.
double amplitude_for_snr(const r2s2::RadarConfig& cfg, double snr_db) {
  auto sum_sq = [](const std::vector<float>& w) {
    double s = 0;
    for (float v : w) s += static_cast<double>(v) * v;
    return s;
  };
  const int S = cfg.waveform.samples_per_chirp, D = cfg.waveform.chirp_loops_per_frame;
  const double noise = sum_sq(r2s2::make_window(r2s2::WindowSpec{r2s2::WindowKind::Hann}, S)) *
                       sum_sq(r2s2::make_window(r2s2::WindowSpec{r2s2::WindowKind::Hann}, D));
  const double tone = (cfg.waveform.sampling == r2s2::Sampling::Real ? 0.5 : 1.0) * S * D;
  return std::sqrt(std::pow(10.0, snr_db / 10.0) * noise) / tone;
}

int point_targets(const std::string& radar_path) {
  using namespace r2s2;
  const RadarConfig cfg = load_radar_config(radar_path);
  const int N = cfg.num_tx_in_order(), D = cfg.waveform.chirp_loops_per_frame, S = cfg.waveform.samples_per_chirp;
  const double vres = cfg.velocity_resolution_mps(), vmax = cfg.max_velocity_mps();
  const RangeDopplerProcessor proc(cfg);
  const double gate = std::pow(10.0, TdmDisambiguationOptions{}.gate_db / 10.0);
  for (double snr : {0.0, 3.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0}) {
    int right = 0, total = 0, above = 0, above_right = 0;
    for (int trial = 0; trial < 8; ++trial) {
      std::vector<PointScatterer> ts;
      std::vector<int> ks;
      for (int i = 0; i < 8; ++i) {
        PointScatterer t;
        t.range_m = cfg.max_range_m() * (0.1 + 0.1 * i);
        const int k = (trial + i) % 3 - 1;
        t.velocity_mps = ((i * 5) % (D - 4) - D / 2 + 2) * vres + 2 * vmax * k;
        t.azimuth_rad = (-50 + 13.0 * ((i * 3 + trial) % 8)) * kPi / 180;
        t.amplitude = amplitude_for_snr(cfg, snr);
        t.phase_rad = i;
        ts.push_back(t);
        ks.push_back(k);
      }
      PointTargetCubeOptions po;
      po.noise_power = 1;
      po.seed = static_cast<std::uint64_t>(100 + trial);
      TdmDisambiguationSummary s;
      const RangeDopplerCube rd = proc.process(point_target_cube(cfg, ts, po), &s);
      const double mid = 0.5 * D * cfg.loop_period_s();
      for (std::size_t i = 0; i < ts.size(); ++i) {
        const PointScatterer& t = ts[i];
        const double beat = 2 * cfg.waveform.chirp_slope_hz_per_s * (t.range_m + t.velocity_mps * mid) / kSpeedOfLight +
                            2 * t.velocity_mps / cfg.wavelength_m();
        const int rb = static_cast<int>(std::lround(beat / (cfg.waveform.sample_rate_hz / S)));
        const int db = ((static_cast<int>(std::lround(t.velocity_mps / vres)) % D + D) % D + D / 2) % D;
        double bp = -1;
        int br = rb, bd = db;
        for (int r = std::max(0, rb - 2); r <= std::min(static_cast<int>(rd.dim(1)) - 1, rb + 2); ++r)
          for (int d = db - 1; d <= db + 1; ++d) {
            const int dd = (d + D) % D;
            double p = 0;
            for (std::size_t c = 0; c < rd.dim(0); ++c)
              p += std::norm(rd(c, static_cast<std::size_t>(r), static_cast<std::size_t>(dd)));
            if (p > bp) bp = p, br = r, bd = dd;
          }
        const bool ok = s.hypothesis(static_cast<std::size_t>(br), static_cast<std::size_t>(bd)) == ((ks[i] % N) + N) % N;
        ++total;
        right += ok;
        if (bp / static_cast<double>(rd.dim(0)) > gate * s.noise_power) {
          ++above;
          above_right += ok;
        }
      }
    }
    nlohmann::ordered_json out;
    out["radar"] = cfg.name;
    out["snr_db"] = snr;
    out["targets"] = total;
    out["right_share"] = static_cast<double>(right) / total;
    out["above_gate"] = above;
    out["above_gate_right_share"] = above ? nlohmann::json(static_cast<double>(above_right) / above) : nlohmann::json(nullptr);
    std::cout << out.dump() << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace r2s2;
  try {
    if (argc == 3 && std::string(argv[1]) == "--points") return point_targets(argv[2]);
    if (argc < 2) {
      std::cerr << "usage: bench_tdm DATASET [MIN_COHERENCE ...] | bench_tdm --points RADAR.json\n";
      return 2;
    }
    const std::string dir = argv[1];
    std::vector<double> thresholds;
    for (int i = 2; i < argc; ++i) thresholds.push_back(std::atof(argv[i]));
    if (thresholds.empty()) thresholds.push_back(TdmDisambiguationOptions{}.min_coherence);
    const DatasetManifest m = load_dataset_manifest(dir);
    const RadarConfig& cfg = m.radar;
    const int N = cfg.num_tx_in_order(), D = cfg.waveform.chirp_loops_per_frame;
    const double vres = cfg.velocity_resolution_mps(), vmax = cfg.max_velocity_mps();
    const double bin_hz = cfg.waveform.sample_rate_hz / cfg.waveform.samples_per_chirp;
    const double mid_s = 0.5 * D * cfg.loop_period_s();
    for (double coh : thresholds) {
      RangeDopplerOptions o;
      o.disambiguation.min_coherence = coh;
      RangeDopplerProcessor proc(cfg, o);
      Counts n;
      for (const DatasetFrame& f : m.frames) {
        TdmDisambiguationSummary s;
        const RangeDopplerCube rd = proc.process(read_dataset_frame(dir, m, f.index), &s);
        const int R = static_cast<int>(rd.dim(1));
        std::vector<double> power(static_cast<std::size_t>(R) * D * N, 0.0);
        std::string paths = dataset_frame_path(dir, f.index);
        paths = paths.substr(0, paths.size() - std::string(".adc.npy").size()) + ".paths.json";
        const nlohmann::json j = nlohmann::json::parse(read_text_file(paths));
        for (const auto& p : j.at("paths")) {
          const double range = p.at("range_m").get<double>(), v = p.at("radial_velocity_mps").get<double>();
          const double beat = 2 * cfg.waveform.chirp_slope_hz_per_s * (range + v * mid_s) / kSpeedOfLight +
                              2 * v / cfg.wavelength_m();
          const int rb = static_cast<int>(std::lround(beat / bin_hz));
          if (rb < 0 || rb >= R) continue;
          int k = static_cast<int>(std::floor((v + vmax) / (2 * vmax)));
          int db = static_cast<int>(std::lround((v - 2 * vmax * k) / vres)) + D / 2;
          if (db >= D) db -= D, ++k;
          const int cls = ((k % N) + N) % N;
          power[(static_cast<std::size_t>(rb) * D + db) * N + cls] += p.at("power_w").get<double>();
        }
        const double threshold = median_noise_power(rd) * std::pow(10.0, kSignalOverNoiseDb / 10.0);
        for (int r = 0; r < R; ++r)
          for (int d = 0; d < D; ++d) {
            double p = 0;
            for (std::size_t c = 0; c < rd.dim(0); ++c) p += std::norm(rd(c, r, d));
            if (!(p / static_cast<double>(rd.dim(0)) > threshold)) continue;
            const double* w = &power[(static_cast<std::size_t>(r) * D + d) * N];
            double total = 0, best = 0;
            int truth = 0;
            for (int h = 0; h < N; ++h) {
              total += w[h];
              if (w[h] > best) best = w[h], truth = h;
            }
            if (!(total > 0) || best < kClearTruthShare * total) continue;
            const int h = s.applied ? s.hypothesis(r, d) : 0;
            ++n.clear;
            n.right += h == truth;
            if (truth == 0) {
              ++n.unaliased;
              n.unaliased_nonzero += h != 0;
            } else {
              ++n.aliased;
              n.aliased_right += h == truth;
              n.aliased_zero += h == 0;
            }
          }
      }
      auto share = [](long a, long b) { return b ? nlohmann::json(static_cast<double>(a) / static_cast<double>(b)) : nlohmann::json(nullptr); };
      nlohmann::ordered_json out;
      out["radar"] = cfg.name;
      out["frames"] = m.frames.size();
      out["min_coherence"] = coh;
      out["clear_truth_cells"] = n.clear;
      out["right_share"] = share(n.right, n.clear);
      out["unaliased_cells"] = n.unaliased;
      out["unaliased_given_nonzero_share"] = share(n.unaliased_nonzero, n.unaliased);
      out["aliased_cells"] = n.aliased;
      out["aliased_right_share"] = share(n.aliased_right, n.aliased);
      out["aliased_left_at_zero_share"] = share(n.aliased_zero, n.aliased);
      std::cout << out.dump() << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_tdm: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
