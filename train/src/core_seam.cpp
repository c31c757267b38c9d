#include "core_seam.h"

#include "r2s2/core/error.h"

#if __has_include("r2s2/core/baselines.h") && __has_include("r2s2/core/metrics.h")
#define R2S2_TRAIN_HAVE_METRICS 1
#include "r2s2/core/baselines.h"
#include "r2s2/core/metrics.h"
#else
#define R2S2_TRAIN_HAVE_METRICS 0
#endif

#if __has_include("r2s2/core/image.h")
#define R2S2_TRAIN_HAVE_IMAGES 1
#include "r2s2/core/image.h"
#else
#define R2S2_TRAIN_HAVE_IMAGES 0
#endif

namespace r2s2::train::detail {

bool have_core_metrics() { return R2S2_TRAIN_HAVE_METRICS != 0; }
bool have_core_images() { return R2S2_TRAIN_HAVE_IMAGES != 0; }

const std::vector<std::string>& baseline_names() {
  static const std::vector<std::string> names = {"zero_fill", "linear", "cubic", "burg"};
  return names;
}

#if R2S2_TRAIN_HAVE_METRICS
void reconstruct_baseline(Array3<cfloat>& cube, const std::vector<bool>& known, const std::string& method, int threads) {
  ReconstructionOptions o;
  o.threads = threads;
  reconstruct_channels(cube, known, parse_reconstruction(method), o);
}

SeamMetrics frame_metrics(const Array3<cfloat>& pred, const Array3<cfloat>& label, const std::vector<int>& evaluated,
                          int beam_nfft) {
  const ReconstructionMetrics m = reconstruction_metrics(pred, label, evaluated, beam_nfft);
  return {m.rd_l1, m.rd_psnr_db, m.bf_l1, m.bf_psnr_db};
}

Array3<cfloat> beam_space(const Array3<cfloat>& cube, int nfft) { return beamformer_space(cube, nfft); }
#else
namespace {
[[noreturn]] void missing() {
  throw Error("evaluation needs core's baselines.h and metrics.h, which this build does not have");
}
}  // namespace
void reconstruct_baseline(Array3<cfloat>&, const std::vector<bool>&, const std::string&, int) { missing(); }
SeamMetrics frame_metrics(const Array3<cfloat>&, const Array3<cfloat>&, const std::vector<int>&, int) { missing(); }
Array3<cfloat> beam_space(const Array3<cfloat>&, int) { missing(); }
#endif

#if R2S2_TRAIN_HAVE_IMAGES
bool write_line_plot(const std::string& path, const std::vector<CurveSeries>& series, const std::string& title,
                     const std::string& x_label, const std::string& y_label) {
  std::vector<LineSeries> lines;
  for (const auto& s : series) lines.push_back({s.name, s.x, s.y});
  LinePlotOptions o;
  o.title = title;
  o.x_label = x_label;
  o.y_label = y_label;
  o.log_y = true;
  write_png(path, render_line_plot(lines, o));
  return true;
}

bool write_power_map(const std::string& path, const Array2<float>& power, const MapPlot& plot) {
  HeatmapOptions o;
  o.title = plot.title;
  o.x_label = plot.x_label;
  o.y_label = plot.y_label;
  o.x_min = plot.x_min;
  o.x_max = plot.x_max;
  o.y_min = plot.y_min;
  o.y_max = plot.y_max;
  o.dynamic_range_db = plot.dynamic_range_db;
  if (plot.use_max_db) o.max_db = plot.max_db;
  o.input_is_power = true;
  write_png(path, render_heatmap(power, o));
  return true;
}
#else
bool write_line_plot(const std::string&, const std::vector<CurveSeries>&, const std::string&, const std::string&,
                     const std::string&) {
  return false;
}
bool write_power_map(const std::string&, const Array2<float>&, const MapPlot&) { return false; }
#endif

}  // namespace r2s2::train::detail
