// TDM-MIMO Doppler-alias disambiguation per cell (tdm.h) and the alias statistics.
#include "r2s2/core/constants.h"
#include "r2s2/core/tdm.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

namespace {

// Cells per batched FFT call: one fixed shape, so one cached plan serves every row.
constexpr int kBatch = 16;

int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

}  // namespace

double median_noise_power(const RangeDopplerCube& rd) {
  if (rd.empty()) return 0.0;
  std::vector<float> p(rd.size());
  for (std::size_t i = 0; i < rd.size(); ++i) p[i] = std::norm(rd.data()[i]);
  const std::size_t mid = p.size() / 2;
  std::nth_element(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(mid), p.end());
  return static_cast<double>(p[mid]) / kLn2;
}

namespace {

// An element of the coherence test's aperture.
struct ApertureElement {
  int channel = 0, index = 0, slot = 0;  // virtual channel, grid position (ULA spacings from the first), TDM slot
};

struct Aperture {
  std::vector<ApertureElement> elements;
  int span = 0;                 // grid positions covered (FFT length lower bound)
  std::vector<char> testable;   // per hypothesis: distinguishable from every lower one
};

// The aperture of the coherence test: the azimuth ULA, plus (all_channels) every other virtual channel whose
// x lies on the ULA's grid, whatever its height. At elevation ~0 a raised element sees the phase of the ULA
// element below it, so co-located pairs from different slots check the hypothesis directly.
Aperture coherence_aperture(const std::vector<VirtualChannel>& va, const UniformLine& ula, bool all_channels, int N) {
  Aperture a;
  const double x0 = va[static_cast<std::size_t>(ula.channels.front())].position_m[0];
  auto on_grid = [&](std::size_t c, int& index) {
    if (ula.spacing_m <= 0) return false;
    const double q = (va[c].position_m[0] - x0) / ula.spacing_m;
    index = static_cast<int>(std::lround(q));
    constexpr double kGridTolerance = 1e-3;  // of a spacing: positions in the JSON carry ~1e-9 m rounding
    return index >= 0 && std::abs(q - index) < kGridTolerance;
  };
  for (std::size_t n = 0; n < ula.channels.size(); ++n) {
    const std::size_t c = static_cast<std::size_t>(ula.channels[n]);
    a.elements.push_back({static_cast<int>(c), static_cast<int>(n), va[c].tdm_slot});
  }
  if (all_channels)
    for (std::size_t c = 0; c < va.size(); ++c) {
      int index = 0;
      if (std::find(ula.channels.begin(), ula.channels.end(), static_cast<int>(c)) == ula.channels.end() && on_grid(c, index))
        a.elements.push_back({static_cast<int>(c), index, va[c].tdm_slot});
    }
  for (const ApertureElement& e : a.elements) a.span = std::max(a.span, e.index + 1);
  // Hypotheses whose aperture phases differ from a lower one's by a constant only cannot be told apart: skip them.
  const auto& ap = a.elements;
  a.testable.assign(static_cast<std::size_t>(N), 1);
  for (int h = 1; h < N; ++h)
    for (int g = 0; g < h && a.testable[static_cast<std::size_t>(h)]; ++g) {
      bool same = true;
      const int ref = ((h - g) * ap[0].slot) % N;
      for (std::size_t n = 1; n < ap.size() && same; ++n) same = ((h - g) * ap[n].slot) % N == ref;
      if (same) a.testable[static_cast<std::size_t>(h)] = 0;
    }
  return a;
}

// What one pass over range bins [r0, r1) shares (read-only) and accumulates per range bin.
struct RowPass {
  const Aperture& aperture;
  const std::vector<VirtualChannel>& va;
  const std::vector<std::vector<cfloat>>& rot;  // rot[h][slot] = exp(-j 2 pi h slot / N)
  const TdmDisambiguationOptions& options;
  int N = 0, P = 0;                              // Tx count, FFT length
  double gate = 0;                               // cell power gate
  std::vector<std::size_t>& decided;
  std::vector<std::size_t>& nonzero;
};

// Tests every hypothesis on the cells above the gate of range bins [r0, r1) with batched FFT beams, and removes
// the winning alias phase from coherent cells.
void disambiguate_rows(RangeDopplerCube& rd, TdmDisambiguationSummary& s, const RowPass& p, std::size_t r0, std::size_t r1) {
  const std::size_t C = rd.dim(0), D = rd.dim(2);
  const int P = p.P;
  const auto& ap = p.aperture.elements;
  std::vector<cfloat, AlignedAllocator<cfloat>> buf(static_cast<std::size_t>(kBatch) * P);
  std::vector<int> cells;
  std::vector<float> best(kBatch);
  std::vector<int> best_h(kBatch);
  FftLayout lay;
  lay.n = P;
  lay.howmany = kBatch;
  lay.in_dist = lay.out_dist = P;
  for (std::size_t r = r0; r < r1; ++r) {
    cells.clear();
    for (std::size_t d = 0; d < D; ++d) {
      double pw = 0;
      for (std::size_t c = 0; c < C; ++c) pw += std::norm(rd(c, r, d));
      if (pw / static_cast<double>(C) > p.gate) cells.push_back(static_cast<int>(d));
    }
    for (std::size_t b0 = 0; b0 < cells.size(); b0 += kBatch) {
      const std::size_t nb = std::min<std::size_t>(kBatch, cells.size() - b0);
      std::fill(best.begin(), best.end(), -1.0f);
      std::fill(best_h.begin(), best_h.end(), 0);
      for (int h = 0; h < p.N; ++h) {
        if (!p.aperture.testable[static_cast<std::size_t>(h)]) continue;
        std::fill(buf.begin(), buf.end(), cfloat(0, 0));
        for (std::size_t i = 0; i < nb; ++i)
          for (const ApertureElement& e : ap)
            buf[i * P + static_cast<std::size_t>(e.index)] +=
                rd(static_cast<std::size_t>(e.channel), r, static_cast<std::size_t>(cells[b0 + i])) *
                p.rot[static_cast<std::size_t>(h)][static_cast<std::size_t>(e.slot)];
        fft_c2c(buf.data(), buf.data(), lay);
        for (std::size_t i = 0; i < nb; ++i) {
          float peak = 0;
          for (int k = 0; k < P; ++k) peak = std::max(peak, std::norm(buf[i * P + static_cast<std::size_t>(k)]));
          if (peak > best[i]) best[i] = peak, best_h[i] = h;  // strict: ties keep the lower hypothesis
        }
      }
      for (std::size_t i = 0; i < nb; ++i) {
        const std::size_t d = static_cast<std::size_t>(cells[b0 + i]);
        // Coherence in [0, 1]: the best beam's share of the aperture energy (Cauchy-Schwarz bound).
        double energy = 0;
        for (const ApertureElement& e : ap) energy += std::norm(rd(static_cast<std::size_t>(e.channel), r, d));
        const bool coherent = best[i] >= p.options.min_coherence * static_cast<double>(ap.size()) * energy;
        const int h = coherent ? best_h[i] : 0;
        s.hypothesis(r, d) = static_cast<std::uint8_t>(h);
        if (!coherent) continue;
        ++p.decided[r];
        if (h == 0) continue;
        ++p.nonzero[r];
        for (std::size_t c = 0; c < C; ++c)
          rd(c, r, d) *= p.rot[static_cast<std::size_t>(h)][static_cast<std::size_t>(p.va[c].tdm_slot)];
      }
    }
  }
}

}  // namespace

