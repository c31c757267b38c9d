// Training data (data.h): dataset frames to normalised ULA samples, crops, augmentation and the
// bounded prefetching loader.
#include "r2s2/train/data.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <thread>
#include <utility>

#include "r2s2/core/constants.h"
#include "r2s2/core/beamform.h"
#include "r2s2/core/error.h"
#include "r2s2/core/window.h"

namespace r2s2::train {

RangeDopplerOptions range_doppler_options(const DataConfig& data) {
  RangeDopplerOptions o;
  o.range_window = parse_window(data.range_window);
  o.doppler_window = parse_window(data.doppler_window);
  o.remove_dc = data.remove_dc;
  o.remove_static_clutter = data.remove_static_clutter;
  o.compensate_tdm = data.compensate_tdm;
  o.disambiguate_tdm = data.disambiguate_tdm;
  o.threads = 1;
  return o;
}

double normalization_divisor(const RangeDopplerCube& cube, const std::vector<bool>& known,
                             const NormalizationSpec& spec) {
  if (spec.mode == NormalizationMode::Fixed) {
    if (!(spec.scale > 0) || !std::isfinite(spec.scale)) throw Error("normalisation: fixed scale must be positive");
    return spec.scale;
  }
  if (known.size() != cube.dim(0))
    throw Error("normalisation: mask has " + std::to_string(known.size()) + " entries, cube " +
                std::to_string(cube.dim(0)) + " channels");
  const std::size_t plane = cube.dim(1) * cube.dim(2);
  double sum = 0;
  std::size_t cells = 0;
  for (std::size_t c = 0; c < cube.dim(0); ++c) {
    if (!known[c]) continue;
    double e = 0;
    const cfloat* p = cube.plane(c);
    for (std::size_t i = 0; i < plane; ++i) e += std::norm(cdouble(p[i]));
    if (e == 0) continue;  // an identically zero (dead) channel says nothing about the scale
    sum += e;
    cells += plane;
  }
  if (cells == 0 || !(sum > 0)) return 1.0;
  const double s = std::sqrt(sum / static_cast<double>(cells));
  if (!std::isfinite(s)) throw Error("normalisation: range-Doppler data is not finite");
  return s;
}

bool mirror_symmetric(const Partition& p) {
  if (p.kind == TaskKind::Missing) return true;  // its masks are drawn after the reversal
  const std::vector<bool> known = p.known_mask(0);
  return std::equal(known.begin(), known.end(), known.rbegin()) &&
         std::equal(p.in_array.begin(), p.in_array.end(), p.in_array.rbegin());
}

void augment_cube(RangeDopplerCube& cube, const Partition& partition, std::uint64_t seed) {
  std::uint64_t state = seed;
  // 2^24 phase steps: finer than float resolution of the rotated values.
  constexpr std::uint64_t kPhaseSteps = std::uint64_t{1} << 24;
  const double phase =
      kTwoPi * static_cast<double>(uniform_below(state, kPhaseSteps)) / static_cast<double>(kPhaseSteps);
  const bool reverse = mirror_symmetric(partition) && uniform_below(state, 2) == 1;
  const cfloat rot = std::polar(1.0f, static_cast<float>(phase));
  const std::size_t n = cube.dim(0), plane = cube.dim(1) * cube.dim(2);
  // Reversing element order maps a source at sin(az) = u to -u (times a common phase): the mirrored scene.
  if (reverse)
    for (std::size_t c = 0; c < n / 2; ++c)
      std::swap_ranges(cube.plane(c), cube.plane(c) + plane, cube.plane(n - 1 - c));
  for (std::size_t i = 0; i < cube.size(); ++i) cube.data()[i] *= rot;
}

CropSpec crop_spec(const DataConfig& data) {
  CropSpec c;
  c.range_bins = data.crop_range_bins;
  c.doppler_bins = data.crop_doppler_bins;
  c.signal_fraction = data.crop_signal_fraction;
  c.signal_threshold_db = data.crop_signal_threshold_db;
  return c;
}

std::vector<std::size_t> signal_cells(const RangeDopplerCube& cube, const std::vector<bool>& in_array,
                                      double threshold_db) {
  if (in_array.size() != cube.dim(0))
    throw Error("signal_cells: array mask has " + std::to_string(in_array.size()) + " entries, cube " +
                std::to_string(cube.dim(0)) + " channels");
  const std::size_t plane = cube.dim(1) * cube.dim(2);
  std::vector<float> power(plane, 0.0f), all;
  int channels = 0;
  for (std::size_t c = 0; c < cube.dim(0); ++c) {
    if (!in_array[c]) continue;
    ++channels;
    const cfloat* p = cube.plane(c);
    for (std::size_t i = 0; i < plane; ++i) {
      const float e = std::norm(p[i]);
      power[i] += e;
      all.push_back(e);
    }
  }
  std::vector<std::size_t> out;
  if (channels == 0 || all.empty()) return out;
  std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(all.size() / 2), all.end());
  const double noise = static_cast<double>(all[all.size() / 2]) / kLn2;
  const double threshold = noise * std::pow(10.0, threshold_db / 10.0) * channels;
  for (std::size_t i = 0; i < plane; ++i)
    if (static_cast<double>(power[i]) > threshold) out.push_back(i);
  return out;
}

