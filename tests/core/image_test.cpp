#include "r2s2/core/image.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {
namespace {

namespace fs = std::filesystem;

class ImageFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("r2s2_image_test_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void expect_no_temporaries() const {
    for (const auto& e : fs::directory_iterator(dir_))
      EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
  void write_bytes(const std::string& name, const std::vector<std::uint8_t>& bytes) const {
    write_file_atomic(path(name), bytes.data(), bytes.size());
  }
  fs::path dir_;
};

// Runs f, which must throw r2s2::Error whose message contains every fragment.
template <class F>
void expect_error(F f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "no error; expected: " << fragments.front();
  } catch (const Error& e) {
    const std::string msg = e.what();
    for (const std::string& s : fragments) EXPECT_NE(msg.find(s), std::string::npos) << msg << "\n  lacks: " << s;
  }
}

RgbImage random_image(int w, int h, unsigned seed) {
  RgbImage img(w, h);
  std::mt19937 rng(seed);
  for (auto& b : img.rgb) b = static_cast<std::uint8_t>(rng() & 0xFF);
  return img;
}

// ---- PNG -------------------------------------------------------------------------------------------------

TEST_F(ImageFiles, PngRoundTripIsExact) {
  const RgbImage img = random_image(37, 23, 7);  // odd sizes: no row padding assumptions
  write_png(path("a.png"), img);
  const RgbImage back = read_png(path("a.png"));
  EXPECT_EQ(back.width, img.width);
  EXPECT_EQ(back.height, img.height);
  EXPECT_EQ(back.rgb, img.rgb);
  expect_no_temporaries();
}

