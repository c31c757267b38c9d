#pragma once
// The training configuration: one JSON document (TRAIN.json) that fixes everything a run depends on. Every
// key is optional and defaults to the values below (the paper's where it gives them); unknown keys are
// errors. The fully resolved config is saved as RUN/config.json and inside every checkpoint.
// Prose and the full key list: docs/training.md.
#include <cstdint>
#include <string>
#include <vector>

namespace r2s2::train {

enum class TaskKind {
  SuperResolution,  // "superres": the central input_count channels in, the outer ones predicted
  Sparse,           // "sparse": input_count channels spread uniformly in, the rest predicted
  Missing,          // "missing": all channels in, a random 1..max_missing of them zeroed and predicted
  Explicit          // "explicit": input_channels in, label_channels (default: the rest) predicted
};
std::string task_name(TaskKind kind);       // "superres", "sparse", "missing", "explicit"
TaskKind parse_task(const std::string& name);  // throws r2s2::Error on anything else

struct TaskConfig {
  TaskKind kind = TaskKind::SuperResolution;  // which partition of the ULA; default superres
  int input_count = 4;            // superres/sparse: number of input channels K; default 4 (paper: 4 of 16)
  int sparse_step = 0;            // sparse: channel step between inputs; 0 = floor((N - 1) / (K - 1))
  int max_missing = 8;            // missing: at most this many channels are zeroed (at least 1); default 8
  std::vector<int> input_channels;  // explicit: ULA positions (0 = leftmost) fed to the model
  std::vector<int> label_channels;  // explicit: ULA positions predicted; empty = all the others
};

// Which network: the paper's U-Net with channel attention, or a cheap per-cell model (docs/training.md).
enum class ModelArch {
  UNet,  // "unet": U-Net over the range-Doppler image with antenna-channel attention (default)
  Local  // "local": per range-Doppler cell (plus a k x k neighbourhood), parameters shared across cells
};
std::string model_arch_name(ModelArch arch);      // "unet", "local"
ModelArch parse_model_arch(const std::string& name);  // throws r2s2::Error on anything else

struct ModelConfig {
  ModelArch arch = ModelArch::UNet;  // JSON "arch": "unet" (default) or "local"
  // Equivariance by construction: per cell the network sees only invariants of the input vector x (its
  // normalised Gram matrix and log-SNR against the frame's median cell power) and outputs complex weights W,
  // prediction y = W x. So y(a x) = a y(x) for any complex a, and zero input gives exactly zero output.
  // Default false (the network maps the real/imaginary planes to the output directly).
  bool equivariant = false;
  // unet only:
  int width = 16;            // conv channels at the top U-Net level, doubling per level; default 16 (~1.4M params)
  int max_width = 128;       // cap on the channels of any level (0 = no cap); default 128
  int depth = 4;             // number of 2x2 average-pooling steps (levels - 1); default 4
  int embed_dim = 8;         // features per antenna-channel token (position embedding, attention); default 8
  int heads = 2;             // attention heads; must divide embed_dim; default 2
  double leaky_slope = 0.2;  // negative slope of the leaky ReLUs (both archs); default 0.2
  // local only:
  int local_kernel = 3;      // side of the range x Doppler neighbourhood each cell sees (odd; 1 = the cell
                             // alone); a depthwise k x k conv; default 3
  int local_width = 32;      // hidden features per cell; default 32
  int local_layers = 2;      // hidden 1x1 layers after the neighbourhood layer; default 2
  // Throughput (change no weights; both archs, training and inference):
  bool channels_last = false;  // run the convolutions on channels-last (NHWC) activations; default false
  bool bf16 = false;  // autocast convolutions and matmuls to bfloat16 where the CPU has AVX512-BF16 (detected
                      // at run time; plain float32 elsewhere). The equivariant features and y = W x stay
                      // float32. Default false
};

// How the energy-conservation terms (eq. 6-7 and 11) read |y|: as whole maps or cell by cell.
enum class EnergyReading {
  Map,  // |y| of a whole map: RMS magnitude of each predicted channel map (rd) / each azimuth-bin map (bf)
  Cell  // |y| of every cell, smooth-L1 averaged over cells (the ablation; rewards noise-magnitude output)
};
// "map" or "cell"; anything else throws r2s2::Error listing both.
EnergyReading parse_energy_reading(const std::string& name);
const char* energy_reading_name(EnergyReading reading);

// Weights of the six terms of paper eq. 4-13 (0 switches a term off) and their shared parameters.
struct LossConfig {
  double rd_rec = 1.0;       // range-Doppler L2 reconstruction (eq. 5); default 1
  double rd_energy = 1.0;    // range-Doppler smooth-L1 on magnitudes (eq. 6-7); default 1
  double rd_tv = 0.1;        // range-Doppler total variation of predicted magnitudes (eq. 8-9); default 0.1
  double bf_rec = 1.0;       // beamformer L2 reconstruction, global (eq. 10); default 1
  double bf_energy = 1.0;    // beamformer smooth-L1 per azimuth bin (eq. 11); default 1
  double bf_tv = 0.1;        // beamformer total variation over range and azimuth (eq. 12-13); default 0.1
  double energy_beta = 0.5;  // smooth-L1 threshold on normalised magnitudes; default 0.5 (paper)
  EnergyReading energy = EnergyReading::Map;  // JSON "energy": "map" (default) or "cell"
  int beam_nfft = 0;         // FFT length over channels for the beamformer terms; 0 = channel count
};

struct OptimizerConfig {
  double lr_start = 3.141e-4;  // cosine decay start (paper); per step
  double lr_end = 3.141e-7;    // cosine decay end (paper), reached at the last step of the last epoch
  double beta1 = 0.9;          // Adam (paper)
  double beta2 = 0.999;        // Adam (paper)
  double eps = 1e-8;           // Adam denominator guard (PyTorch default)
  double weight_decay = 0.0;   // L2 penalty added to gradients (Adam, not AdamW); default 0
};

enum class NormalizationMode {
  InputRms,  // "input_rms": each frame divided by the RMS of its non-zero input channels (default)
  Fixed      // "fixed": every frame divided by one constant (normalization_scale, or estimated on train)
};

struct DataConfig {
  std::string range_window = "hann";    // range-FFT window (core window names); default hann
  std::string doppler_window = "hann";  // Doppler-FFT window; default hann
  bool remove_dc = false;               // subtract each chirp's mean before the range FFT; default off
  bool remove_static_clutter = false;   // subtract the mean over chirps per range bin; default off
  bool compensate_tdm = true;           // undo the TDM Doppler phase between transmitters; default on
  bool disambiguate_tdm = true;         // per cell, remove the TDM Doppler-alias phase (core tdm.h); needs
                                        // compensate_tdm; no-op for 1 Tx; default on
  // Array calibration, as a radar calibrates its array before beamforming: every virtual channel's samples
  // divided by its measured gain and phase (manifest provenance.device: what r2s2 fit-hardware fitted and the
  // simulator applied) before the range-Doppler chain, so the model, the losses, the baselines and the metrics
  // all see a calibrated array. The checkpoint keeps the errors it removed. Default off.
  bool calibrate = false;
  // Dataset directory whose provenance.device calibrates instead of the dataset's own; for a recording (which
  // records none) calibrated with the errors fitted to it in simulation. Empty (default) = the dataset.
  std::string calibration_from;
  NormalizationMode normalization = NormalizationMode::InputRms;
  double normalization_scale = 0.0;     // fixed mode: divisor of RD values; 0 = estimate on training frames
  int max_train_frames = 0;             // use at most this many training frames (seeded subset); 0 = all
  int max_val_frames = 0;               // validate on at most this many frames (first by index); 0 = all
  int loader_threads = 2;               // frame-reading and RD-processing threads; default 2
  int prefetch_batches = 4;             // batches prepared ahead (bounds loader memory); default 4
  bool augment = true;                  // training frames only: a seeded random global phase and, when the
                                        // partition is mirror-symmetric, a seeded channel-order reversal
                                        // (the mirrored scene). Both are exact symmetries of a ULA. Default on
  // Training crops (validation and evaluation always use whole frames). A crop is a window of
  // crop_range_bins x crop_doppler_bins range-Doppler cells; 0 on an axis = the whole axis; both 0 = no crops.
  int crop_range_bins = 0;              // bins; default 0 (whole frame)
  int crop_doppler_bins = 0;            // bins; default 0 (whole frame)
  int crops_per_frame = 1;              // training samples drawn from each frame per epoch; default 1
  double crop_signal_fraction = 0.75;   // share of crops centred on a signal cell (else uniform); default 0.75
  double crop_signal_threshold_db = 10; // dB above the frame's noise that makes a cell a signal cell; default 10
};

// Curriculum (docs/training.md): the first `epochs` epochs train on analytic frames instead of the dataset's.
// An analytic frame is the exact beat signal (core point_targets.h) of 1..max_clusters range-Doppler locations,
// each holding 1..max_waves plane waves at random azimuths, amplitudes and carrier phases, all at one random
// range and radial velocity (anywhere in the unambiguous band, so every TDM alias parity occurs), with the
// dataset's per-channel device errors (manifest provenance.device) on the echoes and white noise added. It
// goes through the same range-Doppler chain, augmentation, masks and crops as a dataset frame; validation
// stays on the dataset. Off by default.
struct CurriculumConfig {
  int epochs = 0;               // analytic epochs at the start of the run (counted in TrainConfig::epochs); 0 = off
  int max_clusters = 4;         // range-Doppler locations per frame, drawn uniformly in 1..max_clusters; default 4
  int max_waves = 3;            // plane waves per location, uniformly in 1..max_waves; default 3 (the 1 to 3)
  double snr_db_min = 0.0;      // dB, per-channel SNR of the frame's strongest wave at its peak cell: uniform in
  double snr_db_max = 40.0;     //   [snr_db_min, snr_db_max]; defaults 0 and 40
  double weaker_db_max = 20.0;  // dB, every other wave is uniformly 0..this below the strongest; default 20
  double max_azimuth_deg = 0.0; // deg, azimuths uniform in +- this; 0 = half the antenna's azimuth FOV
  bool device_errors = true;    // apply the dataset's provenance.device errors (none recorded = ideal); default on
  // Dataset directory whose manifest's provenance.device errors the analytic frames carry instead of the
  // training dataset's; for fine-tuning on a real recording (no errors recorded) with the errors fitted to
  // it in simulation. Empty (default) = the training dataset.
  std::string device_from;
  // Close pairs, the case angular super-resolution is about (two comparable waves a fraction of the input
  // aperture's beamwidth apart), are rare among uniformly drawn waves; these keys make them common.
  double pair_fraction = 0.0;              // probability that a location holds one close pair instead of
                                           //   1..max_waves free waves; default 0 (off)
  double pair_min_separation_deg = 2.0;    // deg, pair separation uniform in [min, max]; defaults 2 and 40
  double pair_max_separation_deg = 40.0;
  double pair_weaker_db_max = 6.0;         // dB, the pair's second wave is uniformly 0..this below its first; default 6
  // bins; all of a frame's locations lie in one window of this many range (Doppler) bins placed at random,
  // so that a training crop of about that size holds most of them instead of one; 0 (default) = the whole map.
  int region_range_bins = 0;
  int region_doppler_bins = 0;
  // true: analytic frames are made on a shortened waveform (the same array, sample rate, slope, timing and
  // windows, with only as many samples and chirp loops as the training crop has range and Doppler bins), so a
  // frame is one crop and costs a tenth or less to make; needs crops. Default false (the dataset's waveform).
  bool crop_sized_frames = false;
  // true: the learning-rate schedule runs once over the analytic epochs and again, from lr_start, over the
  // dataset epochs after them; false (default): one schedule over the whole run.
  bool restart_lr = false;
  // After the analytic epochs, each dataset-epoch sample is replaced by an analytic one with this
  // probability, so that the scene epochs do not wash out what the analytic ones taught; default 0.
  double mix_fraction = 0.0;
  bool on() const { return epochs > 0 || mix_fraction > 0; }
};

struct TrainConfig {
  std::uint64_t seed = 1;     // seeds weights, data order and missing-channel masks; default 1
  int epochs = 30;            // paper: about 30 to convergence
  int batch_size = 16;        // global batch (split across ranks when data-parallel); paper 16
  int threads = 0;            // LibTorch intra-op threads; 0 = all cores (the CLI's --threads overrides)
  bool freeze_encoder = false;  // fine-tuning: keep the input embedding, attention and encoder fixed
  int log_every_steps = 10;   // steps between metrics-log lines; default 10
  TaskConfig task;
  ModelConfig model;
  LossConfig loss;
  OptimizerConfig optimizer;
  DataConfig data;
  CurriculumConfig curriculum;

  void validate() const;  // throws r2s2::Error naming the key
};

// Strict parsing: wrong types, out-of-range values and unknown keys throw r2s2::Error naming source and key.
TrainConfig train_config_from_json(const std::string& json_text, const std::string& source);
TrainConfig load_train_config(const std::string& path);
std::string train_config_to_json(const TrainConfig& config);  // every key, resolved

}  // namespace r2s2::train
