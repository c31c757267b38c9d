#pragma once
// Range and Doppler processing: the one path for synthetic and real cubes (r2s2 process, the trainer, import).
#include <memory>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/tdm.h"
#include "r2s2/core/window.h"

namespace r2s2 {

struct RangeDopplerOptions {
  WindowSpec range_window{WindowKind::Hann};    // window over fast-time samples; default Hann
  WindowSpec doppler_window{WindowKind::Hann};  // window over chirps; default Hann
  bool remove_dc = false;              // subtract each chirp's mean sample (ADC DC offset); default off
  bool remove_static_clutter = false;  // subtract the mean over chirps per range bin (zero-Doppler notch); default off
  bool compensate_tdm = true;          // undo the Doppler phase between TDM transmitters; default on
  bool disambiguate_tdm = true;        // after compensation, remove each cell's Doppler-alias phase between TDM
                                       // slots (tdm.h); needs compensate_tdm; no-op for 1 Tx; default on
  TdmDisambiguationOptions disambiguation;  // its gate and FFT length; its threads come from `threads` below
  // Array calibration: one complex factor per virtual channel (cube order) multiplying its range-Doppler plane,
  // after the TDM compensation and before the disambiguation (which compares the channels' phases). Empty
  // (default) = none.
  std::vector<cfloat> channel_calibration;
  int threads = 0;                     // worker threads; 0 = all cores
};

// Unnormalised FFTs with coherent-gain-normalised windows: a complex tone of amplitude A at an exact bin
// gives |rd| = A * samples * chirps. Real sampling keeps the samples/2 positive-frequency bins.
class RangeDopplerProcessor {
 public:
  RangeDopplerProcessor(const RadarConfig& radar, const RangeDopplerOptions& options = {});
  ~RangeDopplerProcessor();
  RangeDopplerProcessor(const RangeDopplerProcessor&) = delete;
  RangeDopplerProcessor& operator=(const RangeDopplerProcessor&) = delete;

  // adc: (virtual channels, chirps per channel, samples); throws r2s2::Error naming both shapes on mismatch.
  // `tdm`, when given, receives the disambiguation's per-cell hypotheses (applied = false when it did not run).
  RangeDopplerCube process(const AdcCube& adc, TdmDisambiguationSummary* tdm = nullptr) const;
  void process_into(const AdcCube& adc, RangeDopplerCube& out, TdmDisambiguationSummary* tdm = nullptr) const;

  const RadarConfig& radar() const;
  const RangeDopplerOptions& options() const;
  int range_bins() const;
  int doppler_bins() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reorders a TDM chirp stream, laid out (chirp in firing order = loop * tx_count + slot, rx, sample),
// into an AdcCube with virtual channel = slot * rx_count + rx.
AdcCube assemble_tdm(const Array3<cfloat>& chirps_rx_samples, const RadarConfig& radar);

}  // namespace r2s2