// Hand-made PNGs (IHDR, one zlib IDAT, IEND) in layouts write_png never produces.
const std::vector<std::uint8_t> kGrey2x2 = {  // 8-bit grey, rows {0, 85}, {170, 255}
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52, 0x00, 0x00,
    0x00, 0x02, 0x00, 0x00, 0x00, 0x02, 0x08, 0x00, 0x00, 0x00, 0x00, 0x57, 0xdd, 0x52, 0xf8, 0x00, 0x00, 0x00,
    0x0e, 0x49, 0x44, 0x41, 0x54, 0x78, 0x9c, 0x63, 0x60, 0x08, 0x65, 0x58, 0xf5, 0x1f, 0x00, 0x03, 0xad, 0x01,
    0xff, 0x67, 0xfb, 0xca, 0x09, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
const std::vector<std::uint8_t> kRgba2x1 = {  // 8-bit RGBA, (10, 20, 30, alpha 0), (200, 100, 50, alpha 255)
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52, 0x00, 0x00, 0x00,
    0x02, 0x00, 0x00, 0x00, 0x01, 0x08, 0x06, 0x00, 0x00, 0x00, 0xf4, 0x22, 0x7f, 0x8a, 0x00, 0x00, 0x00, 0x11, 0x49,
    0x44, 0x41, 0x54, 0x78, 0x9c, 0x63, 0xe0, 0x12, 0x91, 0x63, 0x38, 0x91, 0x62, 0xf4, 0x1f, 0x00, 0x07, 0x48, 0x02,
    0x9a, 0xcf, 0x15, 0x5c, 0xfc, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
const std::vector<std::uint8_t> kGrey16 = {  // 16-bit grey 1 x 1
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52, 0x00,
    0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x10, 0x00, 0x00, 0x00, 0x00, 0x6a, 0xee, 0x47, 0x16, 0x00,
    0x00, 0x00, 0x0b, 0x49, 0x44, 0x41, 0x54, 0x78, 0x9c, 0x63, 0x10, 0x32, 0x01, 0x00, 0x00, 0x5b, 0x00,
    0x47, 0x96, 0xfb, 0x1b, 0x65, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};

TEST_F(ImageFiles, PngReadsGreyAndRgbaExactly) {
  write_bytes("grey.png", kGrey2x2);
  const RgbImage g = read_png(path("grey.png"));
  ASSERT_EQ(g.width, 2);
  ASSERT_EQ(g.height, 2);
  EXPECT_EQ(g.at(0, 0), (Rgb{0, 0, 0}));
  EXPECT_EQ(g.at(1, 0), (Rgb{85, 85, 85}));
  EXPECT_EQ(g.at(0, 1), (Rgb{170, 170, 170}));
  EXPECT_EQ(g.at(1, 1), (Rgb{255, 255, 255}));
  write_bytes("rgba.png", kRgba2x1);
  const RgbImage c = read_png(path("rgba.png"));
  ASSERT_EQ(c.width, 2);
  ASSERT_EQ(c.height, 1);
  EXPECT_EQ(c.at(0, 0), (Rgb{10, 20, 30}));  // alpha dropped, stored colour kept even where transparent
  EXPECT_EQ(c.at(1, 0), (Rgb{200, 100, 50}));
}

TEST_F(ImageFiles, PngBadInputThrowsNamingTheFile) {
  RgbImage img = random_image(4, 3, 1);
  img.rgb.pop_back();
  expect_error([&] { write_png(path("short.png"), img); }, {"short.png", "expected 36"});
  expect_error([&] { write_png(path("empty.png"), RgbImage()); }, {"empty.png", "0 x 0"});
  EXPECT_THROW(RgbImage(0, 5), Error);
  expect_error([&] { read_png(path("missing.png")); }, {"missing.png", "no such file"});
  write_bytes("text.png", {'n', 'o', 't', ' ', 'a', ' ', 'p', 'n', 'g', '!'});
  expect_error([&] { read_png(path("text.png")); }, {"text.png", "not a PNG"});
  write_bytes("g16.png", kGrey16);
  expect_error([&] { read_png(path("g16.png")); }, {"g16.png", "16-bit"});
  // A real file cut in half, and one with a flipped byte in the compressed pixel data.
  write_png(path("whole.png"), random_image(40, 40, 2));
  std::vector<std::uint8_t> bytes = read_binary_file(path("whole.png"));
  write_bytes("cut.png", std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + bytes.size() / 2));
  expect_error([&] { read_png(path("cut.png")); }, {"cut.png", "corrupt"});
  bytes[bytes.size() / 2] ^= 0x5A;
  write_bytes("flipped.png", bytes);
  expect_error([&] { read_png(path("flipped.png")); }, {"flipped.png", "corrupt"});
}

// ---- OpenEXR ---------------------------------------------------------------------------------------------

TEST_F(ImageFiles, ExrMultiChannelRoundTripIsBitExact) {
  const int w = 19, h = 7;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  std::vector<float> red(n), depth(n), id(n);
  std::mt19937 rng(3);
  std::normal_distribution<float> gauss(0.0f, 1e3f);
  for (std::size_t i = 0; i < n; ++i) {
    red[i] = gauss(rng);
    depth[i] = static_cast<float>(i) * 0.125f + 1e-3f;
    id[i] = static_cast<float>(i % 5);
  }
  // Values a lossy or half-float path would change.
  red[0] = std::numeric_limits<float>::denorm_min();
  red[1] = std::numeric_limits<float>::max();
  red[2] = -0.0f;
  red[3] = std::numeric_limits<float>::infinity();
  red[4] = 1.0f + std::numeric_limits<float>::epsilon();
  write_exr(path("a.exr"), w, h, {{"R", red.data()}, {"depth", depth.data()}, {"layer.object_id", id.data()}});
  expect_no_temporaries();
  const ExrImage back = read_exr(path("a.exr"));
  EXPECT_EQ(back.width, w);
  EXPECT_EQ(back.height, h);
  EXPECT_EQ(std::set<std::string>(back.names.begin(), back.names.end()),
            (std::set<std::string>{"R", "depth", "layer.object_id"}));
  ASSERT_EQ(back.data.size(), 3u);
  for (const auto& [name, plane] : std::vector<std::pair<std::string, const std::vector<float>*>>{
           {"R", &red}, {"depth", &depth}, {"layer.object_id", &id}}) {
    const std::vector<float>& got = back.channel(name);
    ASSERT_EQ(got.size(), n) << name;
    EXPECT_EQ(std::memcmp(got.data(), plane->data(), n * sizeof(float)), 0) << name;
  }
  EXPECT_THROW(back.channel("G"), Error);
}

TEST_F(ImageFiles, ExrBadInputThrowsNamingTheFile) {
  std::vector<float> plane(6, 1.0f);
  expect_error([&] { write_exr(path("z.exr"), 0, 3, {{"R", plane.data()}}); }, {"z.exr", "0 x 3"});
  expect_error([&] { write_exr(path("n.exr"), 2, 3, {}); }, {"n.exr", "no channels"});
  expect_error([&] { write_exr(path("d.exr"), 2, 3, {{"R", plane.data()}, {"R", plane.data()}}); }, {"d.exr", "twice"});
  expect_error([&] { write_exr(path("e.exr"), 2, 3, {{"", plane.data()}}); }, {"e.exr", "empty name"});
  expect_error([&] { write_exr(path("p.exr"), 2, 3, {{"R", nullptr}}); }, {"p.exr", "no data"});
  expect_error([&] { read_exr(path("missing.exr")); }, {"missing.exr", "no such file"});
  write_bytes("garbage.exr", std::vector<std::uint8_t>(64, 0x42));
  expect_error([&] { read_exr(path("garbage.exr")); }, {"garbage.exr", "not an OpenEXR"});
  // A valid header followed by missing pixel data, and a valid magic number followed by noise.
  std::vector<float> big(64 * 64);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = std::sin(0.01f * static_cast<float>(i));
  write_exr(path("whole.exr"), 64, 64, {{"R", big.data()}});
  std::vector<std::uint8_t> bytes = read_binary_file(path("whole.exr"));
  write_bytes("cut.exr", std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + bytes.size() * 3 / 4));
  expect_error([&] { read_exr(path("cut.exr")); }, {"cut.exr"});
  std::vector<std::uint8_t> noise(bytes.begin(), bytes.begin() + 8);
  std::mt19937 rng(5);
  for (int i = 0; i < 500; ++i) noise.push_back(static_cast<std::uint8_t>(rng() & 0xFF));
  write_bytes("noise.exr", noise);
  expect_error([&] { read_exr(path("noise.exr")); }, {"noise.exr"});
}

