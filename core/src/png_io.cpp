// PNG encode/decode: the one file that talks to libpng.
#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>

#include "r2s2/core/error.h"
#include "r2s2/core/image.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {

namespace {

// Largest side accepted on read: keeps width * height * 3 far from overflow and rejects absurd headers.
constexpr png_uint_32 kMaxPngSide = 1u << 16;

void check_image(const RgbImage& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0)
    throw Error(path + ": cannot write a PNG of size " + std::to_string(image.width) + " x " +
                std::to_string(image.height));
  const std::size_t expected = static_cast<std::size_t>(image.width) * image.height * 3;
  if (image.rgb.size() != expected)
    throw Error(path + ": pixel buffer holds " + std::to_string(image.rgb.size()) + " bytes, expected " +
                std::to_string(expected) + " for " + std::to_string(image.width) + " x " +
                std::to_string(image.height) + " RGB");
}

// ---- Decoding with libpng's classic API. libpng reports errors by longjmp, so the functions that call
// setjmp keep only trivially destructible locals and every C++ object lives in the caller.

struct MemorySource {
  const std::uint8_t* bytes;
  std::size_t size;
  std::size_t pos;
};

struct ErrorText {
  char message[200];
};

void read_from_memory(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<MemorySource*>(png_get_io_ptr(png));
  if (n > src->size - src->pos) png_error(png, "file is truncated");
  std::memcpy(out, src->bytes + src->pos, n);
  src->pos += n;
}

void on_error(png_structp png, png_const_charp message) {
  auto* text = static_cast<ErrorText*>(png_get_error_ptr(png));
  std::snprintf(text->message, sizeof(text->message), "%s", message);
  png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}  // warnings (e.g. bad CRC in ancillary chunks) are ignored

struct HeaderInfo {
  png_uint_32 width, height;
  int bit_depth, color_type;
};

// Reads the header and installs the transforms that turn any accepted layout into 8-bit RGB.
bool read_header(png_structp png, png_infop info, MemorySource* src, HeaderInfo* header) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_read_fn(png, src, read_from_memory);
  png_read_info(png, info);
  int interlace = 0, compression = 0, filter = 0;
  png_get_IHDR(png, info, &header->width, &header->height, &header->bit_depth, &header->color_type, &interlace,
               &compression, &filter);
  if (header->bit_depth > 8) return true;  // rejected by the caller with a clear message
  if (header->color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (header->color_type == PNG_COLOR_TYPE_GRAY && header->bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (header->color_type == PNG_COLOR_TYPE_GRAY || header->color_type == PNG_COLOR_TYPE_GRAY_ALPHA)
    png_set_gray_to_rgb(png);
  if (header->color_type & PNG_COLOR_MASK_ALPHA) png_set_strip_alpha(png);
  // A tRNS chunk would only add alpha, which is discarded anyway: it is not expanded.
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  return png_get_rowbytes(png, info) == static_cast<png_size_t>(header->width) * 3 && png_get_channels(png, info) == 3;
}

bool read_rows(png_structp png, png_infop info, png_bytep* rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, info);
  return true;
}

// Owns libpng's read structures for the C++ caller.
class PngReader {
 public:
  explicit PngReader(ErrorText* text) {
    png_ = png_create_read_struct(PNG_LIBPNG_VER_STRING, text, on_error, on_warning);
    if (png_) info_ = png_create_info_struct(png_);
  }
  ~PngReader() { png_destroy_read_struct(&png_, info_ ? &info_ : nullptr, nullptr); }
  PngReader(const PngReader&) = delete;
  PngReader& operator=(const PngReader&) = delete;
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

}  // namespace

void write_png(const std::string& path, const RgbImage& image) {
  check_image(image, path);
  png_image desc;
  std::memset(&desc, 0, sizeof(desc));
  desc.version = PNG_IMAGE_VERSION;
  desc.width = static_cast<png_uint_32>(image.width);
  desc.height = static_cast<png_uint_32>(image.height);
  desc.format = PNG_FORMAT_RGB;
  // The first call only measures the encoded size, the second encodes.
  png_alloc_size_t bytes = 0;
  if (!png_image_write_to_memory(&desc, nullptr, &bytes, 0, image.rgb.data(), 0, nullptr))
    throw Error(path + ": PNG encoding failed: " + desc.message);
  std::vector<std::uint8_t> encoded(bytes);
  if (!png_image_write_to_memory(&desc, encoded.data(), &bytes, 0, image.rgb.data(), 0, nullptr))
    throw Error(path + ": PNG encoding failed: " + desc.message);
  png_image_free(&desc);
  write_file_atomic(path, encoded.data(), bytes);
}

RgbImage read_png(const std::string& path) {
  std::vector<std::uint8_t> bytes = read_binary_file(path);
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0) throw Error(path + ": not a PNG file (bad signature)");
  ErrorText text{};
  PngReader reader(&text);
  if (!reader.png() || !reader.info()) throw Error(path + ": cannot initialise libpng");
  MemorySource src{bytes.data(), bytes.size(), 0};
  HeaderInfo header{};
  const bool layout_ok = read_header(reader.png(), reader.info(), &src, &header);
  if (text.message[0]) throw Error(path + ": corrupt PNG: " + text.message);
  if (header.bit_depth > 8)
    throw Error(path + ": " + std::to_string(header.bit_depth) + "-bit PNGs are not supported (8-bit only)");
  if (!layout_ok)
    throw Error(path + ": unsupported PNG layout (colour type " + std::to_string(header.color_type) + ")");
  if (header.width == 0 || header.height == 0 || header.width > kMaxPngSide || header.height > kMaxPngSide)
    throw Error(path + ": unsupported PNG size " + std::to_string(header.width) + " x " +
                std::to_string(header.height));

  RgbImage image;
  image.width = static_cast<int>(header.width);
  image.height = static_cast<int>(header.height);
  image.rgb.resize(static_cast<std::size_t>(image.width) * image.height * 3);
  std::vector<png_bytep> rows(header.height);
  for (png_uint_32 y = 0; y < header.height; ++y)
    rows[y] = image.rgb.data() + static_cast<std::size_t>(y) * image.width * 3;
  if (!read_rows(reader.png(), reader.info(), rows.data())) throw Error(path + ": corrupt PNG: " + text.message);
  return image;
}

}  // namespace r2s2
