// Range and Doppler FFTs with TDM compensation and disambiguation (range_doppler.h).
#include "r2s2/core/constants.h"
#include "r2s2/core/range_doppler.h"

#include <cmath>
#include <string>
#include <vector>

#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

namespace {
std::string shape_text(std::size_t a, std::size_t b, std::size_t c) {
  return "(" + std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c) + ")";
}

// Per-Doppler-bin phase exp(-j 2 pi f_D slot T_chirp) that undoes transmitter `slot`'s TDM delay.
std::vector<cfloat> tdm_rotation(const RadarConfig& radar, int slot, int doppler_bins) {
  const double tc = radar.chirp_period_s(), tl = radar.loop_period_s();
  std::vector<cfloat> rot(static_cast<std::size_t>(doppler_bins));
  for (int k = 0; k < doppler_bins; ++k) {
    const double fd = (k - doppler_bins / 2) / (doppler_bins * tl);
    rot[static_cast<std::size_t>(k)] = std::polar(1.0f, static_cast<float>(-2.0 * kPi * fd * slot * tc));
  }
  return rot;
}
}  // namespace

struct RangeDopplerProcessor::Impl {
  RadarConfig radar;
  RangeDopplerOptions options;
  int channels = 0, chirps = 0, samples = 0, range_bins = 0;
  bool real = false;
  std::vector<float> range_window;    // per sample
  std::vector<float> doppler_window;  // per chirp, with (-1)^m folded in when chirps is even (fftshift)
  bool shift_by_modulation = false;
  std::vector<std::vector<cfloat>> tdm_rotation;  // per channel; empty when it needs none (slot 0 or disabled)
};

RangeDopplerProcessor::RangeDopplerProcessor(const RadarConfig& radar, const RangeDopplerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  radar.validate();
  if (options.disambiguate_tdm &&
      (!std::isfinite(options.disambiguation.gate_db) || options.disambiguation.fft_bins < 1 ||
       !(options.disambiguation.min_coherence >= 0 && options.disambiguation.min_coherence <= 1)))
    throw Error("range-Doppler: TDM disambiguation needs a finite gate_db, fft_bins >= 1 and min_coherence in [0, 1]");
  if (!options.channel_calibration.empty()) {
    if (options.channel_calibration.size() != static_cast<std::size_t>(radar.num_virtual_channels()))
      throw Error("range-Doppler: channel_calibration has " + std::to_string(options.channel_calibration.size()) +
                  " factors but radar '" + radar.name + "' has " + std::to_string(radar.num_virtual_channels()) +
                  " virtual channels");
    for (const cfloat& f : options.channel_calibration)
      if (!std::isfinite(f.real()) || !std::isfinite(f.imag()) || f == cfloat(0, 0))
        throw Error("range-Doppler: channel_calibration holds a zero or non-finite factor");
  }
  Impl& m = *impl_;
  m.radar = radar;
  m.options = options;
  m.channels = radar.num_virtual_channels();
  m.chirps = radar.waveform.chirp_loops_per_frame;
  m.samples = radar.waveform.samples_per_chirp;
  m.real = radar.waveform.sampling == Sampling::Real;
  m.range_bins = radar.range_bins();
  m.range_window = make_window(options.range_window, m.samples);
  m.doppler_window = make_window(options.doppler_window, m.chirps);
  // Multiplying chirp m by (-1)^m moves the spectrum by N/2 bins: an fftshift at no cost (even N only).
  m.shift_by_modulation = (m.chirps % 2) == 0;
  if (m.shift_by_modulation)
    for (int c = 0; c < m.chirps; ++c)
      if (c % 2) m.doppler_window[c] = -m.doppler_window[c];
  // TDM compensation is applied per channel right after its Doppler FFT, while the plane is in cache.
  m.tdm_rotation.resize(static_cast<std::size_t>(m.channels));
  if (options.compensate_tdm && radar.num_tx_in_order() > 1) {
    const std::vector<VirtualChannel> va = radar.virtual_array();
    for (std::size_t ch = 0; ch < va.size(); ++ch)
      if (va[ch].tdm_slot != 0) m.tdm_rotation[ch] = tdm_rotation(radar, va[ch].tdm_slot, m.chirps);
  }
}