// ---- Colour maps -----------------------------------------------------------------------------------------

// CIE L* (0..100) of an sRGB colour.
double lightness(Rgb c) {
  auto lin = [](std::uint8_t v) {
    const double s = v / 255.0;
    return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
  };
  const double y = 0.2126 * lin(c.r) + 0.7152 * lin(c.g) + 0.0722 * lin(c.b);
  return y > 216.0 / 24389.0 ? 116.0 * std::cbrt(y) - 16.0 : y * 24389.0 / 27.0;
}

// Rounding each channel to 8 bits moves L* by up to ~0.2 at these lightnesses, so neighbouring fine
// samples may dip by that much; over 1/32 of the map a perceptual map must climb clearly.
constexpr double kQuantisationSlack = 0.25;  // L* units
constexpr double kMinRisePer32nd = 1.0;      // L* units; the maps span ~76-100 L*, i.e. ~2.4-3 per 32nd

TEST(Colormap, LightnessIncreasesMonotonically) {
  for (Colormap map : {Colormap::Viridis, Colormap::Magma, Colormap::Gray}) {
    constexpr int kFine = 1024;
    for (int i = 0; i < kFine; ++i)
      EXPECT_GE(lightness(colormap_color(map, (i + 1.0) / kFine)),
                lightness(colormap_color(map, double(i) / kFine)) - kQuantisationSlack)
          << "map " << static_cast<int>(map) << " at t = " << double(i) / kFine;
    for (int i = 0; i < 32; ++i)
      EXPECT_GT(lightness(colormap_color(map, (i + 1) / 32.0)) - lightness(colormap_color(map, i / 32.0)),
                kMinRisePer32nd)
          << "map " << static_cast<int>(map) << " at t = " << i / 32.0;
  }
}

