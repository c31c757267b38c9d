#pragma once
// NumPy .npy read and write (format 1.0/2.0/3.0 read, 1.0 written), C order, little-endian.
// Supported dtypes: int16 (<i2), float32 (<f4), complex64 (<c8). Writes are atomic.
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/core/array.h"

namespace r2s2 {

enum class NpyDtype { Int16, Float32, Complex64 };

struct NpyArray {
  NpyDtype dtype = NpyDtype::Float32;
  std::vector<std::size_t> shape;
  std::vector<std::uint8_t> bytes;  // raw little-endian element data, C order
  std::size_t element_count() const;
};

// What an .npy header says, checked against the file's size: a truncated or oversized file is an error.
struct NpyHeader {
  NpyDtype dtype = NpyDtype::Float32;
  std::vector<std::size_t> shape;
  std::size_t data_offset = 0;  // bytes, where the element data starts
  std::size_t data_bytes = 0;   // bytes of element data, shape x dtype size
};

NpyArray read_npy(const std::string& path);
// Reads only the header (a cheap completeness check for large files); errors name path.
NpyHeader read_npy_header(const std::string& path);
// Parses an in-memory .npy image; `source` names it in errors.
NpyArray parse_npy(const std::vector<std::uint8_t>& file_bytes, const std::string& source);
void write_npy(const std::string& path, const NpyArray& array);

// Typed helpers for 3-D cubes. read_cube_npy accepts any supported dtype and widens it to complex
// (real dtypes get zero imaginary parts); it rejects arrays that are not 3-D or contain NaN/Inf.
Array3<cfloat> read_cube_npy(const std::string& path);
void write_cube_npy(const std::string& path, const Array3<cfloat>& cube);           // complex64
void write_real_cube_npy(const std::string& path, const Array3<cfloat>& cube);      // float32 of real parts
void write_float_npy(const std::string& path, const std::vector<std::size_t>& shape, const float* data);

}  // namespace r2s2
