// NumPy .npy reading and writing (npy.h), with every header field checked against the bytes present.
#include "r2s2/core/npy.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>

#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {

namespace {

std::size_t dtype_size(NpyDtype d) {
  switch (d) {
    case NpyDtype::Int16: return 2;
    case NpyDtype::Float32: return 4;
    case NpyDtype::Complex64: return 8;
  }
  return 0;
}

const char* dtype_descr(NpyDtype d) {
  switch (d) {
    case NpyDtype::Int16: return "<i2";
    case NpyDtype::Float32: return "<f4";
    case NpyDtype::Complex64: return "<c8";
  }
  return "";
}

}  // namespace

std::size_t NpyArray::element_count() const {
  std::size_t n = 1;
  for (std::size_t s : shape) n *= s;
  return n;
}

namespace {

// The header of an .npy image whose first `available` bytes are at f and whose whole size is file_size.
NpyHeader parse_header(const std::uint8_t* f, std::size_t available, std::size_t file_size, const std::string& source) {
  static const char magic[] = "\x93NUMPY";
  if (available < 10 || std::memcmp(f, magic, 6) != 0) throw Error(source + ": not a .npy file (bad magic)");
  const int major = f[6];
  std::size_t header_len = 0, header_start = 0;
  if (major == 1) {
    header_len = f[8] | (f[9] << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (available < 12) throw Error(source + ": truncated .npy header");
    header_len = static_cast<std::size_t>(f[8]) | (static_cast<std::size_t>(f[9]) << 8) |
                 (static_cast<std::size_t>(f[10]) << 16) | (static_cast<std::size_t>(f[11]) << 24);
    header_start = 12;
  } else {
    throw Error(source + ": unsupported .npy format version " + std::to_string(major));
  }
  if (header_start + header_len > available) throw Error(source + ": truncated .npy header");
  std::string header(reinterpret_cast<const char*>(f + header_start), header_len);

  std::smatch m;
  if (!std::regex_search(header, m, std::regex("'descr'\\s*:\\s*'([^']*)'")))
    throw Error(source + ": malformed .npy header (no descr): " + header);
  const std::string descr = m[1];
  NpyHeader out;
  if (descr == "<i2" || descr == "|i2") out.dtype = NpyDtype::Int16;
  else if (descr == "<f4") out.dtype = NpyDtype::Float32;
  else if (descr == "<c8") out.dtype = NpyDtype::Complex64;
  else throw Error(source + ": unsupported dtype '" + descr + "' (supported: <i2, <f4, <c8)");
  if (!std::regex_search(header, m, std::regex("'fortran_order'\\s*:\\s*(True|False)")))
    throw Error(source + ": malformed .npy header (no fortran_order)");
  if (m[1] == "True") throw Error(source + ": Fortran-ordered arrays are not supported; save with C order");
  if (!std::regex_search(header, m, std::regex("'shape'\\s*:\\s*\\(([^)]*)\\)")))
    throw Error(source + ": malformed .npy header (no shape)");
  // Each dimension is a non-negative decimal integer; their product must not overflow before it is compared
  // with the bytes actually present (a hostile header must not turn into a huge allocation).
  const std::string dims = m[1];
  const std::string shape_text = "(" + dims + ")";
  std::size_t elements = 1;
  bool overflow = false;
  std::size_t pos = 0;
  while (pos <= dims.size()) {
    const std::size_t comma = std::min(dims.find(',', pos), dims.size());
    std::string token = dims.substr(pos, comma - pos);
    token.erase(0, token.find_first_not_of(" \t"));
    token.erase(token.find_last_not_of(" \t") + 1);
    pos = comma + 1;
    if (token.empty()) {
      if (comma == dims.size()) break;  // the trailing comma of a 1-tuple, or an empty shape
      throw Error(source + ": malformed .npy shape " + shape_text + " (empty dimension)");
    }
    if (token.find_first_not_of("0123456789") != std::string::npos)
      throw Error(source + ": .npy shape " + shape_text + " has dimension '" + token +
                  "'; dimensions must be non-negative integers");
    if (token.size() > 19) throw Error(source + ": .npy shape " + shape_text + ": dimension " + token + " is too large");
    const std::size_t d = static_cast<std::size_t>(std::stoull(token));
    if (d != 0 && elements > std::numeric_limits<std::size_t>::max() / d) overflow = true;
    elements *= d;
    out.shape.push_back(d);
  }
  const std::size_t data_start = header_start + header_len;
  const std::size_t found = file_size - data_start;
  if (overflow || elements > std::numeric_limits<std::size_t>::max() / dtype_size(out.dtype))
    throw Error(source + ": .npy shape " + shape_text + " claims more data than any file can hold (" +
                std::to_string(found) + " bytes after the header)");
  const std::size_t expected = elements * dtype_size(out.dtype);
  if (found < expected)
    throw Error(source + ": truncated data: expected " + std::to_string(expected) + " bytes, found " +
                std::to_string(found));
  if (found > expected)
    throw Error(source + ": trailing data: expected " + std::to_string(expected) + " bytes, found " +
                std::to_string(found));
  out.data_offset = data_start;
  out.data_bytes = expected;
  return out;
}

}  // namespace

NpyArray parse_npy(const std::vector<std::uint8_t>& f, const std::string& source) {
  const NpyHeader h = parse_header(f.data(), f.size(), f.size(), source);
  NpyArray out;
  out.dtype = h.dtype;
  out.shape = h.shape;
  out.bytes.assign(f.begin() + static_cast<long>(h.data_offset), f.end());
  return out;
}

NpyHeader read_npy_header(const std::string& path) {
  require_regular_file(path);
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(path + ": cannot read its size: " + ec.message());
  // Format 1.0 headers are at most 10 + 65535 bytes; 2.0/3.0 headers of this library's dtypes are far shorter.
  std::vector<std::uint8_t> head(static_cast<std::size_t>(std::min<std::uintmax_t>(size, 1u << 20)));
  std::ifstream in(path, std::ios::binary);
  if (!in || (!head.empty() && !in.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()))))
    throw Error(path + ": cannot read the .npy header");
  return parse_header(head.data(), head.size(), static_cast<std::size_t>(size), path);
}


