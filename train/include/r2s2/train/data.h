#pragma once
// Training data: frames of an r2s2 dataset turned into normalised ULA range-Doppler samples on the fly, with
// the same core processing as `r2s2 process`, and a multithreaded prefetching batch loader whose memory is
// bounded by prefetch_batches whatever the dataset size.
//
// Normalisation (identical for simulated and real data; stored in every checkpoint):
//   input_rms: each frame's ULA range-Doppler cube is divided by s = sqrt(mean |x|^2) taken over the cells of
//              the channels the model is given (the known channels that are not identically zero); the
//              model works on x / s and its predictions are multiplied by s. A frame with no energy uses s = 1.
//   fixed:     every frame is divided by one constant s (normalization_scale, or the RMS of the input
//              channels over the first training frames when 0).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/train/config.h"
#include "r2s2/train/curriculum.h"
#include "r2s2/train/partition.h"

namespace r2s2::train {

// The range-Doppler options a DataConfig stands for (threads = 1: the loader parallelises over frames).
RangeDopplerOptions range_doppler_options(const DataConfig& data);

struct NormalizationSpec {
  NormalizationMode mode = NormalizationMode::InputRms;
  double scale = 1.0;  // fixed mode: the divisor
};
// The divisor s for one ULA cube given which positions hold measured data.
double normalization_divisor(const RangeDopplerCube& ula_rd, const std::vector<bool>& known,
                             const NormalizationSpec& spec);

// A batch as plain float buffers (the trainer wraps them as tensors without copying).
// Training augmentation of one ULA cube, drawn from `seed`: a uniform global phase, and (when the partition
// maps onto itself under reversal) a channel-order reversal with probability 1/2.
bool mirror_symmetric(const Partition& partition);
void augment_cube(RangeDopplerCube& cube, const Partition& partition, std::uint64_t seed);

// Training crops (DataConfig crop_*): a window of the ULA cube, centred on a signal cell with probability
// signal_fraction, else placed uniformly. Signal cells: mean |x|^2 over the in-array channels above
// noise * 10^(signal_threshold_db / 10), with noise = median over the in-array cells of |x|^2 / ln 2 (the
// median of an exponential variable, i.e. of complex Gaussian noise power, is ln 2 times its mean).
struct CropSpec {
  int range_bins = 0;              // 0 = whole axis
  int doppler_bins = 0;            // 0 = whole axis
  double signal_fraction = 0.75;   // in [0, 1]
  double signal_threshold_db = 10;  // dB
  bool active() const { return range_bins > 0 || doppler_bins > 0; }
};
CropSpec crop_spec(const DataConfig& data);
// Flat (range * doppler_bins + Doppler) indices of the signal cells, ascending.
std::vector<std::size_t> signal_cells(const RangeDopplerCube& ula_rd, const std::vector<bool>& in_array,
                                      double threshold_db);
struct CropWindow {
  int range_start = 0, doppler_start = 0, range_bins = 0, doppler_bins = 0;
};
// The window of one crop, drawn from `seed` (never outside the cube; an axis larger than the cube is whole).
CropWindow draw_crop(const RangeDopplerCube& ula_rd, const std::vector<bool>& in_array, const CropSpec& spec,
                     std::uint64_t seed);
RangeDopplerCube crop_cube(const RangeDopplerCube& ula_rd, const CropWindow& window);

struct Batch {
  int size = 0, channels = 0, range_bins = 0, doppler_bins = 0;
  std::vector<float> data;    // (size, channels, 2, range, Doppler): normalised full ULA cube, real then imaginary
  std::vector<float> known;   // (size, channels): 1 = measured input, 0 = to predict (or outside the array)
  std::vector<double> scale;  // (size): normalisation divisor of each sample
  std::vector<int> frames;    // (size): dataset frame index of each sample
};

// A batch of `size` zeroed samples of the given shape, its buffers sized for fill_batch_slot.
Batch empty_batch(int size, int channels, int range_bins, int doppler_bins);

// Writes one normalised sample into slot `slot` of a batch whose buffers are already sized.
void fill_batch_slot(Batch& batch, int slot, const RangeDopplerCube& ula_rd, const std::vector<bool>& known,
                     double divisor, int frame_index);

// The range-Doppler options of a DataConfig with an array calibration: each virtual channel multiplied by the
// inverse of its device error (gain in dB, phase in deg; RangeDopplerOptions::channel_calibration). Errors with
// empty lists calibrate nothing.
RangeDopplerOptions range_doppler_options(const DataConfig& data, const DeviceErrors& calibration);
// The errors a DataConfig calibrates `dataset_dir`'s frames with: none when calibrate is off, else
// provenance.device of calibration_from (or of the dataset). Calibrating without recorded errors is an
// r2s2::Error naming the manifest.
DeviceErrors calibration_errors(const DataConfig& data, const std::string& dataset_dir, const RadarConfig& radar);

// One dataset opened for training or evaluation: reads frames and makes normalised ULA samples.
class FrameSource {
 public:
  FrameSource(std::string dataset_dir, const DataConfig& data, Partition partition, NormalizationSpec norm);

