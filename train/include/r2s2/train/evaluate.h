#pragma once
// Evaluation of a trained model against core's baselines (`r2s2 eval`) and inference on ADC frames
// (`r2s2 infer`). Both are thin over Reconstructor.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace r2s2::train {

inline constexpr double kIntervalConfidence = 0.95;  // the level of every *_ci95 interval

// A 95 % bootstrap confidence interval over groups (scenes) of frames; NaN where the figure is undefined.
struct Interval {
  double lo = std::numeric_limits<double>::quiet_NaN();
  double hi = std::numeric_limits<double>::quiet_NaN();
};

// Means over frames of core's per-frame figures (r2s2/core/metrics.h defines each; docs/training.md,
// "Metrics"). NaN: undefined in every frame (e.g. no signal cell). noise_leak_db is -inf for exact zeros.
struct MethodMetrics {
  std::string name;          // "model", the baselines ("zero_fill", ...), "oracle_gated" (reference, not a method)
  // Baselines only: true when, for some evaluated frame's known pattern, the method fills a channel beyond the
  // outermost known ones with non-zero data (core's reconstruction_extrapolates). The paper compares
  // interpolating baselines only.
  bool extrapolates = false;
  double rd_l1 = 0;          // eq. 3, paper reading, range-Doppler: per label channel sum|p-l| / sum|l|, mean
  double bf_l1 = 0;          // eq. 3, paper reading, beamformer: sum|P-L| / sum|L| over the frame's cube
  double rd_l1_cell = 0;     // eq. 3, cell reading: mean over cells of |p-l| / |l|, per channel, mean
  double bf_l1_cell = 0;     // eq. 3, cell reading over the beamformer cube
  double signal_rd_l1 = 0;   // paper reading over signal cells only (label > noise + signal_over_noise_db)
  double signal_bf_l1 = 0;   // likewise in beamformer space
  double noise_leak_db = 0;  // mean |p|^2 / sigma^2 over noise-only cells of the label channels (dB)
  double rd_psnr_db = 0;     // range-Doppler PSNR (dB), per label channel, mean
  double bf_psnr_db = 0;     // beamformer PSNR (dB), global
  Interval rd_l1_ci95, bf_l1_ci95, rd_l1_cell_ci95, bf_l1_cell_ci95, signal_rd_l1_ci95, signal_bf_l1_ci95,
      noise_leak_db_ci95, rd_psnr_db_ci95, bf_psnr_db_ci95;  // the interval of each figure
};

// The figures of MethodMetrics by metrics.json name, in report order, with their intervals.
struct MethodMetricField {
  const char* name;                  // "rd_l1", ...; the interval's key is name + "_ci95"
  const char* heading;               // table heading, e.g. "RD L1"
  int digits;                        // decimals in tables
  double MethodMetrics::*value;
  Interval MethodMetrics::*ci95;
};
const std::vector<MethodMetricField>& method_metric_fields();
// Table cell of one figure: "0.9120 [0.8803, 0.9514]"; "-inf" for a -inf noise leak, "-" where undefined.
std::string metric_cell(const MethodMetrics& metrics, const MethodMetricField& field);

struct EvalOptions {
  std::string model_path;      // checkpoint (RUN/best.pt)
  std::string dataset_dir;     // any r2s2 dataset whose radar has the model's ULA size
  std::string out_dir;         // metrics.json, metrics.md, frames/*.png
  std::string split = "val";   // train, val, test or all
  int max_frames = 0;          // evaluate at most this many frames (first by index); 0 = all
  int image_frames = 3;        // frames rendered as images; 0 = none
  int beam_nfft = 0;           // FFT length over channels for the beamformer metrics; 0 = channel count
  int fixed_missing = 0;       // missing task: zero exactly this many channels (0 = 1..max_missing at random)
  int batch_size = 8;          // frames per forward pass
  int threads = 0;             // LibTorch and baseline threads; 0 = all cores
  bool baselines = true;       // also evaluate the baselines and the oracle_gated reference
  double signal_over_noise_db = 10.0;  // signal cells: label power this many dB above the frame's noise; default 10
  int bootstrap_resamples = 2000;      // resamples of the confidence intervals (groups: manifest frame groups); >= 1
  std::uint64_t bootstrap_seed = 1;    // seed of the bootstrap draws, recorded in metrics.json; default 1
  bool quiet = false;
};

struct EvalSummary {
  std::string task;
  std::string split;
  int frames = 0;
  int groups = 0;                      // distinct frame groups (scenes) among the frames: the bootstrap's unit
  std::vector<MethodMetrics> methods;  // model first, then the baselines, then oracle_gated
  double model_ms_per_frame = 0;       // reconstruction time per frame (normalise, forward, assemble)
  double signal_over_noise_db = 10.0;  // as in EvalOptions
  int bootstrap_resamples = 0;         // as in EvalOptions
  std::uint64_t bootstrap_seed = 0;    // as in EvalOptions
};

// Runs the evaluation and writes out_dir/metrics.json, out_dir/metrics.md and frame images.
EvalSummary evaluate(const EvalOptions& options);
// {"task": ..., "split": ..., "frames": N, "groups": G, "signal_over_noise_db": 10,
//  "bootstrap": {"resamples": 2000, "seed": 1, "confidence": 0.95, "unit": "group"},
//  "methods": {"model": {"rd_l1": x, "rd_l1_ci95": [lo, hi], ...}, ...}}; non-finite values (a -inf noise leak,
//  an undefined figure) are written as null.
std::string metrics_json(const EvalSummary& summary);
std::string metrics_markdown(const EvalSummary& summary);

struct InferOptions {
  std::string model_path;      // checkpoint
  std::string input_path;      // one ADC cube .npy, or a directory of them
  std::string out_dir;         // <name>.rd.npy (complex64 (N, R, D) completed ULA cube) and images
  std::string radar_path;      // radar JSON of the frames; empty = the training radar
  std::vector<int> missing;    // missing task: ULA positions to fill; empty = channels that are all zero
  bool images = true;          // input and completed beamformer (bird's-eye) images per frame
  int beam_nfft = 64;          // FFT length over channels for the images
  int threads = 0;             // 0 = all cores
};

struct InferFrame {
  std::string input, output;
  double processing_ms = 0;      // ADC -> ULA range-Doppler
  double reconstruction_ms = 0;  // normalise, forward, assemble
};
struct InferSummary {
  std::vector<InferFrame> frames;
  double mean_reconstruction_ms = 0;  // excluding the first frame (warm-up) when there are several
  double mean_total_ms = 0;
};
InferSummary infer(const InferOptions& options);

}  // namespace r2s2::train