TEST(Colormap, ClampsOutOfRangeAndNaN) {
  for (Colormap map : {Colormap::Viridis, Colormap::Magma, Colormap::Gray}) {
    EXPECT_EQ(colormap_color(map, -3.0), colormap_color(map, 0.0));
    EXPECT_EQ(colormap_color(map, std::nan("")), colormap_color(map, 0.0));
    EXPECT_EQ(colormap_color(map, 7.0), colormap_color(map, 1.0));
  }
  EXPECT_EQ(colormap_color(Colormap::Gray, 0.0), (Rgb{0, 0, 0}));
  EXPECT_EQ(colormap_color(Colormap::Gray, 1.0), (Rgb{255, 255, 255}));
}

// ---- Text ------------------------------------------------------------------------------------------------

// Bounding box of the pixels that differ from `background`.
struct Box {
  int x0 = std::numeric_limits<int>::max(), y0 = std::numeric_limits<int>::max(), x1 = -1, y1 = -1;
  int count = 0;
};
Box ink_box(const RgbImage& img, Rgb background, int x_from = 0, int y_from = 0, int x_to = -1, int y_to = -1) {
  if (x_to < 0) x_to = img.width;
  if (y_to < 0) y_to = img.height;
  Box b;
  for (int y = y_from; y < y_to; ++y)
    for (int x = x_from; x < x_to; ++x)
      if (img.at(x, y) != background) {
        b.x0 = std::min(b.x0, x), b.y0 = std::min(b.y0, y), b.x1 = std::max(b.x1, x), b.y1 = std::max(b.y1, y);
        ++b.count;
      }
  return b;
}

TEST(Text, InkFillsExactlyTheMeasuredBox) {
  for (int scale : {1, 3}) {
    const std::string text = "Hx 12.5";  // 'H' inks its first column, '5' its last; no descenders
    RgbImage img(200, 60);
    draw_text(img, 10, 5, text, {0, 0, 0}, scale);
    const Box b = ink_box(img, {255, 255, 255});
    EXPECT_EQ(b.x0, 10);
    EXPECT_EQ(b.y0, 5);
    EXPECT_EQ(b.x1, 10 + text_width(text, scale) - 1);
    EXPECT_EQ(b.y1, 5 + 7 * scale - 1);  // capitals are 7 font pixels tall
    EXPECT_LE(b.y1, 5 + text_height(scale) - 1);
  }
  EXPECT_EQ(text_width(""), 0);
  EXPECT_GT(text_width("ab"), text_width("a"));
  EXPECT_GT(text_width("ab", 1, true), text_width("ab"));
  EXPECT_LT(text_width("°"), text_width("€"));  // the 3-column degree glyph, not the 4-column missing-glyph box
  EXPECT_THROW(text_width("a", 0), Error);
}

// ---- Heat map --------------------------------------------------------------------------------------------

bool is_dark(Rgb c) { return c.r < 128 && c.g < 128 && c.b < 128; }

