// Colour maps, a built-in bitmap font and plot rendering (heat maps with axes and a colour bar, line plots
// with a legend). Everything is drawn directly into RgbImage pixels: no third-party library.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "r2s2/core/error.h"
#include "r2s2/core/image.h"

namespace r2s2 {

RgbImage::RgbImage(int w, int h, Rgb fill) {
  if (w <= 0 || h <= 0)
    throw Error("RgbImage: size must be positive, got " + std::to_string(w) + " x " + std::to_string(h));
  width = w;
  height = h;
  rgb.resize(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = fill.r;
    rgb[i + 1] = fill.g;
    rgb[i + 2] = fill.b;
  }
}

namespace {

// ---- Font ------------------------------------------------------------------------------------------------
// Glyphs are drawn on a 5 x 9 grid: rows 0-6 hold capitals and digits (baseline under row 6), rows 7-8 the
// descenders; lowercase x-height is 5 rows. Glyphs are proportional: each one's advance is its inked width
// plus one column. '#' is ink. Codes 1, 2, 3 stand for the UTF-8 characters degree, micro and plus-minus.
constexpr int kGlyphRows = 9;
constexpr int kCapRows = 7;
constexpr int kSheetGlyphWidth = 5;
constexpr int kSpaceAdvance = 3;
constexpr int kDegreeCode = 1, kMicroCode = 2, kPlusMinusCode = 3;

struct FontBand {
  const char* chars;
  const char* rows[kGlyphRows];
};

// clang-format off
const FontBand kFontSheet[] = {
    {"0123456789ABC",
     ".###. ..#.. .###. .###. ...#. ##### ..##. ##### .###. .###. .###. ####. .###.",
     "#...# .##.. #...# #...# ..##. #.... .#... ....# #...# #...# #...# #...# #...#",
     "#...# ..#.. ....# ....# .#.#. ####. #.... ...#. #...# #...# #...# #...# #....",
     "#...# ..#.. ...#. ..##. #..#. ....# ####. ..#.. .###. .#### ##### ####. #....",
     "#...# ..#.. ..#.. ....# ##### ....# #...# .#... #...# ....# #...# #...# #....",
     "#...# ..#.. .#... #...# ...#. #...# #...# .#... #...# ...#. #...# #...# #...#",
     ".###. .###. ##### .###. ...#. .###. .###. .#... .###. .##.. #...# ####. .###.",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... .....",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."},
    {"DEFGHIJKLMNOP",
     "####. ##### ##### .###. #...# .###. ..### #...# #.... #...# #...# .###. ####.",
     "#...# #.... #.... #...# #...# ..#.. ...#. #..#. #.... ##.## #...# #...# #...#",
     "#...# #.... #.... #.... #...# ..#.. ...#. #.#.. #.... #.#.# ##..# #...# #...#",
     "#...# ####. ####. #.### ##### ..#.. ...#. ##... #.... #.#.# #.#.# #...# ####.",
     "#...# #.... #.... #...# #...# ..#.. ...#. #.#.. #.... #...# #..## #...# #....",
     "#...# #.... #.... #...# #...# ..#.. #..#. #..#. #.... #...# #...# #...# #....",
     "####. ##### #.... .#### #...# .###. .##.. #...# ##### #...# #...# .###. #....",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... .....",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."},
    {"QRSTUVWXYZabc",
     ".###. ####. .#### ##### #...# #...# #...# #...# #...# ##### ..... #.... .....",
     "#...# #...# #.... ..#.. #...# #...# #...# #...# #...# ....# ..... #.... .....",
     "#...# #...# #.... ..#.. #...# #...# #...# .#.#. .#.#. ...#. .###. #.##. .####",
     "#...# ####. .###. ..#.. #...# #...# #.#.# ..#.. ..#.. ..#.. ....# ##..# #....",
     "#.#.# #.#.. ....# ..#.. #...# #...# #.#.# .#.#. ..#.. .#... .#### #...# #....",
     "#..#. #..#. ....# ..#.. #...# .#.#. #.#.# #...# ..#.. #.... #...# #...# #....",
     ".##.# #...# ####. ..#.. .###. ..#.. .#.#. #...# ..#.. ##### .#### ####. .####",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... .....",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."},
    {"defghijklmnop",
     "....# ..... ..##. ..... #.... ..#.. ...#. #.... .##.. ..... ..... ..... .....",
     "....# ..... .#... ..... #.... ..... ..... #.... ..#.. ..... ..... ..... .....",
     ".##.# .###. ###.. .#### #.##. .##.. ..##. #..#. ..#.. ##.#. #.##. .###. ####.",
     "#..## #...# .#... #...# ##..# ..#.. ...#. #.#.. ..#.. #.#.# ##..# #...# #...#",
     "#...# ##### .#... #...# #...# ..#.. ...#. ##... ..#.. #.#.# #...# #...# #...#",
     "#...# #.... .#... #...# #...# ..#.. ...#. #.#.. ..#.. #.#.# #...# #...# #...#",
     ".#### .###. .#... .#### #...# .###. ...#. #..#. .###. #.#.# #...# .###. ####.",
     "..... ..... ..... ....# ..... ..... #..#. ..... ..... ..... ..... ..... #....",
     "..... ..... ..... .###. ..... ..... .##.. ..... ..... ..... ..... ..... #...."},
    {"qrstuvwxyz.,:",
     "..... ..... ..... .#... ..... ..... ..... ..... ..... ..... ..... ..... .....",
     "..... ..... ..... .#... ..... ..... ..... ..... ..... ..... ..... ..... .....",
     ".#### #.##. .#### ###.. #...# #...# #...# #...# #...# ##### ..... ..... .....",
     "#...# ##..# #.... .#... #...# #...# #...# .#.#. #...# ...#. ..... ..... #....",
     "#...# #.... .###. .#... #...# #...# #.#.# ..#.. #...# ..#.. ..... ..... .....",
     "#...# #.... ....# .#... #..## .#.#. #.#.# .#.#. #...# .#... ..... ..... .....",
     ".#### #.... ####. ..##. .##.# ..#.. .#.#. #...# .#### ##### #.... .#... #....",
     "....# ..... ..... ..... ..... ..... ..... ..... ....# ..... ..... #.... .....",
     "....# ..... ..... ..... ..... ..... ..... ..... .###. ..... ..... ..... ....."},
    {";-+=/\\()[]%*#",
     "..... ..... ..... ..... ....# #.... ..#.. #.... ###.. ###.. ##... ..... .#.#.",
     "..... ..... ..#.. ..... ....# #.... .#... .#... #.... ..#.. ##..# ..#.. .#.#.",
     "..... ..... ..#.. ##### ...#. .#... #.... ..#.. #.... ..#.. ...#. #.#.# #####",
     ".#... ####. ##### ..... ..#.. ..#.. #.... ..#.. #.... ..#.. ..#.. .###. .#.#.",
     "..... ..... ..#.. ##### .#... ...#. #.... ..#.. #.... ..#.. .#... #.#.# #####",
     "..... ..... ..#.. ..... #.... ....# .#... .#... #.... ..#.. #..## ..#.. .#.#.",
     ".#... ..... ..... ..... #.... ....# ..#.. #.... ###.. ###.. ...## ..... .#.#.",
     "#.... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... .....",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."},
    {"'\"!?&<>_|^~@$",
     "#.... #.#.. #.... .###. .##.. ...#. #.... ..... #.... ..#.. ..... .###. ..#..",
     "#.... #.#.. #.... #...# #..#. ..#.. .#... ..... #.... .#.#. ..... #...# .####",
     "..... ..... #.... ....# #.#.. .#... ..#.. ..... #.... #...# ..... #.### #.#..",
     "..... ..... #.... ...#. .#... #.... ...#. ..... #.... ..... .#..# #.#.# .###.",
     "..... ..... #.... ..#.. #.#.# .#... ..#.. ..... #.... ..... #.##. #.##. ..#.#",
     "..... ..... ..... ..... #..#. ..#.. .#... ..... #.... ..... ..... #.... ####.",
     "..... ..... #.... ..#.. .##.# ...#. #.... ..... #.... ..... ..... .#### ..#..",
     "..... ..... ..... ..... ..... ..... ..... ##### #.... ..... ..... ..... .....",
     "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."},
    {"{}`\x01\x02\x03",
     "..#.. #.... #.... .#... ..... ..#..",
     ".#... .#... .#... #.#.. ..... ..#..",
     ".#... .#... ..... .#... #...# #####",
     "#.... ..#.. ..... ..... #...# ..#..",
     ".#... .#... ..... ..... #...# ..#..",
     ".#... .#... ..... ..... ##..# .....",
     "..#.. #.... ..... ..... #.##. #####",
     "..... ..... ..... ..... #.... .....",
     "..... ..... ..... ..... #.... ....."},
};
// clang-format on

struct Glyph {
  std::uint8_t bits[kGlyphRows] = {};  // bit c = ink in column c (relative to `left`)
  int width = 0;                       // inked columns
};

struct Font {
  Glyph glyphs[128];
  bool defined[128] = {};
  Glyph box;  // drawn for characters the font lacks
};

const Font& font() {
  static const Font instance = [] {
    Font f;
    for (const FontBand& band : kFontSheet) {
      const std::size_t n = std::strlen(band.chars);
      for (std::size_t i = 0; i < n; ++i) {
        const auto code = static_cast<unsigned char>(band.chars[i]);
        int lo = kSheetGlyphWidth, hi = -1;
        for (const char* row : band.rows)
          for (int c = 0; c < kSheetGlyphWidth; ++c)
            if (row[i * (kSheetGlyphWidth + 1) + c] == '#') lo = std::min(lo, c), hi = std::max(hi, c);
        Glyph g;
        g.width = hi >= lo ? hi - lo + 1 : 0;
        for (int r = 0; r < kGlyphRows; ++r)
          for (int c = lo; c <= hi; ++c)
            if (band.rows[r][i * (kSheetGlyphWidth + 1) + c] == '#')
              g.bits[r] |= static_cast<std::uint8_t>(1u << (c - lo));
        f.glyphs[code] = g;
        f.defined[code] = true;
      }
    }
    f.box.width = 4;
    for (int r = 0; r < kCapRows; ++r) f.box.bits[r] = (r == 0 || r == kCapRows - 1) ? 0xF : 0x9;
    return f;
  }();
  return instance;
}

// Decodes UTF-8 into font codes: ASCII as is, the three supported non-ASCII characters as their codes,
// anything else as -1 (drawn as a box).
std::vector<int> decode_text(const std::string& text) {
  std::vector<int> codes;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      codes.push_back(c >= 0x20 ? c : -1);
      continue;
    }
    std::size_t len = (c >= 0xF0) ? 4 : (c >= 0xE0) ? 3 : (c >= 0xC0) ? 2 : 1;
    int code = -1;
    if (len == 2 && i + 1 < text.size()) {
      const auto d = static_cast<unsigned char>(text[i + 1]);
      if (c == 0xC2 && d == 0xB0) code = kDegreeCode;
      if ((c == 0xC2 && d == 0xB5) || (c == 0xCE && d == 0xBC)) code = kMicroCode;
      if (c == 0xC2 && d == 0xB1) code = kPlusMinusCode;
    }
    codes.push_back(code);
    i += len - 1;
  }
  return codes;
}

const Glyph& glyph_for(int code) {
  const Font& f = font();
  if (code >= 0 && code < 128 && f.defined[code]) return f.glyphs[code];
  return f.box;
}

void check_text_scale(int scale) {
  if (scale < 1 || scale > 16) throw Error("text scale must be in [1, 16], got " + std::to_string(scale));
}

// Text rendered into a coverage mask (1 = ink), so it can be blitted straight or rotated.
struct TextMask {
  int width = 0, height = 0;
  std::vector<std::uint8_t> ink;
};

TextMask render_text(const std::string& text, int scale, bool bold) {
  TextMask m;
  m.width = text_width(text, scale, bold);
  m.height = text_height(scale);
  m.ink.assign(static_cast<std::size_t>(m.width) * m.height, 0);
  auto plot = [&](int fx, int fy) {
    for (int dy = 0; dy < scale; ++dy)
      for (int dx = 0; dx < scale; ++dx) {
        const int x = fx * scale + dx, y = fy * scale + dy;
        if (x < m.width && y < m.height) m.ink[static_cast<std::size_t>(y) * m.width + x] = 1;
      }
  };
  int pen = 0;  // in font pixels
  for (int code : decode_text(text)) {
    if (code == ' ') {
      pen += kSpaceAdvance;
      continue;
    }
    const Glyph& g = glyph_for(code);
    for (int r = 0; r < kGlyphRows; ++r)
      for (int c = 0; c < g.width; ++c)
        if (g.bits[r] & (1u << c)) plot(pen + c, r);
    pen += g.width + 1 + (bold ? 1 : 0);
  }
  if (bold) {
    // Thicken every stroke by one pixel to the right, except where that would close a one-pixel gap
    // (which would merge the stems of m, w, # at scale 1).
    const std::vector<std::uint8_t> thin = m.ink;
    auto ink = [&](int x, int y) { return x < m.width && thin[static_cast<std::size_t>(y) * m.width + x] != 0; };
    for (int y = 0; y < m.height; ++y)
      for (int x = 0; x + 1 < m.width; ++x)
        if (ink(x, y) && !ink(x + 1, y) && !ink(x + 2, y)) m.ink[static_cast<std::size_t>(y) * m.width + x + 1] = 1;
  }
  return m;
}

// Blits a mask with its top-left at (x, y); rotated = a quarter turn anticlockwise (reads bottom to top),
// so the footprint is mask.height wide and mask.width tall.
void blit(RgbImage& img, const TextMask& m, int x, int y, Rgb color, bool rotated) {
  for (int my = 0; my < m.height; ++my)
    for (int mx = 0; mx < m.width; ++mx) {
      if (!m.ink[static_cast<std::size_t>(my) * m.width + mx]) continue;
      const int px = rotated ? x + my : x + mx;
      const int py = rotated ? y + (m.width - 1 - mx) : y + my;
      if (px >= 0 && py >= 0 && px < img.width && py < img.height) img.set(px, py, color);
    }
}

// ---- Drawing primitives ----------------------------------------------------------------------------------

void fill_rect(RgbImage& img, int x, int y, int w, int h, Rgb c) {
  const int x0 = std::max(0, x), y0 = std::max(0, y);
  const int x1 = std::min(img.width, x + w), y1 = std::min(img.height, y + h);
  for (int yy = y0; yy < y1; ++yy)
    for (int xx = x0; xx < x1; ++xx) img.set(xx, yy, c);
}

// Outline of the w x h rectangle whose inside starts at (x, y): the border lies just outside it.
void frame_rect(RgbImage& img, int x, int y, int w, int h, Rgb c) {
  fill_rect(img, x - 1, y - 1, w + 2, 1, c);
  fill_rect(img, x - 1, y + h, w + 2, 1, c);
  fill_rect(img, x - 1, y, 1, h, c);
  fill_rect(img, x + w, y, 1, h, c);
}

std::uint8_t mix(std::uint8_t a, std::uint8_t b, double t) {
  return static_cast<std::uint8_t>(std::lround(a + (b - a) * t));
}

void blend_pixel(RgbImage& img, int x, int y, Rgb c, double alpha) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height || alpha <= 0) return;
  const Rgb o = img.at(x, y);
  img.set(x, y, {mix(o.r, c.r, alpha), mix(o.g, c.g, alpha), mix(o.b, c.b, alpha)});
}

