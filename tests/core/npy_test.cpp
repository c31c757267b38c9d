#include "r2s2/core/npy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {
namespace {

std::string tmp(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / "r2s2_npy_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

void expect_error_containing(const std::string& path, const std::string& text) {
  try {
    read_npy(path);
    FAIL() << "accepted " << path;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(Npy, ComplexCubeRoundTrip) {
  Array3<cfloat> a(3, 4, 5);
  for (std::size_t i = 0; i < a.size(); ++i) a.data()[i] = cfloat(static_cast<float>(i), -0.5f * static_cast<float>(i));
  write_cube_npy(tmp("c.npy"), a);
  Array3<cfloat> b = read_cube_npy(tmp("c.npy"));
  ASSERT_EQ(b.dim(0), 3u);
  ASSERT_EQ(b.dim(2), 5u);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(cfloat)), 0);
  // Header is padded so data starts on a 64-byte boundary (NumPy's own convention).
  auto bytes = read_binary_file(tmp("c.npy"));
  EXPECT_EQ((bytes.size() - a.size() * 8) % 64, 0u);
}

TEST(Npy, RealAndInt16Widen) {
  Array3<cfloat> a(2, 2, 2);
  for (std::size_t i = 0; i < a.size(); ++i) a.data()[i] = cfloat(static_cast<float>(i) - 3.0f, 0.0f);
  write_real_cube_npy(tmp("f.npy"), a);
  NpyArray raw = read_npy(tmp("f.npy"));
  EXPECT_EQ(raw.dtype, NpyDtype::Float32);
  Array3<cfloat> b = read_cube_npy(tmp("f.npy"));
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(b.data()[i], a.data()[i]);
  NpyArray i16;
  i16.dtype = NpyDtype::Int16;
  i16.shape = {1, 2, 3};
  std::int16_t vals[6] = {-32768, -1, 0, 1, 2, 32767};
  i16.bytes.assign(reinterpret_cast<std::uint8_t*>(vals), reinterpret_cast<std::uint8_t*>(vals) + 12);
  write_npy(tmp("i.npy"), i16);
  Array3<cfloat> c = read_cube_npy(tmp("i.npy"));
  for (int i = 0; i < 6; ++i) EXPECT_EQ(c.data()[i].real(), static_cast<float>(vals[i]));
}

TEST(Npy, BadFilesGiveClearErrors) {
  write_text_atomic(tmp("magic.npy"), "not numpy at all");
  expect_error_containing(tmp("magic.npy"), "bad magic");
  NpyArray a;
  a.dtype = NpyDtype::Float32;
  a.shape = {4, 4};
  a.bytes.resize(64);
  write_npy(tmp("ok.npy"), a);
  auto bytes = read_binary_file(tmp("ok.npy"));
  write_file_atomic(tmp("short.npy"), bytes.data(), bytes.size() - 4);
  expect_error_containing(tmp("short.npy"), "truncated data: expected 64 bytes, found 60");
  bytes.push_back(0);
  write_file_atomic(tmp("long.npy"), bytes.data(), bytes.size());
  expect_error_containing(tmp("long.npy"), "trailing data");
  std::string text(reinterpret_cast<const char*>(read_binary_file(tmp("ok.npy")).data()), bytes.size() - 1);
  std::string f8 = text;
  f8.replace(f8.find("<f4"), 3, "<f8");
  write_text_atomic(tmp("f8.npy"), f8);
  expect_error_containing(tmp("f8.npy"), "unsupported dtype '<f8'");
  std::string fortran = text;
  fortran.replace(fortran.find("False"), 5, "True ");
  write_text_atomic(tmp("fortran.npy"), fortran);
  expect_error_containing(tmp("fortran.npy"), "Fortran");
  std::string noshape = text;
  noshape.replace(noshape.find("'shape'"), 7, "'shope'");
  write_text_atomic(tmp("noshape.npy"), noshape);
  expect_error_containing(tmp("noshape.npy"), "no shape");
  expect_error_containing(tmp("missing.npy"), "missing.npy: no such file");
  // Regression (issue 15): hostile shapes. The header keeps its length: the padding shrinks as the shape grows.
  auto with_shape = [&](const std::string& name, const std::string& shape) {
    std::string t = text;
    t.replace(t.find("(4, 4)"), 6, shape);
    t.erase(t.rfind('\n') - (shape.size() - 6), shape.size() - 6);
    write_text_atomic(tmp(name), t);
    return tmp(name);
  };
  expect_error_containing(with_shape("neg.npy", "(-4, 4)"), "dimension '-4'");              // was read as positive
  expect_error_containing(with_shape("huge.npy", "(1099511627776, 4)"), "expected 17592186044416 bytes");  // 2^40: was "got 0"
  expect_error_containing(with_shape("wrap.npy", "(4294967296, 4294967296, 16)"), "claims more data");  // overflow
  expect_error_containing(with_shape("word.npy", "(4, x4)"), "dimension 'x4'");
  // A 2-D array is not a cube, and NaNs are rejected.
  EXPECT_THROW(read_cube_npy(tmp("ok.npy")), Error);
  Array3<cfloat> nan(1, 1, 2);
  nan(0, 0, 1) = cfloat(std::numeric_limits<float>::quiet_NaN(), 0);
  write_cube_npy(tmp("nan.npy"), nan);
  try {
    read_cube_npy(tmp("nan.npy"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("NaN"), std::string::npos);
  }
}

}  // namespace
}  // namespace r2s2