CropWindow draw_crop(const RangeDopplerCube& cube, const std::vector<bool>& in_array, const CropSpec& spec,
                     std::uint64_t seed) {
  const int nr = static_cast<int>(cube.dim(1)), nd = static_cast<int>(cube.dim(2));
  CropWindow w;
  w.range_bins = spec.range_bins > 0 ? std::min(spec.range_bins, nr) : nr;
  w.doppler_bins = spec.doppler_bins > 0 ? std::min(spec.doppler_bins, nd) : nd;
  std::uint64_t state = mix64(seed);
  constexpr std::uint64_t kFractionSteps = std::uint64_t{1} << 24;
  const bool on_signal = static_cast<double>(uniform_below(state, kFractionSteps)) <
                         spec.signal_fraction * static_cast<double>(kFractionSteps);
  int centre_r = 0, centre_d = 0;
  std::vector<std::size_t> cells;
  if (on_signal) cells = signal_cells(cube, in_array, spec.signal_threshold_db);
  if (!cells.empty()) {
    const std::size_t cell = cells[uniform_below(state, cells.size())];
    centre_r = static_cast<int>(cell / static_cast<std::size_t>(nd));
    centre_d = static_cast<int>(cell % static_cast<std::size_t>(nd));
  } else {  // uniform placement, also when a frame has no signal cell
    centre_r = static_cast<int>(uniform_below(state, static_cast<std::uint64_t>(nr)));
    centre_d = static_cast<int>(uniform_below(state, static_cast<std::uint64_t>(nd)));
  }
  w.range_start = std::clamp(centre_r - w.range_bins / 2, 0, nr - w.range_bins);
  w.doppler_start = std::clamp(centre_d - w.doppler_bins / 2, 0, nd - w.doppler_bins);
  return w;
}

RangeDopplerCube crop_cube(const RangeDopplerCube& cube, const CropWindow& w) {
  if (w.range_start < 0 || w.doppler_start < 0 || w.range_bins < 1 || w.doppler_bins < 1 ||
      static_cast<std::size_t>(w.range_start + w.range_bins) > cube.dim(1) ||
      static_cast<std::size_t>(w.doppler_start + w.doppler_bins) > cube.dim(2))
    throw Error("crop_cube: window outside the cube");
  RangeDopplerCube out(cube.dim(0), static_cast<std::size_t>(w.range_bins), static_cast<std::size_t>(w.doppler_bins));
  for (std::size_t c = 0; c < cube.dim(0); ++c)
    for (int r = 0; r < w.range_bins; ++r) {
      const cfloat* src = &cube(c, static_cast<std::size_t>(w.range_start + r), static_cast<std::size_t>(w.doppler_start));
      std::copy(src, src + w.doppler_bins, &out(c, static_cast<std::size_t>(r), 0));
    }
  return out;
}

Batch empty_batch(int size, int channels, int range_bins, int doppler_bins) {
  Batch b;
  b.size = size;
  b.channels = channels;
  b.range_bins = range_bins;
  b.doppler_bins = doppler_bins;
  const std::size_t plane = static_cast<std::size_t>(range_bins) * doppler_bins;
  b.data.assign(static_cast<std::size_t>(size) * channels * 2 * plane, 0.0f);
  b.known.assign(static_cast<std::size_t>(size) * channels, 0.0f);
  b.scale.assign(size, 1.0);
  b.frames.assign(size, 0);
  return b;
}