// Style shared by all plots.
constexpr Rgb kBackground{255, 255, 255};
constexpr Rgb kInk{25, 25, 25};        // text
constexpr Rgb kAxisColor{60, 60, 60};  // frames and tick marks
constexpr Rgb kGridColor{228, 228, 228};
constexpr Rgb kLegendBorder{185, 185, 185};

// ---- Axes and ticks --------------------------------------------------------------------------------------

// Maps axis values to continuous pixel coordinates: lo at `origin`, hi at `origin + length` (or the other way
// round when flipped, as for vertical axes whose top is the maximum).
struct AxisMap {
  double lo = 0, hi = 1;
  bool log = false;
  double origin = 0, length = 1;
  bool flip = false;

  double fraction(double v) const {
    if (log) return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    return (v - lo) / (hi - lo);
  }
  double coord(double v) const {
    const double f = fraction(v);
    return flip ? origin + (1 - f) * length : origin + f * length;
  }
  // Pixel row/column holding the value, clamped to the frame lines just outside the data area.
  int pixel(double v) const {
    const double c = std::floor(coord(v));
    const double lo_px = origin - 1, hi_px = origin + length;
    return static_cast<int>(std::clamp(c, lo_px, hi_px));
  }
};

struct Tick {
  double value;
  std::string label;
};

