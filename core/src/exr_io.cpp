// OpenEXR float32 multi-channel I/O: the one file that talks to OpenEXR. Files are encoded in memory and
// written with write_file_atomic (temporary file + rename), and read from memory, so every failure is
// reported with the file's name.
#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <set>

#include "r2s2/core/error.h"
#include "r2s2/core/image.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {

namespace {

// Largest side accepted on read: rejects absurd data windows before allocating.
constexpr long long kMaxExrSide = 1 << 16;

class MemoryOStream : public Imf::OStream {
 public:
  explicit MemoryOStream(const std::string& name) : Imf::OStream(name.c_str()) {}
  void write(const char c[], int n) override {
    const std::size_t end = pos_ + static_cast<std::size_t>(n);
    if (end > bytes_.size()) bytes_.resize(end);
    std::memcpy(bytes_.data() + pos_, c, static_cast<std::size_t>(n));
    pos_ = end;
  }
  uint64_t tellp() override { return pos_; }
  void seekp(uint64_t pos) override { pos_ = static_cast<std::size_t>(pos); }
  const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
  std::size_t pos_ = 0;
};

class MemoryIStream : public Imf::IStream {
 public:
  MemoryIStream(const std::string& name, const std::vector<std::uint8_t>& bytes)
      : Imf::IStream(name.c_str()), bytes_(bytes) {}
  // OpenEXR's contract: throw if fewer than n bytes are left, return false after reading the last byte.
  bool read(char c[], int n) override {
    if (n < 0 || static_cast<std::size_t>(n) > bytes_.size() - std::min(pos_, bytes_.size()))
      throw Iex::InputExc("unexpected end of file");
    std::memcpy(c, bytes_.data() + pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return pos_ < bytes_.size();
  }
  uint64_t tellg() override { return pos_; }
  void seekg(uint64_t pos) override { pos_ = static_cast<std::size_t>(pos); }

 private:
  const std::vector<std::uint8_t>& bytes_;
  std::size_t pos_ = 0;
};

}  // namespace

void write_exr(const std::string& path, int width, int height, const std::vector<ExrChannel>& channels) {
  if (width <= 0 || height <= 0)
    throw Error(path + ": cannot write an EXR of size " + std::to_string(width) + " x " + std::to_string(height));
  if (channels.empty()) throw Error(path + ": no channels to write");
  std::set<std::string> seen;
  for (const ExrChannel& c : channels) {
    if (c.name.empty()) throw Error(path + ": EXR channel with an empty name");
    if (!seen.insert(c.name).second) throw Error(path + ": EXR channel '" + c.name + "' given twice");
    if (!c.data) throw Error(path + ": EXR channel '" + c.name + "' has no data");
  }
  MemoryOStream stream(path);
  try {
    Imf::Header header(width, height);
    header.compression() = Imf::ZIP_COMPRESSION;  // lossless
    for (const ExrChannel& c : channels) header.channels().insert(c.name, Imf::Channel(Imf::FLOAT));
    Imf::FrameBuffer frame;
    const std::size_t x_stride = sizeof(float), y_stride = sizeof(float) * static_cast<std::size_t>(width);
    for (const ExrChannel& c : channels)
      // OpenEXR takes a mutable pointer for both directions; writing only reads it.
      frame.insert(c.name,
                   Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(c.data)), x_stride, y_stride));
    Imf::OutputFile out(stream, header);
    out.setFrameBuffer(frame);
    out.writePixels(height);
  } catch (const std::exception& e) {
    throw Error(path + ": EXR encoding failed: " + e.what());
  }
  write_file_atomic(path, stream.bytes().data(), stream.bytes().size());
}

const std::vector<float>& ExrImage::channel(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return data[i];
  throw Error("EXR image has no channel '" + name + "'");
}

ExrImage read_exr(const std::string& path) {
  std::vector<std::uint8_t> bytes = read_binary_file(path);
  static const std::uint8_t kMagic[4] = {0x76, 0x2f, 0x31, 0x01};
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 4) != 0)
    throw Error(path + ": not an OpenEXR file (bad magic number)");
  ExrImage image;
  try {
    MemoryIStream stream(path, bytes);
    Imf::InputFile in(stream);
    if (!in.isComplete()) throw Error(path + ": EXR file is incomplete (truncated or missing scan lines)");
    const Imath::Box2i window = in.header().dataWindow();
    const long long w = static_cast<long long>(window.max.x) - window.min.x + 1;
    const long long h = static_cast<long long>(window.max.y) - window.min.y + 1;
    if (w <= 0 || h <= 0 || w > kMaxExrSide || h > kMaxExrSide)
      throw Error(path + ": unsupported EXR data window " + std::to_string(w) + " x " + std::to_string(h));
    image.width = static_cast<int>(w);
    image.height = static_cast<int>(h);
    Imf::FrameBuffer frame;
    for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it) {
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1)
        throw Error(path + ": EXR channel '" + it.name() + "' is subsampled, which is not supported");
      image.names.emplace_back(it.name());
      image.data.emplace_back(static_cast<std::size_t>(w * h));
    }
    if (image.names.empty()) throw Error(path + ": EXR file has no channels");
    for (std::size_t i = 0; i < image.names.size(); ++i)
      frame.insert(image.names[i], Imf::Slice::Make(Imf::FLOAT, image.data[i].data(), window));
    in.setFrameBuffer(frame);
    in.readPixels(window.min.y, window.max.y);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(path + ": corrupt or unsupported EXR: " + e.what());
  }
  return image;
}

}  // namespace r2s2
