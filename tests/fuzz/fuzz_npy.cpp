// Fuzz target: the .npy reader, from memory (parse_npy) and, for 3-D arrays, from a file (read_cube_npy).
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_common.h"
#include "r2s2/core/npy.h"

namespace {

std::size_t element_bytes(r2s2::NpyDtype d) {
  switch (d) {
    case r2s2::NpyDtype::Int16: return 2;
    case r2s2::NpyDtype::Float32: return 4;
    case r2s2::NpyDtype::Complex64: return 8;
  }
  return 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<std::uint8_t> bytes(data, data + size);
  return r2s2::fuzz::run_input([&] {
    const r2s2::NpyArray a = r2s2::parse_npy(bytes, "fuzz npy");
    r2s2::fuzz::check(a.bytes.size() == a.element_count() * element_bytes(a.dtype),
                      "parse_npy returned a payload whose size differs from shape x dtype");
    if (a.shape.size() != 3) return;
    // The cube reader widens to complex and rejects NaN/Inf; it reads a file, so the input goes to one.
    const std::string path = r2s2::fuzz::write_scratch("cube.npy", data, size);
    const r2s2::Array3<r2s2::cfloat> cube = r2s2::read_cube_npy(path);
    r2s2::fuzz::check(cube.dim(0) == a.shape[0] && cube.dim(1) == a.shape[1] && cube.dim(2) == a.shape[2],
                      "read_cube_npy shape differs from parse_npy's");
  });
}