RangeDopplerProcessor::~RangeDopplerProcessor() = default;
const RadarConfig& RangeDopplerProcessor::radar() const { return impl_->radar; }
const RangeDopplerOptions& RangeDopplerProcessor::options() const { return impl_->options; }
int RangeDopplerProcessor::range_bins() const { return impl_->range_bins; }
int RangeDopplerProcessor::doppler_bins() const { return impl_->chirps; }

RangeDopplerCube RangeDopplerProcessor::process(const AdcCube& adc, TdmDisambiguationSummary* tdm) const {
  RangeDopplerCube out(impl_->channels, impl_->range_bins, impl_->chirps);
  process_into(adc, out, tdm);
  return out;
}

void RangeDopplerProcessor::process_into(const AdcCube& adc, RangeDopplerCube& out, TdmDisambiguationSummary* tdm) const {
  const Impl& m = *impl_;
  if (adc.dim(0) != static_cast<std::size_t>(m.channels) || adc.dim(1) != static_cast<std::size_t>(m.chirps) ||
      adc.dim(2) != static_cast<std::size_t>(m.samples))
    throw Error("range-Doppler: ADC cube has shape " + shape_text(adc.dim(0), adc.dim(1), adc.dim(2)) + " but radar '" +
                m.radar.name + "' needs (virtual channels, chirps, samples) = " +
                shape_text(m.channels, m.chirps, m.samples));
  if (out.dim(0) != static_cast<std::size_t>(m.channels) || out.dim(1) != static_cast<std::size_t>(m.range_bins) ||
      out.dim(2) != static_cast<std::size_t>(m.chirps))
    out = RangeDopplerCube(m.channels, m.range_bins, m.chirps);

  const int S = m.samples, M = m.chirps, R = m.range_bins;
  const int spec_len = m.real ? S / 2 + 1 : S;  // range FFT output per chirp
  const bool fold_doppler = !m.options.remove_static_clutter;  // Doppler weights can be applied before the range FFT

  parallel_for(static_cast<std::size_t>(m.channels), m.options.threads, [&](std::size_t c0, std::size_t c1) {
    std::vector<float, AlignedAllocator<float>> real_in(m.real ? static_cast<std::size_t>(M) * S : 0);
    std::vector<cfloat, AlignedAllocator<cfloat>> spec(static_cast<std::size_t>(M) * spec_len);
    std::vector<cfloat, AlignedAllocator<cfloat>> shifted(m.shift_by_modulation ? 0 : static_cast<std::size_t>(R) * M);
    for (std::size_t ch = c0; ch < c1; ++ch) {
      // 1. Windowing (and DC removal) into the range-FFT input.
      for (int c = 0; c < M; ++c) {
        const cfloat* src = adc.row(ch, c);
        const float dw = fold_doppler ? m.doppler_window[c] : 1.0f;
        cfloat dc(0, 0);
        if (m.options.remove_dc) {
          for (int s = 0; s < S; ++s) dc += src[s];
          dc /= static_cast<float>(S);
        }
        if (m.real) {
          float* dst = real_in.data() + static_cast<std::size_t>(c) * S;
          for (int s = 0; s < S; ++s) dst[s] = (src[s].real() - dc.real()) * m.range_window[s] * dw;
        } else {
          cfloat* dst = spec.data() + static_cast<std::size_t>(c) * S;
          for (int s = 0; s < S; ++s) dst[s] = (src[s] - dc) * (m.range_window[s] * dw);
        }
      }
      // 2. Range FFT over samples, all chirps in one batched call.
      FftLayout rl;
      rl.n = S;
      rl.howmany = M;
      rl.in_dist = m.real ? S : S;
      rl.out_dist = spec_len;
      if (m.real) fft_r2c(real_in.data(), spec.data(), rl);
      else fft_c2c(spec.data(), spec.data(), rl);
      // 3. Optional static-clutter removal, then the Doppler window.
      if (!fold_doppler) {
        for (int r = 0; r < R; ++r) {
          cfloat mean(0, 0);
          for (int c = 0; c < M; ++c) mean += spec[static_cast<std::size_t>(c) * spec_len + r];
          mean /= static_cast<float>(M);
          for (int c = 0; c < M; ++c) {
            cfloat& v = spec[static_cast<std::size_t>(c) * spec_len + r];
            v = (v - mean) * m.doppler_window[c];
          }
        }
      }
      // 4. Doppler FFT over chirps (strided), written transposed as (range, Doppler).
      FftLayout dl;
      dl.n = M;
      dl.howmany = R;
      dl.in_stride = spec_len;
      dl.in_dist = 1;
      dl.out_stride = 1;
      dl.out_dist = M;
      if (m.shift_by_modulation) {
        fft_c2c(spec.data(), out.plane(ch), dl);
      } else {
        fft_c2c(spec.data(), shifted.data(), dl);
        const int half = M / 2;
        for (int r = 0; r < R; ++r)
          for (int k = 0; k < M; ++k) out(ch, r, (k + half) % M) = shifted[static_cast<std::size_t>(r) * M + k];
      }
      // 5. TDM compensation and calibration of this channel.
      const std::vector<cfloat>& rot = m.tdm_rotation[ch];
      if (!rot.empty())
        for (int r = 0; r < R; ++r) {
          cfloat* row = out.row(ch, static_cast<std::size_t>(r));
          for (int k = 0; k < M; ++k) row[k] *= rot[static_cast<std::size_t>(k)];
        }
      if (!m.options.channel_calibration.empty()) {
        const cfloat f = m.options.channel_calibration[ch];
        cfloat* p = out.plane(ch);
        for (std::size_t i = 0; i < static_cast<std::size_t>(R) * M; ++i) p[i] *= f;
      }
    }
  });
  // 6. TDM Doppler disambiguation: needs every channel of a cell, so after the per-channel pass.
  TdmDisambiguationSummary summary;
  summary.tx_count = m.radar.num_tx_in_order();
  if (m.options.compensate_tdm && m.options.disambiguate_tdm && summary.tx_count > 1) {
    TdmDisambiguationOptions dopt = m.options.disambiguation;
    dopt.threads = m.options.threads;
    summary = disambiguate_tdm(out, m.radar, dopt);
  }
  if (tdm) *tdm = std::move(summary);
}

AdcCube assemble_tdm(const Array3<cfloat>& raw, const RadarConfig& radar) {
  const std::size_t ntx = radar.num_tx_in_order(), nrx = radar.num_rx();
  const std::size_t loops = radar.waveform.chirp_loops_per_frame, S = radar.waveform.samples_per_chirp;
  if (raw.dim(0) != loops * ntx || raw.dim(1) != nrx || raw.dim(2) != S)
    throw Error("TDM assembly: chirp stream has shape " + shape_text(raw.dim(0), raw.dim(1), raw.dim(2)) +
                " but radar '" + radar.name + "' needs (chirps, rx, samples) = " + shape_text(loops * ntx, nrx, S));
  AdcCube out(ntx * nrx, loops, S);
  for (std::size_t l = 0; l < loops; ++l)
    for (std::size_t slot = 0; slot < ntx; ++slot)
      for (std::size_t rx = 0; rx < nrx; ++rx) {
        const cfloat* src = raw.row(l * ntx + slot, rx);
        std::copy(src, src + S, out.row(slot * nrx + rx, l));
      }
  return out;
}

}  // namespace r2s2