// Step from {1, 2, 2.5, 5} x 10^k whose interval count over span is closest (in ratio) to `target`.
double nice_step(double span, int target) {
  const double raw = span / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double best = mag, best_err = std::numeric_limits<double>::infinity();
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    const double err = std::fabs(std::log(span / (m * mag) / target));
    if (err < best_err - 1e-12) best = m * mag, best_err = err;
  }
  return best;
}

std::string trim_exponent(std::string s) {
  // "1.5e-05" -> "1.5e-5", "2e+06" -> "2e6"
  const auto e = s.find('e');
  if (e == std::string::npos) return s;
  std::string mant = s.substr(0, e), ex = s.substr(e + 1);
  bool neg = !ex.empty() && ex[0] == '-';
  if (!ex.empty() && (ex[0] == '-' || ex[0] == '+')) ex = ex.substr(1);
  while (ex.size() > 1 && ex[0] == '0') ex = ex.substr(1);
  return mant + "e" + (neg ? "-" : "") + ex;
}

// Label for a tick value on a grid of spacing `step`: just enough decimals to tell ticks apart.
std::string format_tick(double v, double step) {
  if (std::fabs(v) < step * 1e-6) v = 0;  // no "-0" or "1e-17" at the origin
  const double e = std::floor(std::log10(step));
  const bool quarter = std::fabs(step / std::pow(10.0, e) - 2.5) < 1e-6;
  char buf[64];
  if (std::fabs(v) >= 1e6 || step < 1e-4) {
    const int sig =
        v == 0 ? 0 : std::max(0, static_cast<int>(std::floor(std::log10(std::fabs(v))) - e) + (quarter ? 1 : 0));
    std::snprintf(buf, sizeof(buf), "%.*e", sig, v);
    return v == 0 ? "0" : trim_exponent(buf);
  }
  const int decimals = std::max(0, static_cast<int>(-e) + (quarter ? 1 : 0));
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::vector<Tick> linear_ticks(double lo, double hi, int target) {
  const double step = nice_step(hi - lo, target);
  std::vector<Tick> ticks;
  const double first = std::ceil(lo / step - 1e-9);
  for (int i = 0;; ++i) {
    const double v = (first + i) * step;
    if (v > hi + step * 1e-9) break;
    ticks.push_back({v, format_tick(v, step)});
  }
  return ticks;
}

std::string format_power_of_ten(int k) {
  if (k >= 0 && k <= 4) return "1" + std::string(static_cast<std::size_t>(k), '0');
  if (k < 0 && k >= -3) return "0." + std::string(static_cast<std::size_t>(-k - 1), '0') + "1";
  return "1e" + std::to_string(k);
}

// Decade ticks on a log axis (every n-th decade when there are many), with minor ticks at 2..9 x 10^k;
// ranges spanning under two decade marks fall back to linear ticks.
std::vector<Tick> log_ticks(double lo, double hi, int target, std::vector<double>* minor) {
  const int k0 = static_cast<int>(std::ceil(std::log10(lo) - 1e-9));
  const int k1 = static_cast<int>(std::floor(std::log10(hi) + 1e-9));
  if (k1 - k0 + 1 < 2) return linear_ticks(lo, hi, target);
  const int stride = std::max(1, (k1 - k0 + 1 + target - 1) / target);
  std::vector<Tick> ticks;
  for (int k = k0; k <= k1; ++k)
    if (k % stride == 0) ticks.push_back({std::pow(10.0, k), format_power_of_ten(k)});
  if (stride == 1)
    for (int k = k0 - 1; k <= k1; ++k)
      for (int m = 2; m <= 9; ++m) {
        const double v = m * std::pow(10.0, k);
        if (v > lo && v < hi) minor->push_back(v);
      }
  return ticks;
}

// Ticks whose labels fit along an axis of `pixels` length: horizontal labels must not touch (a gap of
// `gap`), vertical ones need a text line each. Starts from `target` ticks and thins out until they fit.
std::vector<Tick> fitting_ticks(const AxisMap& axis, int target, bool horizontal, int text_scale, int gap,
                                std::vector<double>* minor) {
  std::vector<Tick> ticks;
  for (int t = target; t >= 1; --t) {
    std::vector<double> minor_try;
    ticks = axis.log ? log_ticks(axis.lo, axis.hi, t, &minor_try) : linear_ticks(axis.lo, axis.hi, t);
    bool fits = true;
    for (std::size_t i = 1; i < ticks.size() && fits; ++i) {
      const double d = std::fabs(axis.coord(ticks[i].value) - axis.coord(ticks[i - 1].value));
      const double need =
          horizontal ? (text_width(ticks[i].label, text_scale) + text_width(ticks[i - 1].label, text_scale)) / 2.0 + gap
                     : text_height(text_scale) + gap;
      fits = d >= need;
    }
    if (fits || t == 1) {
      if (minor) *minor = minor_try;
      return ticks;
    }
  }
  return ticks;
}

int max_label_width(const std::vector<Tick>& ticks, int scale) {
  int w = 0;
  for (const Tick& t : ticks) w = std::max(w, text_width(t.label, scale));
  return w;
}

// Sizes derived from the text scale, shared by both plot kinds.
struct Metrics {
  int scale, text_h, cap_h, tick_len, gap, pad;
  explicit Metrics(int s)
      : scale(s), text_h(text_height(s)), cap_h(kCapRows * s), tick_len(3 + 2 * s), gap(3 * s), pad(10 * s) {}
};

// Tick marks (outside the frame) and labels for a horizontal axis below the area or a vertical one left of it.
void draw_x_ticks(RgbImage& img, const AxisMap& axis, const std::vector<Tick>& ticks, int frame_row, const Metrics& m) {
  for (const Tick& t : ticks) {
    const int x = axis.pixel(t.value);
    fill_rect(img, x, frame_row + 1, 1, m.tick_len, kAxisColor);
    const TextMask label = render_text(t.label, m.scale, false);
    blit(img, label, x - label.width / 2, frame_row + 1 + m.tick_len + m.gap, kInk, false);
  }
}

void draw_y_ticks(RgbImage& img, const AxisMap& axis, const std::vector<Tick>& ticks, int frame_col, const Metrics& m,
                  bool labels_on_right) {
  const int dir = labels_on_right ? 1 : -1;
  for (const Tick& t : ticks) {
    const int y = axis.pixel(t.value);
    fill_rect(img, labels_on_right ? frame_col + 1 : frame_col - m.tick_len, y, m.tick_len, 1, kAxisColor);
    const TextMask label = render_text(t.label, m.scale, false);
    const int edge = frame_col + dir * (1 + m.tick_len + m.gap);
    blit(img, label, labels_on_right ? edge : edge - label.width + 1, y - m.cap_h / 2, kInk, false);
  }
}

void draw_centered(RgbImage& img, const std::string& text, int center_x, int y, int scale, bool bold) {
  if (text.empty()) return;
  const TextMask mask = render_text(text, scale, bold);
  const int x = std::clamp(center_x - mask.width / 2, 0, std::max(0, img.width - mask.width));
  blit(img, mask, x, y, kInk, false);
}

// Vertical text reading bottom to top, centred on center_y, its left edge at x.
void draw_vertical(RgbImage& img, const std::string& text, int x, int center_y, int scale) {
  if (text.empty()) return;
  const TextMask mask = render_text(text, scale, false);
  const int y = std::clamp(center_y - mask.width / 2, 0, std::max(0, img.height - mask.width));
  blit(img, mask, x, y, kInk, true);
}

void require_finite(double v, const char* what, const char* where) {
  if (!std::isfinite(v)) throw Error(std::string(where) + ": " + what + " must be finite, got " + std::to_string(v));
}

// ---- Colour maps -----------------------------------------------------------------------------------------
// Nine anchors at t = 0, 1/8, ..., 1, interpolated linearly in sRGB. The anchors' luminance rises
// monotonically, so the interpolated maps' does too (up to 8-bit rounding).
constexpr int kAnchors = 9;
const Rgb kViridisAnchors[kAnchors] = {{68, 1, 84},    {71, 45, 123}, {59, 82, 139},  {44, 114, 142}, {33, 145, 140},
                                       {40, 174, 128}, {94, 201, 98}, {173, 220, 48}, {253, 231, 37}};
const Rgb kMagmaAnchors[kAnchors] = {{0, 0, 4},      {28, 16, 68},   {79, 18, 123},   {129, 37, 129}, {181, 54, 122},
                                     {229, 80, 100}, {251, 136, 97}, {254, 194, 135}, {252, 253, 191}};

// Qualitative palette: hues far apart, similar weight on white.
const Rgb kSeriesPalette[] = {{31, 102, 178}, {232, 110, 20}, {44, 152, 64}, {206, 40, 48},  {128, 88, 180},
                              {140, 86, 70},  {222, 98, 178}, {96, 96, 96},  {168, 170, 30}, {20, 168, 190}};

}  // namespace