TdmDisambiguationSummary disambiguate_tdm(RangeDopplerCube& rd, const RadarConfig& radar,
                                          const TdmDisambiguationOptions& options) {
  const int N = radar.num_tx_in_order();
  const std::size_t C = static_cast<std::size_t>(radar.num_virtual_channels());
  if (rd.dim(0) != C)
    throw Error("TDM disambiguation: cube has " + std::to_string(rd.dim(0)) + " channels but radar '" + radar.name +
                "' has " + std::to_string(C));
  if (!std::isfinite(options.gate_db)) throw Error("TDM disambiguation: gate_db must be finite");
  if (!(options.min_coherence >= 0 && options.min_coherence <= 1))
    throw Error("TDM disambiguation: min_coherence must lie in [0, 1]");
  if (options.fft_bins < 1) throw Error("TDM disambiguation: fft_bins must be at least 1");
  if (options.threads < 0) throw Error("TDM disambiguation: threads must be >= 0");
  TdmDisambiguationSummary s;
  s.tx_count = N;
  if (N < 2) return s;

  const std::vector<VirtualChannel> va = radar.virtual_array();
  const UniformLine ula = radar.azimuth_ula();
  if (ula.channels.size() < 2) return s;
  const Aperture aperture = coherence_aperture(va, ula, options.all_channels, N);
  if (std::count(aperture.testable.begin() + 1, aperture.testable.end(), 1) == 0) return s;
  s.applied = true;

  const std::size_t R = rd.dim(1), D = rd.dim(2);
  s.hypothesis = Array2<std::uint8_t>(R, D, 0);
  s.noise_power = median_noise_power(rd);
  // rot[h][slot] = exp(-j 2 pi h slot / N): removes hypothesis h.
  std::vector<std::vector<cfloat>> rot(static_cast<std::size_t>(N), std::vector<cfloat>(static_cast<std::size_t>(N)));
  for (int h = 0; h < N; ++h)
    for (int sl = 0; sl < N; ++sl)
      rot[static_cast<std::size_t>(h)][static_cast<std::size_t>(sl)] =
          std::polar(1.0f, static_cast<float>(-2.0 * kPi * ((h * sl) % N) / N));
  std::vector<std::size_t> decided(R, 0), nonzero(R, 0);
  const RowPass pass{aperture, va, rot, options, N, std::max(options.fft_bins, aperture.span),
                     s.noise_power * std::pow(10.0, options.gate_db / 10.0), decided, nonzero};
  parallel_for(R, options.threads, [&](std::size_t r0, std::size_t r1) { disambiguate_rows(rd, s, pass, r0, r1); });
  for (std::size_t r = 0; r < R; ++r) {
    s.decided_cells += decided[r];
    s.nonzero_cells += nonzero[r];
  }
  return s;
}

