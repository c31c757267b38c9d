#pragma once
// The default radar material table (scenes/reference/materials.json, compiled in by CMake).
namespace r2s2::sim::detail {
const char* default_materials_json();
}  // namespace r2s2::sim::detail
