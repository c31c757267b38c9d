#pragma once
// Writing a camera render next to a dataset frame. With core's image I/O (r2s2/core/image.h) this is one
// multi-layer OpenEXR (R, G, B, depth, object_id) plus an 8-bit PNG preview; without it, three float32
// .npy files. Callers only see this function, so switching writers touches nothing else.
#include <string>
#include <vector>

#include "r2s2/sim/trace.h"

namespace r2s2::sim::detail {

// `stem` is DATASET/frames/NNNNNN; returns the paths written.
std::vector<std::string> write_camera_frame(const std::string& stem, const CameraImage& image);

}  // namespace r2s2::sim::detail