Rgb colormap_color(Colormap map, double t) {
  if (!(t > 0)) t = 0;  // also NaN
  if (t > 1) t = 1;
  if (map == Colormap::Gray) {
    const auto v = static_cast<std::uint8_t>(std::lround(t * 255));
    return {v, v, v};
  }
  const Rgb* a = map == Colormap::Magma ? kMagmaAnchors : kViridisAnchors;
  const double pos = t * (kAnchors - 1);
  const int i = std::min(kAnchors - 2, static_cast<int>(pos));
  const double f = pos - i;
  return {mix(a[i].r, a[i + 1].r, f), mix(a[i].g, a[i + 1].g, f), mix(a[i].b, a[i + 1].b, f)};
}

Rgb series_color(int index) {
  constexpr int n = static_cast<int>(sizeof(kSeriesPalette) / sizeof(kSeriesPalette[0]));
  return kSeriesPalette[((index % n) + n) % n];
}

int text_width(const std::string& text, int scale, bool bold) {
  check_text_scale(scale);
  int w = 0;
  for (int code : decode_text(text)) w += code == ' ' ? kSpaceAdvance : glyph_for(code).width + 1 + (bold ? 1 : 0);
  return w > 0 ? (w - 1) * scale : 0;
}

int text_height(int scale) {
  check_text_scale(scale);
  return kGlyphRows * scale;
}

