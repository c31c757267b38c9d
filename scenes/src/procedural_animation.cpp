// Evaluation of SceneDescription animations with glTF 2.0's interpolation rules, so that generated
// trajectories can be checked (and sampled for ground truth) without a glTF loader.
#include <algorithm>
#include <cmath>

#include "r2s2/core/error.h"
#include "r2s2/scenes/scene_description.h"

namespace r2s2::scenes {
namespace {

using Mat4 = std::array<double, 16>;  // column-major

Mat4 trs_matrix(const Vec3d& t, const Quatd& q_in, const Vec3d& s) {
  double n = std::sqrt(q_in[0] * q_in[0] + q_in[1] * q_in[1] + q_in[2] * q_in[2] + q_in[3] * q_in[3]);
  double x = q_in[0] / n, y = q_in[1] / n, z = q_in[2] / n, w = q_in[3] / n;
  Mat4 m{};
  m[0] = (1 - 2 * (y * y + z * z)) * s[0];
  m[1] = (2 * (x * y + z * w)) * s[0];
  m[2] = (2 * (x * z - y * w)) * s[0];
  m[4] = (2 * (x * y - z * w)) * s[1];
  m[5] = (1 - 2 * (x * x + z * z)) * s[1];
  m[6] = (2 * (y * z + x * w)) * s[1];
  m[8] = (2 * (x * z + y * w)) * s[2];
  m[9] = (2 * (y * z - x * w)) * s[2];
  m[10] = (1 - 2 * (x * x + y * y)) * s[2];
  m[12] = t[0];
  m[13] = t[1];
  m[14] = t[2];
  m[15] = 1;
  return m;
}

Mat4 multiply(const Mat4& a, const Mat4& b) {
  Mat4 r{};
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row) {
      double v = 0;
      for (int k = 0; k < 4; ++k) v += a[k * 4 + row] * b[c * 4 + k];
      r[c * 4 + row] = v;
    }
  return r;
}

std::vector<double> slerp(const double* a, const double* b_in, double u) {
  double b[4] = {b_in[0], b_in[1], b_in[2], b_in[3]};
  double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (dot < 0) {  // shortest arc
    for (double& c : b) c = -c;
    dot = -dot;
  }
  double wa, wb;
  if (dot > 0.9995) {  // nearly parallel: linear blend is exact to rounding
    wa = 1 - u;
    wb = u;
  } else {
    double theta = std::acos(std::min(1.0, dot));
    wa = std::sin((1 - u) * theta) / std::sin(theta);
    wb = std::sin(u * theta) / std::sin(theta);
  }
  std::vector<double> r(4);
  double n = 0;
  for (int c = 0; c < 4; ++c) {
    r[static_cast<std::size_t>(c)] = wa * a[c] + wb * b[c];
    n += r[static_cast<std::size_t>(c)] * r[static_cast<std::size_t>(c)];
  }
  for (double& c : r) c /= std::sqrt(n);
  return r;
}

}  // namespace

std::vector<double> evaluate_track(const AnimationTrack& track, double t) {
  const std::size_t dim = track.path == AnimationPath::Rotation ? 4 : 3;
  const bool cubic = track.interpolation == AnimationInterpolation::CubicSpline;
  const std::size_t stride = cubic ? 3 * dim : dim;
  const std::size_t keys = track.times.size();
  if (keys == 0 || track.values.size() != keys * stride) throw Error("evaluate_track: keys and values do not match");
  auto value = [&](std::size_t k) { return track.values.data() + k * stride + (cubic ? dim : 0); };
  if (keys == 1 || t <= track.times.front()) return std::vector<double>(value(0), value(0) + dim);
  if (t >= track.times.back()) return std::vector<double>(value(keys - 1), value(keys - 1) + dim);
  std::size_t k1 = static_cast<std::size_t>(std::upper_bound(track.times.begin(), track.times.end(), t) - track.times.begin());
  std::size_t k0 = k1 - 1;
  const double t0 = track.times[k0], t1 = track.times[k1];
  const double dt = t1 - t0;
  const double u = (t - t0) / dt;
  std::vector<double> r(dim);
  switch (track.interpolation) {
    case AnimationInterpolation::Step:
      return std::vector<double>(value(k0), value(k0) + dim);
    case AnimationInterpolation::Linear:
      if (track.path == AnimationPath::Rotation) return slerp(value(k0), value(k1), u);
      for (std::size_t c = 0; c < dim; ++c) r[c] = value(k0)[c] * (1 - u) + value(k1)[c] * u;
      return r;
    case AnimationInterpolation::CubicSpline: {
      const double* v0 = value(k0);
      const double* b0 = track.values.data() + k0 * stride + 2 * dim;  // out-tangent of k0
      const double* a1 = track.values.data() + k1 * stride;            // in-tangent of k1
      const double* v1 = value(k1);
      double u2 = u * u, u3 = u2 * u;
      double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
      double n = 0;
      for (std::size_t c = 0; c < dim; ++c) {
        r[c] = h00 * v0[c] + h10 * dt * b0[c] + h01 * v1[c] + h11 * dt * a1[c];
        n += r[c] * r[c];
      }
      if (track.path == AnimationPath::Rotation)
        for (double& c : r) c /= std::sqrt(n);
      return r;
    }
  }
  return r;
}

std::array<double, 16> node_matrix_at(const SceneDescription& scene, int node, double t, bool world) {
  if (node < 0 || node >= static_cast<int>(scene.nodes.size())) throw Error("node_matrix_at: node index out of range");
  const SceneNode& n = scene.nodes[static_cast<std::size_t>(node)];
  Vec3d tr = n.translation, sc = n.scale;
  Quatd rot = n.rotation;
  for (const auto& a : scene.animations)
    for (const auto& track : a.tracks) {
      if (track.node != node) continue;
      std::vector<double> v = evaluate_track(track, t);
      if (track.path == AnimationPath::Translation) tr = {v[0], v[1], v[2]};
      if (track.path == AnimationPath::Scale) sc = {v[0], v[1], v[2]};
      if (track.path == AnimationPath::Rotation) rot = {v[0], v[1], v[2], v[3]};
    }
  Mat4 local = trs_matrix(tr, rot, sc);
  if (!world) return local;
  for (int p = 0; p < static_cast<int>(scene.nodes.size()); ++p) {
    const auto& ch = scene.nodes[static_cast<std::size_t>(p)].children;
    if (std::find(ch.begin(), ch.end(), node) != ch.end()) return multiply(node_matrix_at(scene, p, t, true), local);
  }
  return local;
}

int find_node(const SceneDescription& scene, const std::string& name) {
  for (std::size_t i = 0; i < scene.nodes.size(); ++i)
    if (scene.nodes[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace r2s2::scenes