  const std::string& dataset_dir() const { return dir_; }
  const DatasetManifest& manifest() const { return manifest_; }
  const UniformLine& ula() const { return ula_; }
  const Partition& partition() const { return partition_; }
  const NormalizationSpec& normalization() const { return norm_; }
  void set_normalization(const NormalizationSpec& norm) { norm_ = norm; }
  int range_bins() const;
  int doppler_bins() const;

  // ULA range-Doppler cube of one frame in physical units (calibrated when the DataConfig says so).
  RangeDopplerCube ula_range_doppler(int frame_index) const;
  RangeDopplerCube ula_range_doppler(const AdcCube& adc) const;
  // The processing options, calibration included (for other radars of the same array: curriculum crops).
  const RangeDopplerOptions& processing() const { return processing_; }
  // The device errors the calibration removes (empty lists = none).
  const DeviceErrors& calibration() const { return calibration_; }
  // The fixed-mode divisor: RMS of the input channels over up to max_frames frames.
  double estimate_fixed_scale(const std::vector<int>& frames, int max_frames = 64) const;

 private:
  std::string dir_;
  DatasetManifest manifest_;
  UniformLine ula_;
  Partition partition_;
  NormalizationSpec norm_;
  DeviceErrors calibration_;
  RangeDopplerOptions processing_;
  std::unique_ptr<RangeDopplerProcessor> processor_;
};

struct LoadItem {
  int frame = 0;               // dataset frame index
  std::uint64_t mask_seed = 0; // seeds the missing-channel mask (ignored by fixed partitions)
  int fixed_missing = 0;       // > 0: zero exactly this many channels (missing task evaluation)
  std::uint64_t augment_seed = 0;  // != 0: augment this sample (DataConfig::augment), drawn from this seed
  std::uint64_t crop_seed = 0;     // the loader's crop window is drawn from this seed (used when it crops)
  std::uint64_t analytic_seed = 0; // != 0: the sample is analytic frame `analytic_seed` (curriculum.h), not `frame`
};

// Prepares batches in order on worker threads. At most `prefetch` batches exist at once (being built or
// waiting), so memory is prefetch * batch bytes. Worker exceptions are rethrown by next().
class BatchLoader {
 public:
  // crop: when active, every sample is a crop of its frame (the normalisation divisor is the whole frame's).
  // analytic: makes the items with an analytic_seed (required when any has one).
  BatchLoader(const FrameSource& source, std::vector<std::vector<LoadItem>> batches, int threads, int prefetch,
              CropSpec crop = {}, const AnalyticFrames* analytic = nullptr);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  // The next batch in order; false after the last one.
  bool next(Batch& out);
  std::size_t batch_count() const;
  // Largest number of batches that were alive at once (for tests of the memory bound).
  std::size_t peak_alive() const;

 private:
  struct Impl;  // the work list, the worker threads and what they share
  std::unique_ptr<Impl> impl_;
};

}  // namespace r2s2::train