int tdm_doppler_alias(const RadarConfig& radar, int doppler_bin, int hypothesis) {
  const int N = radar.num_tx_in_order(), D = radar.waveform.chirp_loops_per_frame;
  if (hypothesis < 0 || hypothesis >= std::max(N, 1))
    throw Error("TDM alias: hypothesis " + std::to_string(hypothesis) + " is outside 0.." + std::to_string(N - 1));
  // In units of the Doppler span 2 v_max: the bin sits at a in [-1/2, 1/2); pick k = h - N m with
  // a + k in [-N/2, N/2). In integers: a D = bin - D/2 (RadarConfig::velocity_of_bin).
  const int twice_aD = 2 * (doppler_bin - D / 2);
  const int m = floor_div(twice_aD + 2 * hypothesis * D + N * D, 2 * N * D);
  return hypothesis - N * m;
}

double tdm_velocity_mps(const RadarConfig& radar, int doppler_bin, int hypothesis) {
  return radar.velocity_of_bin(doppler_bin) +
         2.0 * radar.max_velocity_mps() * tdm_doppler_alias(radar, doppler_bin, hypothesis);
}

void apply_tdm_velocities(std::vector<Detection>& detections, const Array2<std::uint8_t>& hypothesis,
                          const RadarConfig& radar) {
  for (Detection& d : detections) {
    if (d.range_bin < 0 || d.doppler_bin < 0 || static_cast<std::size_t>(d.range_bin) >= hypothesis.rows() ||
        static_cast<std::size_t>(d.doppler_bin) >= hypothesis.cols())
      throw Error("TDM velocities: detection cell (" + std::to_string(d.range_bin) + ", " +
                  std::to_string(d.doppler_bin) + ") lies outside the hypothesis map");
    const int h = hypothesis(static_cast<std::size_t>(d.range_bin), static_cast<std::size_t>(d.doppler_bin));
    d.doppler_alias = tdm_doppler_alias(radar, d.doppler_bin, h);
    d.velocity_mps = tdm_velocity_mps(radar, d.doppler_bin, h);
  }
}