void fill_batch_slot(Batch& b, int slot, const RangeDopplerCube& cube, const std::vector<bool>& known,
                     double divisor, int frame_index) {
  if (static_cast<int>(cube.dim(0)) != b.channels || static_cast<int>(cube.dim(1)) != b.range_bins ||
      static_cast<int>(cube.dim(2)) != b.doppler_bins)
    throw Error("frame " + std::to_string(frame_index) + ": ULA cube (" + std::to_string(cube.dim(0)) + ", " +
                std::to_string(cube.dim(1)) + ", " + std::to_string(cube.dim(2)) + ") does not match the batch (" +
                std::to_string(b.channels) + ", " + std::to_string(b.range_bins) + ", " +
                std::to_string(b.doppler_bins) + ")");
  const std::size_t plane = static_cast<std::size_t>(b.range_bins) * b.doppler_bins;
  const float inv = static_cast<float>(1.0 / divisor);
  float* dst = b.data.data() + static_cast<std::size_t>(slot) * b.channels * 2 * plane;
  for (int c = 0; c < b.channels; ++c) {
    const cfloat* src = cube.plane(c);
    float* re = dst + static_cast<std::size_t>(c) * 2 * plane;
    float* im = re + plane;
    for (std::size_t i = 0; i < plane; ++i) {
      re[i] = src[i].real() * inv;
      im[i] = src[i].imag() * inv;
    }
    b.known[static_cast<std::size_t>(slot) * b.channels + c] = known[c] ? 1.0f : 0.0f;
  }
  b.scale[slot] = divisor;
  b.frames[slot] = frame_index;
}

RangeDopplerOptions range_doppler_options(const DataConfig& data, const DeviceErrors& calibration) {
  RangeDopplerOptions o = range_doppler_options(data);
  if (calibration.ideal()) return o;
  // A list that is given has one value per virtual channel (load_device_errors checks it).
  o.channel_calibration.resize(std::max(calibration.channel_gains_db.size(), calibration.channel_phases_deg.size()));
  for (std::size_t c = 0; c < o.channel_calibration.size(); ++c) {
    const double gain_db = c < calibration.channel_gains_db.size() ? calibration.channel_gains_db[c] : 0.0;
    const double phase_deg = c < calibration.channel_phases_deg.size() ? calibration.channel_phases_deg[c] : 0.0;
    o.channel_calibration[c] = std::polar(static_cast<float>(std::pow(10.0, -gain_db / 20.0)), static_cast<float>(-phase_deg * kDeg));
  }
  return o;
}

DeviceErrors calibration_errors(const DataConfig& data, const std::string& dataset_dir, const RadarConfig& radar) {
  if (!data.calibrate) return {};
  const std::string from = data.calibration_from.empty() ? dataset_dir : data.calibration_from;
  DeviceErrors e = load_device_errors(from, radar);
  if (e.ideal())
    throw Error(from + "/manifest.json: data.calibrate needs the device's channel errors (provenance.device), and it "
                "records none; a recording takes them from its fitted simulation (data.calibration_from)");
  return e;
}

FrameSource::FrameSource(std::string dataset_dir, const DataConfig& data, Partition partition, NormalizationSpec norm)
    : dir_(std::move(dataset_dir)), partition_(std::move(partition)), norm_(norm) {
  manifest_ = load_dataset_manifest(dir_);
  ula_ = manifest_.radar.azimuth_ula();
  if (static_cast<int>(ula_.channels.size()) != partition_.ula_channels)
    throw Error(dir_ + ": the radar '" + manifest_.radar.name + "' has a " + std::to_string(ula_.channels.size()) +
                "-channel azimuth ULA, the partition needs " + std::to_string(partition_.ula_channels));
  calibration_ = calibration_errors(data, dir_, manifest_.radar);
  processing_ = range_doppler_options(data, calibration_);
  processor_ = std::make_unique<RangeDopplerProcessor>(manifest_.radar, processing_);
}

int FrameSource::range_bins() const { return processor_->range_bins(); }
int FrameSource::doppler_bins() const { return processor_->doppler_bins(); }

RangeDopplerCube FrameSource::ula_range_doppler(const AdcCube& adc) const {
  return extract_ula(processor_->process(adc), manifest_.radar);
}

RangeDopplerCube FrameSource::ula_range_doppler(int frame_index) const {
  return ula_range_doppler(read_dataset_frame(dir_, manifest_, frame_index));
}

double FrameSource::estimate_fixed_scale(const std::vector<int>& frames, int max_frames) const {
  const std::vector<bool> known = partition_.known_mask(0);
  NormalizationSpec rms;
  double sum = 0;
  int used = 0;
  for (std::size_t i = 0; i < frames.size() && used < max_frames; ++i, ++used) {
    const double s = normalization_divisor(ula_range_doppler(frames[i]), known, rms);
    sum += s * s;
  }
  if (used == 0) throw Error(dir_ + ": no training frames to estimate the fixed normalisation scale from");
  return std::sqrt(sum / used);
}