void draw_text(RgbImage& image, int x, int y, const std::string& text, Rgb color, int scale, bool bold) {
  blit(image, render_text(text, scale, bold), x, y, color, false);
}

// ---- Heat map --------------------------------------------------------------------------------------------

namespace {

// Cell ranges [first, last) shown by each of `pixels` output pixels along an axis of `cells` cells: the
// nearest cell when upsampling, every covered cell when downsampling (so a one-cell peak never vanishes).
std::vector<std::pair<std::size_t, std::size_t>> cell_ranges(std::size_t cells, int pixels) {
  std::vector<std::pair<std::size_t, std::size_t>> r(static_cast<std::size_t>(pixels));
  const std::size_t n = static_cast<std::size_t>(pixels);
  for (std::size_t p = 0; p < n; ++p) {
    if (n >= cells) {
      const std::size_t c = std::min(cells - 1, ((2 * p + 1) * cells) / (2 * n));
      r[p] = {c, c + 1};
    } else {
      r[p] = {p * cells / n, std::max(p * cells / n + 1, (p + 1) * cells / n)};
    }
  }
  return r;
}

constexpr int kMaxPlotSide = 1 << 14;  // pixels; guards against absurd sizes
constexpr int kMinDataSide = 128;      // pixels; smaller heat maps cannot carry readable ticks

}  // namespace

namespace {

void check_heatmap_inputs(const Array2<float>& values, const HeatmapOptions& opt, const char* where) {
  const std::size_t rows = values.rows(), cols = values.cols();
  if (rows == 0 || cols == 0)
    throw Error(std::string(where) + ": empty map (" + std::to_string(rows) + " x " + std::to_string(cols) + ")");
  for (double v : {opt.x_min, opt.x_max, opt.y_min, opt.y_max}) require_finite(v, "the extent", where);
  if (!(opt.x_max > opt.x_min)) throw Error(std::string(where) + ": x_max must exceed x_min");
  if (!(opt.y_max > opt.y_min)) throw Error(std::string(where) + ": y_max must exceed y_min");
  if (!(opt.dynamic_range_db > 0) || !std::isfinite(opt.dynamic_range_db))
    throw Error(std::string(where) + ": dynamic_range_db must be positive and finite, got " +
                std::to_string(opt.dynamic_range_db));
  if (std::isinf(opt.max_db)) throw Error(std::string(where) + ": max_db must be finite or NaN");
  if (opt.target_width < 0 || opt.target_height < 0) throw Error(std::string(where) + ": target sizes must be >= 0");
  if ((opt.target_width == 0 || opt.target_height == 0) && opt.scale < 1)
    throw Error(std::string(where) + ": scale must be >= 1, got " + std::to_string(opt.scale));
  if (opt.text_scale < 0) throw Error(std::string(where) + ": text_scale must be >= 0");
}

// The map in dB (power input: 10 log10, 0 -> -inf), its NaN count and its largest finite value.
std::vector<float> heatmap_db(const Array2<float>& values, const HeatmapOptions& opt, const char* where,
                              std::size_t& nan_cells, double& data_top) {
  const std::size_t rows = values.rows(), cols = values.cols();
  std::vector<float> db(rows * cols);
  nan_cells = 0;
  data_top = -std::numeric_limits<double>::infinity();
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c) {
      const float v = values(r, c);
      float d = v;
      if (std::isnan(v)) {
        ++nan_cells;
      } else if (opt.input_is_power) {
        if (v < 0 || std::isinf(v))
          throw Error(std::string(where) + ": cell (" + std::to_string(r) + ", " + std::to_string(c) + ") holds " +
                      std::to_string(v) + ", not a finite non-negative power");
        d = 10.0f * std::log10(v);  // 0 -> -inf, drawn with the bottom colour
      } else if (v == std::numeric_limits<float>::infinity()) {
        throw Error(std::string(where) + ": cell (" + std::to_string(r) + ", " + std::to_string(c) + ") is +Inf dB");
      }
      db[r * cols + c] = d;
      if (std::isfinite(d)) data_top = std::max(data_top, static_cast<double>(d));
    }
  return db;
}

}  // namespace

