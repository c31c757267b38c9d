#pragma once
// Image output: 8-bit RGB images with PNG I/O, float32 multi-channel OpenEXR I/O, colour maps, and
// self-contained plots (heat maps with axes and a colour bar, line plots with a legend) drawn with a
// built-in bitmap font. Writes are atomic. Pixel row 0 is the top of the image everywhere.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "r2s2/core/array.h"

namespace r2s2 {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
  bool operator!=(const Rgb& o) const { return !(*this == o); }
};

struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes per pixel, row 0 = top

  RgbImage() = default;
  // A width x height image filled with one colour; sizes must be positive.
  RgbImage(int width, int height, Rgb fill = {255, 255, 255});
  // Unchecked pixel access (x = column, y = row from the top).
  Rgb at(int x, int y) const {
    const std::uint8_t* p = rgb.data() + (static_cast<std::size_t>(y) * width + x) * 3;
    return {p[0], p[1], p[2]};
  }
  void set(int x, int y, Rgb c) {
    std::uint8_t* p = rgb.data() + (static_cast<std::size_t>(y) * width + x) * 3;
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
  }
};

// ---- PNG -------------------------------------------------------------------------------------------------

// Writes an 8-bit RGB PNG atomically (encoded in memory, then write_file_atomic). Throws r2s2::Error on a
// zero size or a pixel buffer whose length is not width * height * 3.
void write_png(const std::string& path, const RgbImage& image);
// Reads 8-bit grey, grey+alpha, RGB, RGBA and palette PNGs (and grey below 8 bits) as RGB; alpha is
// discarded, stored colours are kept exactly (no gamma conversion). 16-bit and corrupt files throw
// r2s2::Error naming the file.
RgbImage read_png(const std::string& path);

// ---- OpenEXR ---------------------------------------------------------------------------------------------

struct ExrChannel {
  std::string name;   // e.g. "R", "G", "B", "depth", "object_id" or "layer.R"; unique, non-empty
  const float* data;  // width * height floats, row-major, row 0 = top
};
// Writes a scan-line OpenEXR file of float32 channels with lossless ZIP compression, atomically.
void write_exr(const std::string& path, int width, int height, const std::vector<ExrChannel>& channels);

struct ExrImage {
  int width = 0, height = 0;             // of the data window
  std::vector<std::string> names;        // in the file's channel-list order (alphabetical in OpenEXR)
  std::vector<std::vector<float>> data;  // one width * height plane per name, row 0 = top
  // The plane of the named channel; throws r2s2::Error if absent.
  const std::vector<float>& channel(const std::string& name) const;
};
// Reads every channel of a scan-line or tiled OpenEXR file as float32 (half and uint are converted).
ExrImage read_exr(const std::string& path);

// ---- Colour maps -----------------------------------------------------------------------------------------

// Perceptual maps with monotonically increasing luminance, approximated by interpolating a handful of
// anchor colours (Viridis, Magma), and a linear black-to-white ramp (Gray).
enum class Colormap { Viridis, Magma, Gray };
// Colour at t in [0, 1] (clamped; NaN gives the bottom colour).
Rgb colormap_color(Colormap map, double t);
// Grey used for NaN cells in heat maps.
constexpr Rgb kNanColor{150, 150, 150};
// Distinct colours for line-plot series; index wraps around the palette.
Rgb series_color(int index);

// ---- Text ------------------------------------------------------------------------------------------------

// Built-in proportional bitmap font: 7-pixel capitals, 2-pixel descenders, at integer scale factors.
// Covers printable ASCII plus UTF-8 "°", "µ" and "±"; other characters are drawn as a box.
int text_width(const std::string& text, int scale = 1, bool bold = false);
int text_height(int scale = 1);  // line height including descenders
// Draws text with its top-left corner at (x, y), clipped to the image. bold thickens strokes by a pixel.
void draw_text(RgbImage& image, int x, int y, const std::string& text, Rgb color, int scale = 1, bool bold = false);

// ---- Plots -----------------------------------------------------------------------------------------------

// Where the data area of a plot landed in the image (pixels; row 0 = top).
struct PlotArea {
  int left = 0, top = 0, width = 0, height = 0;
};

struct HeatmapOptions {
  std::string title;                  // drawn above the map; empty = none
  std::string x_label, y_label;       // axis labels including units, e.g. "azimuth (deg)"; empty = none
  std::string colorbar_label = "dB";  // label of the colour bar; empty = none
  // Data extent in axis units (metres, degrees, m/s): the outer edges of the first and last cells, so
  // column c spans [x_min + c dx, x_min + (c + 1) dx]. Row 0 is drawn at the top (y_max). Default [0, 1].
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;
  // Colours span [top - range, top] dB; values below are drawn with the bottom colour. Positive. Default 60.
  double dynamic_range_db = 60;
  // Top of the colour scale in dB, to draw several maps on one scale; NaN = the map's maximum. Default NaN.
  double max_db = std::numeric_limits<double>::quiet_NaN();
  bool input_is_power = true;  // true: values are linear power (>= 0) drawn as 10 log10; false: already dB
  // Pixels per data cell along each axis (nearest neighbour), raised per axis where needed to make the data
  // area at least 128 px, which the ticks need. Default 2.
  int scale = 2;
  // Data-area size in pixels overriding scale; 0 = cols * scale, rows * scale. When a target is smaller than
  // the data, each pixel shows the maximum of the cells it covers, so single-cell peaks stay visible.
  int target_width = 0, target_height = 0;
  Colormap colormap = Colormap::Viridis;  // default Viridis
  int text_scale = 0;                     // font scale factor; 0 = automatic (2 when the data area is >= 480 px)
};

struct HeatmapSummary {
  PlotArea plot_area;         // the data area
  double top_db = 0;          // dB value drawn with the top colour
  double bottom_db = 0;       // top_db - dynamic_range_db (and anything below it)
  std::size_t nan_cells = 0;  // cells drawn grey
};

// Renders a (rows, cols) map: row 0 of `values` is drawn at the TOP (y_max), col 0 at x_min; adds axes with
// ~5 labelled ticks per axis in axis units, axis labels, title and a colour bar with dB ticks. NaN cells
// are drawn grey. Throws r2s2::Error on an empty map, a bad extent or range, negative power or +Inf.
RgbImage render_heatmap(const Array2<float>& values, const HeatmapOptions& options, HeatmapSummary* summary = nullptr);

// 10 log10 of the largest finite value of a linear power map: HeatmapOptions::max_db that draws other maps on
// this one's scale. 0 when no value is finite and positive (an empty or all-zero map).
double max_power_db(const Array2<float>& power);

// Simple line plot (loss curves, probability-vs-separation curves): several named series, axes, legend.
struct LineSeries {
  std::string name;          // legend entry; empty = not listed
  std::vector<double> x, y;  // equal lengths; non-finite points (and y <= 0 on a log axis) break the line
};
struct LinePlotOptions {
  std::string title, x_label, y_label;  // empty = none
  bool log_y = false;                   // logarithmic y axis (base 10); default false
  int width = 800, height = 500;        // whole image in pixels; at least 200 x 150. Default 800 x 500
};
struct LinePlotSummary {
  PlotArea plot_area;           // the data area
  double x_min = 0, x_max = 1;  // axis range at the data area's left and right edges
  double y_min = 0, y_max = 1;  // axis range at the bottom and top edges (data units, also on log)
};
// Series get series_color(i); series with 30 points or fewer also get point markers.
RgbImage render_line_plot(const std::vector<LineSeries>& series, const LinePlotOptions& options,
                          LinePlotSummary* summary = nullptr);

}  // namespace r2s2