// ---- BatchLoader -----------------------------------------------------------------------------------------

struct BatchLoader::Impl {
  Impl(const FrameSource& frame_source, std::vector<std::vector<LoadItem>> work, int prefetch_batches,
       CropSpec crops, const AnalyticFrames* analytic_frames)
      : source(frame_source),
        batches(std::move(work)),
        prefetch(static_cast<std::size_t>(std::max(1, prefetch_batches))),
        crop(crops),
        analytic(analytic_frames) {}
  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    cv.notify_all();
    for (auto& t : threads) t.join();
  }

  void worker();
  Batch build(std::size_t index) const;

  const FrameSource& source;
  const std::vector<std::vector<LoadItem>> batches;
  const std::size_t prefetch;
  const CropSpec crop;
  const AnalyticFrames* const analytic;
  // Shared by the workers and next(), under mutex: claimed and delivered batch counts, the finished batches
  // waiting for next(), how many batches exist (alive) and the first worker error.
  mutable std::mutex mutex;
  std::condition_variable cv;
  std::map<std::size_t, Batch> ready;
  std::size_t next_claim = 0, next_out = 0, alive = 0, peak_alive = 0;
  bool stop = false;
  std::exception_ptr error;
  std::vector<std::thread> threads;
};

BatchLoader::BatchLoader(const FrameSource& source, std::vector<std::vector<LoadItem>> batches, int threads,
                         int prefetch, CropSpec crop, const AnalyticFrames* analytic)
    : impl_(std::make_unique<Impl>(source, std::move(batches), prefetch, crop, analytic)) {
  for (const auto& batch : impl_->batches)
    for (const auto& item : batch)
      if (item.analytic_seed != 0 && !analytic)
        throw Error("BatchLoader: an analytic sample was requested without a curriculum (internal error)");
  const std::size_t count = impl_->batches.size();
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(std::max<std::size_t>(1, count))));
  Impl* impl = impl_.get();
  for (int i = 0; i < n; ++i) impl->threads.emplace_back([impl] { impl->worker(); });
}

BatchLoader::~BatchLoader() = default;

std::size_t BatchLoader::batch_count() const { return impl_->batches.size(); }

std::size_t BatchLoader::peak_alive() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->peak_alive;
}

Batch BatchLoader::Impl::build(std::size_t index) const {
  const auto& items = batches[index];
  Batch b = empty_batch(static_cast<int>(items.size()), source.partition().ula_channels,
                        crop.range_bins > 0 ? std::min(crop.range_bins, source.range_bins()) : source.range_bins(),
                        crop.doppler_bins > 0 ? std::min(crop.doppler_bins, source.doppler_bins()) : source.doppler_bins());
  for (int i = 0; i < b.size; ++i) {
    const LoadItem& it = items[i];
    RangeDopplerCube cube = it.analytic_seed != 0 ? analytic_ula_range_doppler(source, *analytic, it.analytic_seed)
                                                  : source.ula_range_doppler(it.frame);
    if (it.augment_seed != 0) augment_cube(cube, source.partition(), it.augment_seed);
    const std::vector<bool> known = source.partition().known_mask(it.mask_seed, it.fixed_missing);
    const double divisor = normalization_divisor(cube, known, source.normalization());
    if (crop.active()) cube = crop_cube(cube, draw_crop(cube, source.partition().in_array, crop, it.crop_seed));
    fill_batch_slot(b, i, cube, known, divisor, it.frame);
  }
  return b;
}

void BatchLoader::Impl::worker() {
  for (;;) {
    std::size_t index;
    {
      std::unique_lock<std::mutex> lock(mutex);
      cv.wait(lock, [&] { return stop || next_claim >= batches.size() || (alive < prefetch && !error); });
      if (stop || next_claim >= batches.size() || error) return;
      index = next_claim++;
      ++alive;
      peak_alive = std::max(peak_alive, alive);
    }
    try {
      Batch b = build(index);
      std::lock_guard<std::mutex> lock(mutex);
      ready.emplace(index, std::move(b));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!error) error = std::current_exception();
    }
    cv.notify_all();
  }
}

bool BatchLoader::next(Batch& out) {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  if (s.next_out >= s.batches.size()) return false;
  s.cv.wait(lock, [&] { return s.error || s.ready.count(s.next_out); });
  if (s.error) std::rethrow_exception(s.error);
  auto it = s.ready.find(s.next_out);
  out = std::move(it->second);
  s.ready.erase(it);
  ++s.next_out;
  --s.alive;
  lock.unlock();
  s.cv.notify_all();
  return true;
}

}  // namespace r2s2::train