TEST(Heatmap, SingleBrightCellLandsAtItsPlace) {
  const std::size_t rows = 20, cols = 30, hot_r = 4, hot_c = 21;
  Array2<float> map(rows, cols, 1.0f);  // 0 dB everywhere
  map(hot_r, hot_c) = 1e6f;             // 60 dB
  HeatmapOptions opt;
  opt.scale = 6;
  opt.title = "one hot cell";
  HeatmapSummary s;
  const RgbImage img = render_heatmap(map, opt, &s);
  const PlotArea& a = s.plot_area;
  EXPECT_NEAR(s.top_db, 60.0, 1e-4);  // 10 log10(1e6), float rounding
  EXPECT_NEAR(s.bottom_db, 0.0, 1e-4);
  // 30 columns x 6 px is wide enough; 20 rows x 6 px is under the 128 px minimum, so rows get 7 px.
  constexpr int kMinDataSide = 128;
  const int cell_w = opt.scale, cell_h = (kMinDataSide + static_cast<int>(rows) - 1) / static_cast<int>(rows);
  EXPECT_EQ(a.width, static_cast<int>(cols) * cell_w);
  EXPECT_EQ(a.height, static_cast<int>(rows) * cell_h);
  // Margins hold the axes, labels and colour bar on every side.
  EXPECT_GT(a.left, 0);
  EXPECT_GT(a.top, 0);
  EXPECT_GT(img.width - (a.left + a.width), a.left);  // the colour bar makes the right margin widest
  EXPECT_GT(img.height - (a.top + a.height), 0);
  const Rgb hot = colormap_color(opt.colormap, 1.0), cold = colormap_color(opt.colormap, 0.0);
  int hot_pixels = 0;
  for (int y = a.top; y < a.top + a.height; ++y)
    for (int x = a.left; x < a.left + a.width; ++x) {
      const bool in_cell =
          (y - a.top) / cell_h == static_cast<int>(hot_r) && (x - a.left) / cell_w == static_cast<int>(hot_c);
      EXPECT_EQ(img.at(x, y), in_cell ? hot : cold) << "pixel " << x << ", " << y;
      hot_pixels += img.at(x, y) == hot;
    }
  EXPECT_EQ(hot_pixels, cell_w * cell_h);
}

// Tick marks must be at least this long for the probe row below the frame to hit them.
constexpr int kMinTickLength = 3;

TEST(Heatmap, TicksSitAtTheirAxisValuesAndAreLabelled) {
  Array2<float> map(50, 100, 1.0f);
  HeatmapOptions opt;
  opt.x_min = 0;
  opt.x_max = 50;  // ticks every 10 m
  opt.y_min = -10;
  opt.y_max = 10;
  opt.x_label = "x (m)";
  opt.y_label = "y (m)";
  HeatmapSummary s;
  const RgbImage img = render_heatmap(map, opt, &s);
  const PlotArea& a = s.plot_area;
  const int probe_row = a.top + a.height + kMinTickLength;  // below the frame line
  const int tick_20 = a.left + static_cast<int>(std::floor(20.0 / 50.0 * a.width));
  // 20 and 0 are multiples of every 1-2-2.5-5 step; 23.5 and 3.5 of none of those >= 1, and lie >= 2 px from
  // the nearest multiple of 1.
  const int between = a.left + static_cast<int>(std::floor(23.5 / 50.0 * a.width));
  EXPECT_TRUE(is_dark(img.at(tick_20, probe_row)));
  EXPECT_FALSE(is_dark(img.at(between, probe_row)));
  const int probe_col = a.left - 1 - kMinTickLength;
  EXPECT_TRUE(is_dark(img.at(probe_col, a.top + a.height / 2)));
  EXPECT_FALSE(is_dark(img.at(probe_col, a.top + static_cast<int>(std::floor((10.0 - 3.5) / 20.0 * a.height)))));
  // Labels: ink below the x ticks near x = 20, left of the y ticks, right of the colour bar.
  const Box below =
      ink_box(img, {255, 255, 255}, tick_20 - 12, a.top + a.height + kMinTickLength + 2, tick_20 + 13, img.height);
  EXPECT_GT(below.count, 10);
  EXPECT_GT(ink_box(img, {255, 255, 255}, 0, a.top, a.left - 1 - kMinTickLength, a.top + a.height).count, 20);
  EXPECT_GT(ink_box(img, {255, 255, 255}, img.width - 40, a.top, img.width, a.top + a.height).count, 20);
}