RgbImage render_heatmap(const Array2<float>& values, const HeatmapOptions& opt, HeatmapSummary* summary) {
  const char* where = "render_heatmap";
  const std::size_t rows = values.rows(), cols = values.cols();
  check_heatmap_inputs(values, opt, where);
  // Pixels along an axis: the target, or `scale` per cell raised until the area is legible.
  auto area_side = [&](std::size_t cells, int target) -> long long {
    if (target > 0) return target;
    const long long per_cell = std::max<long long>(
        opt.scale, (kMinDataSide + static_cast<long long>(cells) - 1) / static_cast<long long>(cells));
    return static_cast<long long>(cells) * per_cell;
  };
  const long long w_req = area_side(cols, opt.target_width), h_req = area_side(rows, opt.target_height);
  if (w_req > kMaxPlotSide || h_req > kMaxPlotSide)
    throw Error(std::string(where) + ": data area of " + std::to_string(w_req) + " x " + std::to_string(h_req) +
                " pixels is too large (max " + std::to_string(kMaxPlotSide) + ")");
  const int W = static_cast<int>(w_req), H = static_cast<int>(h_req);

  std::size_t nan_cells = 0;
  double data_top = 0;
  const std::vector<float> db = heatmap_db(values, opt, where, nan_cells, data_top);
  const double top_db = !std::isnan(opt.max_db) ? opt.max_db : std::isfinite(data_top) ? data_top : 0.0;
  const double bottom_db = top_db - opt.dynamic_range_db;

  // Layout.
  const Metrics m(opt.text_scale > 0 ? opt.text_scale : (std::max(W, H) >= 480 ? 2 : 1));
  AxisMap xa{opt.x_min, opt.x_max, false, 0, static_cast<double>(W), false};
  AxisMap ya{opt.y_min, opt.y_max, false, 0, static_cast<double>(H), true};
  AxisMap ca{bottom_db, top_db, false, 0, static_cast<double>(H), true};
  const std::vector<Tick> xt = fitting_ticks(xa, 5, true, m.scale, 3 * m.gap, nullptr);
  const std::vector<Tick> yt = fitting_ticks(ya, 5, false, m.scale, m.gap, nullptr);
  const std::vector<Tick> ct = fitting_ticks(ca, 6, false, m.scale, m.gap, nullptr);
  const int bar_gap = 6 * m.scale + 6, bar_w = 8 * m.scale + 6;
  const int ylab_w = max_label_width(yt, m.scale), clab_w = max_label_width(ct, m.scale);
  const int first_x_half = xt.empty() ? 0 : text_width(xt.front().label, m.scale) / 2;

  int left = m.pad + (opt.y_label.empty() ? 0 : m.text_h + 2 * m.gap) + ylab_w + m.gap + m.tick_len + 1;
  left = std::max(left, m.pad + first_x_half);
  int top = m.pad + (opt.title.empty() ? 0 : m.text_h + 2 * m.gap) + m.cap_h / 2;
  int bottom = 1 + m.tick_len + m.gap + m.text_h + (opt.x_label.empty() ? 0 : 2 * m.gap + m.text_h) + m.pad;
  int right = 1 + bar_gap + bar_w + 1 + m.tick_len + m.gap + clab_w +
              (opt.colorbar_label.empty() ? 0 : 2 * m.gap + m.text_h) + m.pad;
  // Widen the margins where the title or x label (centred on the data area) or the vertical labels (centred
  // beside it) are longer than the image would otherwise be.
  const int half_text_w = std::max(text_width(opt.title, m.scale, true), text_width(opt.x_label, m.scale)) / 2;
  left += std::max(0, m.pad + half_text_w - W / 2 - left);
  right += std::max(0, m.pad + half_text_w - (W - W / 2) - right);
  const int half_text_h = std::max(text_width(opt.y_label, m.scale), text_width(opt.colorbar_label, m.scale)) / 2;
  top += std::max(0, m.pad + half_text_h - H / 2 - top);
  bottom += std::max(0, m.pad + half_text_h - (H - H / 2) - bottom);
  RgbImage img(left + W + right, top + H + bottom, kBackground);
  xa.origin = left;
  ya.origin = top;
  ca.origin = top;

  // Data area.
  const auto col_range = cell_ranges(cols, W), row_range = cell_ranges(rows, H);
  for (int py = 0; py < H; ++py)
    for (int px = 0; px < W; ++px) {
      float best = std::numeric_limits<float>::quiet_NaN();
      for (std::size_t r = row_range[py].first; r < row_range[py].second; ++r)
        for (std::size_t c = col_range[px].first; c < col_range[px].second; ++c) {
          const float d = db[r * cols + c];
          if (!std::isnan(d) && (std::isnan(best) || d > best)) best = d;
        }
      img.set(left + px, top + py,
              std::isnan(best) ? kNanColor : colormap_color(opt.colormap, (best - bottom_db) / opt.dynamic_range_db));
    }
  frame_rect(img, left, top, W, H, kAxisColor);
  draw_x_ticks(img, xa, xt, top + H, m);
  draw_y_ticks(img, ya, yt, left - 1, m, false);

  // Colour bar: the top row shows the top colour.
  const int bar_x = left + W + 1 + bar_gap;
  for (int py = 0; py < H; ++py) {
    const Rgb c = colormap_color(opt.colormap, 1.0 - (py + 0.5) / H);
    fill_rect(img, bar_x, top + py, bar_w, 1, c);
  }
  frame_rect(img, bar_x, top, bar_w, H, kAxisColor);
  draw_y_ticks(img, ca, ct, bar_x + bar_w, m, true);

  // Text.
  if (!opt.title.empty())
    draw_centered(img, opt.title, left + W / 2, top - m.cap_h / 2 - 2 * m.gap - m.text_h, m.scale, true);
  if (!opt.x_label.empty())
    draw_centered(img, opt.x_label, left + W / 2, top + H + 1 + m.tick_len + m.gap + m.text_h + 2 * m.gap, m.scale,
                  false);
  if (!opt.y_label.empty())
    draw_vertical(img, opt.y_label, left - 1 - m.tick_len - m.gap - ylab_w - 2 * m.gap - m.text_h, top + H / 2,
                  m.scale);
  if (!opt.colorbar_label.empty())
    draw_vertical(img, opt.colorbar_label, bar_x + bar_w + 1 + m.tick_len + m.gap + clab_w + 2 * m.gap, top + H / 2,
                  m.scale);

  if (summary) {
    summary->plot_area = {left, top, W, H};
    summary->top_db = top_db;
    summary->bottom_db = bottom_db;
    summary->nan_cells = nan_cells;
  }
  return img;
}

double max_power_db(const Array2<float>& power) {
  float top = 0;
  for (std::size_t i = 0; i < power.size(); ++i)
    if (std::isfinite(power.data()[i])) top = std::max(top, power.data()[i]);
  return top > 0 ? 10.0 * std::log10(top) : 0.0;
}

// ---- Line plot -------------------------------------------------------------------------------------------

