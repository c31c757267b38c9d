// Fuzz target: the TI capture description JSON reader (capture_description_from_json), its derived frame
// sizes and its writer's round trip. Radar presets named in an input resolve against configs/captures/.
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "r2s2/core/capture.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string base_dir = r2s2::fuzz::source_dir() + "/configs/captures";
  const std::string text(reinterpret_cast<const char*>(data), size);
  return r2s2::fuzz::run_input([&] {
    const r2s2::CaptureDescription c = r2s2::capture_description_from_json(text, "fuzz capture", base_dir);
    std::size_t sum = 0;
    for (std::size_t i = 0; i < c.subframes.size(); ++i) {
      r2s2::fuzz::check(c.subframe_offset(i) == sum, "subframe_offset is not the sum of the earlier sub-frames");
      sum += c.subframe_bytes(i);
    }
    r2s2::fuzz::check(c.frame_bytes() == sum, "frame_bytes is not the sum of the sub-frames");
    try {
      (void)c.find_subframe("");
    } catch (const r2s2::Error&) {
      // several sub-frames and no default: documented
    }
    // The normalised JSON (radars embedded) is what import records as provenance; it must reload unchanged.
    const std::string written = r2s2::capture_description_to_json(c);
    const r2s2::CaptureDescription again = r2s2::fuzz::must_succeed("re-reading a written capture description", [&] {
      return r2s2::capture_description_from_json(written, "rewritten", base_dir);
    });
    r2s2::fuzz::check(r2s2::capture_description_to_json(again) == written,
                      "capture description JSON round trip is not stable");
  });
}