NpyArray read_npy(const std::string& path) { return parse_npy(read_binary_file(path), path); }

void write_npy(const std::string& path, const NpyArray& a) {
  std::string shape = "(";
  for (std::size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + (a.shape.size() == 1 ? "," : (i + 1 < a.shape.size() ? ", " : ""));
  shape += ")";
  std::string header = std::string("{'descr': '") + dtype_descr(a.dtype) + "', 'fortran_order': False, 'shape': " + shape + ", }";
  // Pad so the data starts on a 64-byte boundary, header ends with '\n'.
  std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  if (header.size() > 65535) throw Error(path + ": .npy header too long");
  std::vector<std::uint8_t> out;
  out.reserve(10 + header.size() + a.bytes.size());
  const char magic[] = "\x93NUMPY\x01\x00";
  out.insert(out.end(), magic, magic + 8);
  out.push_back(static_cast<std::uint8_t>(header.size() & 0xff));
  out.push_back(static_cast<std::uint8_t>(header.size() >> 8));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), a.bytes.begin(), a.bytes.end());
  write_file_atomic(path, out.data(), out.size());
}

Array3<cfloat> read_cube_npy(const std::string& path) {
  NpyArray a = read_npy(path);
  if (a.shape.size() != 3)
    throw Error(path + ": expected a 3-D array (channels, chirps, samples), got " + std::to_string(a.shape.size()) + "-D");
  Array3<cfloat> cube(a.shape[0], a.shape[1], a.shape[2]);
  const std::size_t n = cube.size();
  cfloat* dst = cube.data();
  if (a.dtype == NpyDtype::Complex64) {
    if (n > 0) std::memcpy(dst, a.bytes.data(), n * sizeof(cfloat));  // an empty cube has no buffers to copy
  } else if (a.dtype == NpyDtype::Float32) {
    const float* src = reinterpret_cast<const float*>(a.bytes.data());
    for (std::size_t i = 0; i < n; ++i) dst[i] = cfloat(src[i], 0.0f);
  } else {
    const std::int16_t* src = reinterpret_cast<const std::int16_t*>(a.bytes.data());
    for (std::size_t i = 0; i < n; ++i) dst[i] = cfloat(static_cast<float>(src[i]), 0.0f);
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(dst[i].real()) || !std::isfinite(dst[i].imag()))
      throw Error(path + ": element " + std::to_string(i) + " is NaN or infinite");
  return cube;
}

void write_cube_npy(const std::string& path, const Array3<cfloat>& cube) {
  NpyArray a;
  a.dtype = NpyDtype::Complex64;
  a.shape = {cube.dim(0), cube.dim(1), cube.dim(2)};
  a.bytes.resize(cube.size() * sizeof(cfloat));
  if (!a.bytes.empty()) std::memcpy(a.bytes.data(), cube.data(), a.bytes.size());  // an empty cube has null buffers
  write_npy(path, a);
}

void write_real_cube_npy(const std::string& path, const Array3<cfloat>& cube) {
  NpyArray a;
  a.dtype = NpyDtype::Float32;
  a.shape = {cube.dim(0), cube.dim(1), cube.dim(2)};
  a.bytes.resize(cube.size() * sizeof(float));
  float* dst = reinterpret_cast<float*>(a.bytes.data());
  for (std::size_t i = 0; i < cube.size(); ++i) dst[i] = cube.data()[i].real();
  write_npy(path, a);
}

void write_float_npy(const std::string& path, const std::vector<std::size_t>& shape, const float* data) {
  NpyArray a;
  a.dtype = NpyDtype::Float32;
  a.shape = shape;
  a.bytes.resize(a.element_count() * sizeof(float));
  if (!a.bytes.empty()) std::memcpy(a.bytes.data(), data, a.bytes.size());  // memcpy of null is UB even for 0 bytes
  write_npy(path, a);
}

}  // namespace r2s2