namespace {

constexpr std::size_t kMaxPointsWithMarkers = 30;

// Distance from (px, py) to the segment a-b.
double segment_distance(double px, double py, double ax, double ay, double bx, double by) {
  const double dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / len2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  const double ex = ax + t * dx - px, ey = ay + t * dy - py;
  return std::sqrt(ex * ex + ey * ey);
}

// Anti-aliased coverage of one series over the data area: max of its strokes' coverage per pixel, so
// joints are not painted twice.
class Coverage {
 public:
  Coverage(int x0, int y0, int w, int h) : x0_(x0), y0_(y0), w_(w), h_(h), c_(static_cast<std::size_t>(w) * h, 0.0f) {}
  // A stroke of half-width hw (pixels) from a to b in image coordinates; hw with equal ends draws a dot.
  void stroke(double ax, double ay, double bx, double by, double hw) {
    const int xa = std::max(x0_, static_cast<int>(std::floor(std::min(ax, bx) - hw - 1)));
    const int xb = std::min(x0_ + w_ - 1, static_cast<int>(std::ceil(std::max(ax, bx) + hw + 1)));
    const int ya = std::max(y0_, static_cast<int>(std::floor(std::min(ay, by) - hw - 1)));
    const int yb = std::min(y0_ + h_ - 1, static_cast<int>(std::ceil(std::max(ay, by) + hw + 1)));
    for (int y = ya; y <= yb; ++y)
      for (int x = xa; x <= xb; ++x) {
        const double d = segment_distance(x + 0.5, y + 0.5, ax, ay, bx, by);
        const float cov = static_cast<float>(std::clamp(hw + 0.5 - d, 0.0, 1.0));
        float& cell = c_[static_cast<std::size_t>(y - y0_) * w_ + (x - x0_)];
        cell = std::max(cell, cov);
      }
  }
  void paint(RgbImage& img, Rgb color) const {
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < w_; ++x) blend_pixel(img, x0_ + x, y0_ + y, color, c_[static_cast<std::size_t>(y) * w_ + x]);
  }
  // Sum of coverage inside a rectangle (image coordinates), to place the legend where it hides least.
  double sum(int x, int y, int w, int h) const {
    double s = 0;
    for (int yy = std::max(y, y0_); yy < std::min(y + h, y0_ + h_); ++yy)
      for (int xx = std::max(x, x0_); xx < std::min(x + w, x0_ + w_); ++xx)
        s += c_[static_cast<std::size_t>(yy - y0_) * w_ + (xx - x0_)];
    return s;
  }

 private:
  int x0_, y0_, w_, h_;
  std::vector<float> c_;
};

// [lo, hi] with a margin of `margin` of the span each side; a single value gets a unit-sized window.
void padded_range(double lo, double hi, double margin, double* out_lo, double* out_hi) {
  if (!(hi > lo)) {
    const double half = lo == 0 ? 0.5 : std::fabs(lo) * 0.1;
    lo -= half;
    hi += half;
  }
  const double pad = (hi - lo) * margin;
  *out_lo = lo - pad;
  *out_hi = hi + pad;
}

}  // namespace

namespace {

void check_line_plot_inputs(const std::vector<LineSeries>& series, const LinePlotOptions& opt, const char* where) {
  if (opt.width < 200 || opt.height < 150 || opt.width > kMaxPlotSide || opt.height > kMaxPlotSide)
    throw Error(std::string(where) + ": image size " + std::to_string(opt.width) + " x " + std::to_string(opt.height) +
                " is outside [200, " + std::to_string(kMaxPlotSide) + "] x [150, " + std::to_string(kMaxPlotSide) +
                "]");
  if (series.empty()) throw Error(std::string(where) + ": no series to plot");
  for (std::size_t i = 0; i < series.size(); ++i)
    if (series[i].x.size() != series[i].y.size())
      throw Error(std::string(where) + ": series " + std::to_string(i) + " '" + series[i].name + "' has " +
                  std::to_string(series[i].x.size()) + " x values but " + std::to_string(series[i].y.size()) +
                  " y values");
}

bool plottable(const LinePlotOptions& opt, double x, double y) {
  return std::isfinite(x) && std::isfinite(y) && (!opt.log_y || y > 0);
}

// The data extent of every plottable point, padded; a log axis for log_y.
void data_axes(const std::vector<LineSeries>& series, const LinePlotOptions& opt, AxisMap& xa, AxisMap& ya) {
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const LineSeries& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (plottable(opt, s.x[i], s.y[i])) {
        const double y = opt.log_y ? std::log10(s.y[i]) : s.y[i];
        x_lo = std::min(x_lo, s.x[i]);
        x_hi = std::max(x_hi, s.x[i]);
        y_lo = std::min(y_lo, y);
        y_hi = std::max(y_hi, y);
      }
  if (!std::isfinite(x_lo)) x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;  // nothing plottable: empty unit axes
  padded_range(x_lo, x_hi, 0.02, &xa.lo, &xa.hi);
  padded_range(y_lo, y_hi, 0.05, &ya.lo, &ya.hi);
  if (opt.log_y) {
    ya.log = true;
    ya.lo = std::pow(10.0, ya.lo);
    ya.hi = std::pow(10.0, ya.hi);
  }
  ya.flip = true;
}

// The plot area in pixels.
struct LineArea {
  int left = 0, top = 0, W = 0, H = 0;
};

// Each series' line (and markers when it has few points), anti-aliased; returns each one's coverage, for the
// legend's placement.
std::vector<Coverage> draw_series(RgbImage& img, const std::vector<LineSeries>& series, const LinePlotOptions& opt,
                                  const AxisMap& xa, const AxisMap& ya, const LineArea& a, const Metrics& m,
                                  std::vector<bool>& markers) {
  const double half_width = 1.0 * m.scale, marker_radius = 2.5 * m.scale + 0.5;
  std::vector<Coverage> covers;
  for (std::size_t si = 0; si < series.size(); ++si) {
    const LineSeries& s = series[si];
    Coverage cov(a.left, a.top, a.W, a.H);
    const bool with_markers = s.x.size() <= kMaxPointsWithMarkers;
    bool have_prev = false;
    double px = 0, py = 0;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!plottable(opt, s.x[i], s.y[i])) {
        have_prev = false;
        continue;
      }
      const double x = xa.coord(s.x[i]), y = ya.coord(s.y[i]);
      const bool next_usable = i + 1 < s.x.size() && plottable(opt, s.x[i + 1], s.y[i + 1]);
      if (have_prev)
        cov.stroke(px, py, x, y, half_width);
      else if (!next_usable)
        cov.stroke(x, y, x, y, marker_radius);  // isolated point
      if (with_markers) cov.stroke(x, y, x, y, marker_radius);
      px = x;
      py = y;
      have_prev = true;
    }
    cov.paint(img, series_color(static_cast<int>(si)));
    covers.push_back(std::move(cov));
    markers.push_back(with_markers);
  }
  return covers;
}

