// Camera frames of the simulator written as PNG and OpenEXR beside the radar frame.
#include "camera_output.h"

#include <algorithm>
#include <cmath>

#include "r2s2/core/error.h"
#include "r2s2/core/image.h"

namespace r2s2::sim::detail {

std::vector<std::string> write_camera_frame(const std::string& stem, const CameraImage& img) {
  const std::size_t np = static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height);
  if (img.width < 1 || img.height < 1 || img.rgb.size() != 3 * np || img.depth_m.size() != np || img.object_id.size() != np)
    throw Error(stem + ": camera image has inconsistent sizes");
  std::vector<float> r(np), g(np), b(np);
  for (std::size_t i = 0; i < np; ++i) {
    r[i] = img.rgb[3 * i];
    g[i] = img.rgb[3 * i + 1];
    b[i] = img.rgb[3 * i + 2];
  }
  const std::string exr = stem + ".camera.exr", png = stem + ".camera.png";
  write_exr(exr, img.width, img.height,
            {{"R", r.data()}, {"G", g.data()}, {"B", b.data()}, {"depth", img.depth_m.data()}, {"object_id", img.object_id.data()}});
  RgbImage preview(img.width, img.height);
  auto srgb = [](float v) {
    const double c = std::clamp(static_cast<double>(v), 0.0, 1.0);
    const double s = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
    return static_cast<std::uint8_t>(std::lround(255 * s));
  };
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(x);
      preview.set(x, y, {srgb(r[i]), srgb(g[i]), srgb(b[i])});
    }
  write_png(png, preview);
  return {exr, png};
}

}  // namespace r2s2::sim::detail