TEST(Heatmap, NaNCellsAreGreyAndDbInputUsesMaxDb) {
  Array2<float> map(3, 4, -50.0f);  // dB
  map(0, 0) = std::nanf("");
  map(1, 1) = 10.0f;
  map(2, 3) = -20.0f;
  HeatmapOptions opt;
  opt.input_is_power = false;
  opt.max_db = 10;
  opt.dynamic_range_db = 60;
  opt.colormap = Colormap::Magma;
  HeatmapSummary s;
  const RgbImage img = render_heatmap(map, opt, &s);
  const PlotArea& a = s.plot_area;
  auto cell = [&](int r, int c) { return img.at(a.left + c * a.width / 4, a.top + r * a.height / 3); };
  EXPECT_EQ(s.nan_cells, 1u);
  EXPECT_EQ(cell(0, 0), kNanColor);
  EXPECT_EQ(cell(1, 1), colormap_color(Colormap::Magma, 1.0));
  EXPECT_EQ(cell(2, 3), colormap_color(Colormap::Magma, 0.5));  // -20 dB is halfway down [-50, 10]
  EXPECT_EQ(cell(0, 1), colormap_color(Colormap::Magma, 0.0));
}

// The shared colour scale of eval's label and predicted maps: the largest finite power, NaN and +inf ignored.
TEST(Heatmap, MaxPowerDbIsTheLargestFinitePowerInDb) {
  Array2<float> map(2, 3, 0.0f);
  map(0, 1) = 100.0f;
  map(1, 0) = std::numeric_limits<float>::quiet_NaN();
  map(1, 2) = std::numeric_limits<float>::infinity();
  EXPECT_DOUBLE_EQ(max_power_db(map), 20.0);
  Array2<float> faint(1, 2, 0.0f);
  faint(0, 1) = 1e-3f;  // below 1: a negative dB top
  EXPECT_NEAR(max_power_db(faint), -30.0, 1e-5);  // 1e-3f is 1e-3 to float rounding
  EXPECT_EQ(max_power_db(Array2<float>(2, 2, 0.0f)), 0.0);  // nothing positive: 0 dB
  EXPECT_EQ(max_power_db(Array2<float>()), 0.0);
}

TEST(Heatmap, DownsamplingKeepsSingleCellPeaks) {
  Array2<float> map(10, 200, 1.0f);
  map(6, 137) = 1e3f;
  HeatmapOptions opt;
  opt.target_width = 50;  // four cells per pixel
  opt.target_height = 20;
  HeatmapSummary s;
  const RgbImage img = render_heatmap(map, opt, &s);
  const Rgb hot = colormap_color(opt.colormap, 1.0);
  int hot_pixels = 0;
  for (int y = 0; y < s.plot_area.height; ++y)
    for (int x = 0; x < s.plot_area.width; ++x)
      if (img.at(s.plot_area.left + x, s.plot_area.top + y) == hot) {
        ++hot_pixels;
        EXPECT_EQ(x, 137 * 50 / 200);
        EXPECT_EQ(y / 2, 6);  // two pixels per row
      }
  EXPECT_EQ(hot_pixels, 2);
}

TEST(Heatmap, BadInputThrows) {
  Array2<float> ok(4, 4, 1.0f);
  expect_error([] { render_heatmap(Array2<float>(0, 5), HeatmapOptions()); }, {"empty map"});
  HeatmapOptions o;
  o.x_max = o.x_min;
  expect_error([&] { render_heatmap(ok, o); }, {"x_max"});
  o = HeatmapOptions();
  o.y_min = std::nan("");
  expect_error([&] { render_heatmap(ok, o); }, {"finite"});
  o = HeatmapOptions();
  o.dynamic_range_db = 0;
  expect_error([&] { render_heatmap(ok, o); }, {"dynamic_range_db"});
  o = HeatmapOptions();
  o.scale = 0;
  expect_error([&] { render_heatmap(ok, o); }, {"scale"});
  Array2<float> neg(4, 4, 1.0f);
  neg(2, 3) = -1.0f;
  expect_error([&] { render_heatmap(neg, HeatmapOptions()); }, {"(2, 3)", "power"});
  neg(2, 3) = std::numeric_limits<float>::infinity();
  expect_error([&] { render_heatmap(neg, HeatmapOptions()); }, {"(2, 3)"});
}

// ---- Line plot -------------------------------------------------------------------------------------------