// Legend in the inside corner where it hides the least ink.
void draw_legend(RgbImage& img, const std::vector<LineSeries>& series, const std::vector<Coverage>& covers,
                 const std::vector<bool>& markers, const LineArea& a, const Metrics& m) {
  const double half_width = 1.0 * m.scale, marker_radius = 2.5 * m.scale + 0.5;
  std::vector<std::size_t> listed;
  int name_w = 0;
  for (std::size_t i = 0; i < series.size(); ++i)
    if (!series[i].name.empty()) {
      listed.push_back(i);
      name_w = std::max(name_w, text_width(series[i].name, m.scale));
    }
  const int swatch = 22 * m.scale, row_h = m.text_h + 4 * m.scale, inner = 6 * m.scale, inset = 8 * m.scale;
  const int box_w = inner + swatch + 2 * m.gap + name_w + inner,
            box_h = 2 * inner + static_cast<int>(listed.size()) * row_h - 4 * m.scale;
  if (listed.empty() || box_w + 2 * inset > a.W || box_h + 2 * inset > a.H) return;
  const int xs[2] = {a.left + a.W - inset - box_w, a.left + inset}, ys[2] = {a.top + inset, a.top + a.H - inset - box_h};
  int best_x = xs[0], best_y = ys[0];
  double best = std::numeric_limits<double>::infinity();
  for (int yi = 0; yi < 2; ++yi)
    for (int xi = 0; xi < 2; ++xi) {
      double hidden = 0;
      for (const Coverage& c : covers) hidden += c.sum(xs[xi], ys[yi], box_w, box_h);
      if (hidden < best - 1e-9) best = hidden, best_x = xs[xi], best_y = ys[yi];
    }
  fill_rect(img, best_x, best_y, box_w, box_h, kBackground);
  frame_rect(img, best_x, best_y, box_w, box_h, kLegendBorder);
  for (std::size_t k = 0; k < listed.size(); ++k) {
    const std::size_t si = listed[k];
    const int row_top = best_y + inner + static_cast<int>(k) * row_h;
    const int mid = row_top + m.cap_h / 2;
    Coverage sw(best_x, best_y, box_w, box_h);
    const double x0 = best_x + inner, x1 = x0 + swatch;
    sw.stroke(x0, mid + 0.5, x1, mid + 0.5, half_width);
    if (markers[si]) sw.stroke((x0 + x1) / 2, mid + 0.5, (x0 + x1) / 2, mid + 0.5, marker_radius);
    sw.paint(img, series_color(static_cast<int>(si)));
    draw_text(img, static_cast<int>(x1) + 2 * m.gap, row_top, series[si].name, kInk, m.scale);
  }
}

}  // namespace

RgbImage render_line_plot(const std::vector<LineSeries>& series, const LinePlotOptions& opt, LinePlotSummary* summary) {
  const char* where = "render_line_plot";
  check_line_plot_inputs(series, opt, where);
  AxisMap xa, ya;
  data_axes(series, opt, xa, ya);

  // Layout: vertical sizes depend only on text; the left margin on the y labels.
  const Metrics m(opt.width >= 1400 || opt.height >= 900 ? 2 : 1);
  const int top = m.pad + (opt.title.empty() ? 0 : m.text_h + 2 * m.gap) + m.cap_h / 2;
  const int bottom = 1 + m.tick_len + m.gap + m.text_h + (opt.x_label.empty() ? 0 : 2 * m.gap + m.text_h) + m.pad;
  const int H = opt.height - top - bottom;
  ya.origin = top;
  ya.length = H;
  std::vector<double> y_minor;
  const std::vector<Tick> yt = fitting_ticks(ya, std::clamp(H / 60, 3, 8), false, m.scale, 2 * m.gap, &y_minor);
  const int left =
      m.pad + (opt.y_label.empty() ? 0 : m.text_h + 2 * m.gap) + max_label_width(yt, m.scale) + m.gap + m.tick_len + 1;
  const int right = m.pad + 12 * m.scale;  // room for half of the last x label
  const int W = opt.width - left - right;
  if (W < 50 || H < 40) throw Error(std::string(where) + ": image too small for its labels");
  xa.origin = left;
  xa.length = W;
  const std::vector<Tick> xt = fitting_ticks(xa, std::clamp(W / 90, 3, 10), true, m.scale, 4 * m.gap, nullptr);
  const LineArea area{left, top, W, H};

  RgbImage img(opt.width, opt.height, kBackground);
  for (const Tick& t : xt) fill_rect(img, xa.pixel(t.value), top, 1, H, kGridColor);
  for (const Tick& t : yt) fill_rect(img, left, ya.pixel(t.value), W, 1, kGridColor);
  std::vector<bool> markers;
  const std::vector<Coverage> covers = draw_series(img, series, opt, xa, ya, area, m, markers);

  // Axes.
  frame_rect(img, left, top, W, H, kAxisColor);
  draw_x_ticks(img, xa, xt, top + H, m);
  draw_y_ticks(img, ya, yt, left - 1, m, false);
  for (double v : y_minor) fill_rect(img, left - 1 - m.tick_len / 2, ya.pixel(v), m.tick_len / 2, 1, kAxisColor);
  if (!opt.title.empty()) draw_centered(img, opt.title, left + W / 2, m.pad, m.scale, true);
  if (!opt.x_label.empty())
    draw_centered(img, opt.x_label, left + W / 2, top + H + 1 + m.tick_len + m.gap + m.text_h + 2 * m.gap, m.scale,
                  false);
  if (!opt.y_label.empty()) draw_vertical(img, opt.y_label, m.pad, top + H / 2, m.scale);
  draw_legend(img, series, covers, markers, area, m);

  if (summary) {
    summary->plot_area = {left, top, W, H};
    summary->x_min = xa.lo;
    summary->x_max = xa.hi;
    summary->y_min = ya.lo;
    summary->y_max = ya.hi;
  }
  return img;
}

}  // namespace r2s2