double TdmAliasStats::share() const {
  return signal_cells ? static_cast<double>(nonzero_cells) / static_cast<double>(signal_cells)
                      : std::numeric_limits<double>::quiet_NaN();
}

void TdmAliasStats::add(const TdmAliasStats& o) {
  if (o.signal_threshold_db != signal_threshold_db)
    throw Error("TDM alias stats: cannot add counts made with signal thresholds " + std::to_string(signal_threshold_db) +
                " and " + std::to_string(o.signal_threshold_db) + " dB");
  frames += o.frames;
  cells += o.cells;
  signal_cells += o.signal_cells;
  nonzero_cells += o.nonzero_cells;
  zero_doppler_signal_cells += o.zero_doppler_signal_cells;
  zero_doppler_nonzero_cells += o.zero_doppler_nonzero_cells;
}

TdmAliasStats tdm_alias_stats(const RangeDopplerCube& rd, const Array2<std::uint8_t>& hypothesis,
                              double signal_threshold_db) {
  if (!std::isfinite(signal_threshold_db)) throw Error("TDM alias stats: signal threshold must be finite");
  const std::size_t C = rd.dim(0), R = rd.dim(1), D = rd.dim(2);
  if (hypothesis.size() != 0 && (hypothesis.rows() != R || hypothesis.cols() != D))
    throw Error("TDM alias stats: hypothesis map (" + std::to_string(hypothesis.rows()) + ", " +
                std::to_string(hypothesis.cols()) + ") does not match the cube's (" + std::to_string(R) + ", " +
                std::to_string(D) + ") cells");
  TdmAliasStats st;
  st.signal_threshold_db = signal_threshold_db;
  st.frames = 1;
  st.cells = R * D;
  const double threshold = median_noise_power(rd) * std::pow(10.0, signal_threshold_db / 10.0);
  for (std::size_t r = 0; r < R; ++r)
    for (std::size_t d = 0; d < D; ++d) {
      double p = 0;
      for (std::size_t c = 0; c < C; ++c) p += std::norm(rd(c, r, d));
      if (!(p / static_cast<double>(C) > threshold)) continue;
      const bool nonzero = hypothesis.size() != 0 && hypothesis(r, d) != 0;
      const bool zero_doppler = d + 1 >= D / 2 && d <= D / 2 + 1;
      ++st.signal_cells;
      st.nonzero_cells += nonzero;
      st.zero_doppler_signal_cells += zero_doppler;
      st.zero_doppler_nonzero_cells += zero_doppler && nonzero;
    }
  return st;
}

std::string tdm_alias_stats_to_json(const TdmAliasStats& s) {
  nlohmann::ordered_json j;
  j["frames"] = s.frames;
  j["cells"] = s.cells;
  j["signal_cells"] = s.signal_cells;
  j["nonzero_cells"] = s.nonzero_cells;
  j["zero_doppler_signal_cells"] = s.zero_doppler_signal_cells;
  j["zero_doppler_nonzero_cells"] = s.zero_doppler_nonzero_cells;
  j["signal_threshold_db"] = s.signal_threshold_db;
  const double share = s.share();
  j["nonzero_share"] = std::isfinite(share) ? nlohmann::ordered_json(share) : nlohmann::ordered_json(nullptr);
  return j.dump(2) + "\n";
}

}  // namespace r2s2