// Pixel holding the axis value, as the summary's ranges map it (vertical axes have their maximum on top).
int column_of(const LinePlotSummary& s, double x) {
  return s.plot_area.left + static_cast<int>(std::floor((x - s.x_min) / (s.x_max - s.x_min) * s.plot_area.width));
}
int row_of(const LinePlotSummary& s, double y, bool log_y) {
  const double f = log_y ? (std::log10(y) - std::log10(s.y_min)) / (std::log10(s.y_max) - std::log10(s.y_min))
                         : (y - s.y_min) / (s.y_max - s.y_min);
  return s.plot_area.top + static_cast<int>(std::floor((1 - f) * s.plot_area.height));
}

constexpr int kBeyondLine = 3;  // pixels from a 2-pixel line's centre that its ink cannot reach

TEST(LinePlot, SeriesGetDistinctColoursAtTheirPositions) {
  std::vector<LineSeries> series(3);
  for (int k = 0; k < 3; ++k) {
    series[k].name = "level " + std::to_string(k + 1);
    for (int i = 0; i <= 10; ++i) {
      series[k].x.push_back(i);
      series[k].y.push_back(k + 1.0);
    }
  }
  LinePlotOptions opt;
  opt.title = "three levels";
  LinePlotSummary s;
  const RgbImage img = render_line_plot(series, opt, &s);
  EXPECT_EQ(img.width, opt.width);
  EXPECT_EQ(img.height, opt.height);
  EXPECT_LE(s.x_min, 0.0);
  EXPECT_GE(s.x_max, 10.0);
  EXPECT_LE(s.y_min, 1.0);
  EXPECT_GE(s.y_max, 3.0);
  std::set<std::tuple<int, int, int>> colours;
  for (int k = 0; k < 3; ++k) {
    const Rgb c = series_color(k);
    colours.insert({c.r, c.g, c.b});
    // Between two markers the 2-pixel line fully covers the pixel holding its centre.
    EXPECT_EQ(img.at(column_of(s, 5.5), row_of(s, k + 1.0, false)), c) << "series " << k;
    // ... and ends within 2 pixels of it (half-width 1 plus half a pixel of anti-aliasing).
    EXPECT_NE(img.at(column_of(s, 5.5), row_of(s, k + 1.0, false) - kBeyondLine), c) << "series " << k;
  }
  EXPECT_EQ(colours.size(), 3u);
}

TEST(LinePlot, LogAxisPlacesDecadesEvenly) {
  LineSeries s1{"decay", {0, 1, 2, 3, 4}, {1e-3, 1e-2, 1e-1, 1, 10}};
  LinePlotOptions opt;
  opt.log_y = true;
  LinePlotSummary s;
  const RgbImage img = render_line_plot({s1}, opt, &s);
  EXPECT_LT(s.y_min, 1e-3);
  EXPECT_GT(s.y_max, 10.0);
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(img.at(column_of(s, s1.x[i]), row_of(s, s1.y[i], true)), series_color(0)) << "point " << i;
  // Evenly spaced decades: the middle point lies on the straight line between the ends.
  EXPECT_NEAR(row_of(s, 1e-1, true), (row_of(s, 1e-3, true) + row_of(s, 10, true)) / 2.0, 1.0);
  // Non-positive values are skipped on a log axis, not an error.
  LineSeries with_zero{"z", {0, 1, 2}, {0.0, 1.0, 2.0}};
  EXPECT_NO_THROW(render_line_plot({with_zero}, opt));
}

TEST(LinePlot, BadInputThrows) {
  LineSeries bad{"bad", {0, 1, 2}, {1, 2}};
  expect_error([&] { render_line_plot({bad}, LinePlotOptions()); }, {"'bad'", "3 x values but 2 y values"});
  expect_error([] { render_line_plot({}, LinePlotOptions()); }, {"no series"});
  expect_error(
      [] {
        render_line_plot({LineSeries{"a", {0, 1}, {0, 1}}}, LinePlotOptions{"", "", "", false, 50, 500});
      },
      {"image size"});
}

}  // namespace
}  // namespace r2s2
