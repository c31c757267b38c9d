#pragma once
// Small double-precision vector, quaternion and affine-transform helpers for the simulator's .cpp files.
#include <array>
#include <cmath>

#include "r2s2/core/constants.h"
#include "r2s2/core/radar_config.h"

namespace r2s2::sim::detail {

struct V3 {
  double x = 0, y = 0, z = 0;
  V3() = default;
  V3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
  explicit V3(const Vec3& v) : x(v[0]), y(v[1]), z(v[2]) {}
  Vec3 arr() const { return {x, y, z}; }
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator-(V3 a) { return {-a.x, -a.y, -a.z}; }
inline V3 operator*(double s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline V3 operator*(V3 a, double s) { return {s * a.x, s * a.y, s * a.z}; }
inline V3& operator+=(V3& a, V3 b) { return a = a + b; }
inline double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double norm(V3 a) { return std::sqrt(dot(a, a)); }
inline V3 normalized(V3 a) {
  double n = norm(a);
  return n > 0 ? (1.0 / n) * a : V3(0, 0, 0);
}

// 3x3 matrix, row-major.
struct M3 {
  double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  static M3 zero() {
    M3 z;
    for (auto& r : z.m)
      for (double& v : r) v = 0;
    return z;
  }
  V3 col(int c) const { return {m[0][c], m[1][c], m[2][c]}; }
  void set_col(int c, V3 v) {
    m[0][c] = v.x;
    m[1][c] = v.y;
    m[2][c] = v.z;
  }
};
inline V3 operator*(const M3& a, V3 v) {
  return {a.m[0][0] * v.x + a.m[0][1] * v.y + a.m[0][2] * v.z, a.m[1][0] * v.x + a.m[1][1] * v.y + a.m[1][2] * v.z,
          a.m[2][0] * v.x + a.m[2][1] * v.y + a.m[2][2] * v.z};
}
inline M3 operator*(const M3& a, const M3& b) {
  M3 r = M3::zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r.m[i][j] += a.m[i][k] * b.m[k][j];
  return r;
}
inline M3 operator+(const M3& a, const M3& b) {
  M3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = a.m[i][j] + b.m[i][j];
  return r;
}
inline M3 transpose(const M3& a) {
  M3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = a.m[j][i];
  return r;
}
inline double determinant(const M3& a) {
  return a.m[0][0] * (a.m[1][1] * a.m[2][2] - a.m[1][2] * a.m[2][1]) -
         a.m[0][1] * (a.m[1][0] * a.m[2][2] - a.m[1][2] * a.m[2][0]) +
         a.m[0][2] * (a.m[1][0] * a.m[2][1] - a.m[1][1] * a.m[2][0]);
}
// Inverse; a singular matrix (zero scale) gives the zero matrix.
inline M3 inverse(const M3& a) {
  const double d = determinant(a);
  M3 r = M3::zero();
  if (std::abs(d) < 1e-300) return r;
  const double s = 1.0 / d;
  r.m[0][0] = (a.m[1][1] * a.m[2][2] - a.m[1][2] * a.m[2][1]) * s;
  r.m[0][1] = (a.m[0][2] * a.m[2][1] - a.m[0][1] * a.m[2][2]) * s;
  r.m[0][2] = (a.m[0][1] * a.m[1][2] - a.m[0][2] * a.m[1][1]) * s;
  r.m[1][0] = (a.m[1][2] * a.m[2][0] - a.m[1][0] * a.m[2][2]) * s;
  r.m[1][1] = (a.m[0][0] * a.m[2][2] - a.m[0][2] * a.m[2][0]) * s;
  r.m[1][2] = (a.m[0][2] * a.m[1][0] - a.m[0][0] * a.m[1][2]) * s;
  r.m[2][0] = (a.m[1][0] * a.m[2][1] - a.m[1][1] * a.m[2][0]) * s;
  r.m[2][1] = (a.m[0][1] * a.m[2][0] - a.m[0][0] * a.m[2][1]) * s;
  r.m[2][2] = (a.m[0][0] * a.m[1][1] - a.m[0][1] * a.m[1][0]) * s;
  return r;
}

// x' = A x + b.
struct Affine {
  M3 a;
  V3 b;
  static Affine zero() {
    Affine z;
    z.a = M3::zero();
    return z;
  }
  V3 point(V3 p) const { return a * p + b; }
  V3 dir(V3 d) const { return a * d; }
};
inline Affine operator*(const Affine& p, const Affine& q) { return {p.a * q.a, p.a * q.b + p.b}; }
inline Affine inverse(const Affine& t) {
  M3 ai = inverse(t.a);
  return {ai, -(ai * t.b)};
}

// Quaternion (x, y, z, w).
struct Quat {
  double x = 0, y = 0, z = 0, w = 1;
};
inline double dot(const Quat& a, const Quat& b) { return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w; }
inline Quat normalized(Quat q) {
  double n = std::sqrt(dot(q, q));
  if (n <= 0) return Quat{};
  return {q.x / n, q.y / n, q.z / n, q.w / n};
}
inline M3 rotation_matrix(const Quat& q) {
  const double x = q.x, y = q.y, z = q.z, w = q.w;
  M3 r;
  r.m[0][0] = 1 - 2 * (y * y + z * z);
  r.m[0][1] = 2 * (x * y - z * w);
  r.m[0][2] = 2 * (x * z + y * w);
  r.m[1][0] = 2 * (x * y + z * w);
  r.m[1][1] = 1 - 2 * (x * x + z * z);
  r.m[1][2] = 2 * (y * z - x * w);
  r.m[2][0] = 2 * (x * z - y * w);
  r.m[2][1] = 2 * (y * z + x * w);
  r.m[2][2] = 1 - 2 * (x * x + y * y);
  return r;
}
// d R(q) / dt for a unit quaternion q with time derivative dq.
inline M3 rotation_matrix_rate(const Quat& q, const Quat& d) {
  const double x = q.x, y = q.y, z = q.z, w = q.w;
  M3 r;
  r.m[0][0] = -4 * (y * d.y + z * d.z);
  r.m[0][1] = 2 * (d.x * y + x * d.y - d.z * w - z * d.w);
  r.m[0][2] = 2 * (d.x * z + x * d.z + d.y * w + y * d.w);
  r.m[1][0] = 2 * (d.x * y + x * d.y + d.z * w + z * d.w);
  r.m[1][1] = -4 * (x * d.x + z * d.z);
  r.m[1][2] = 2 * (d.y * z + y * d.z - d.x * w - x * d.w);
  r.m[2][0] = 2 * (d.x * z + x * d.z - d.y * w - y * d.w);
  r.m[2][1] = 2 * (d.y * z + y * d.z + d.x * w + x * d.w);
  r.m[2][2] = -4 * (x * d.x + y * d.y);
  return r;
}
// Quaternion of a proper rotation matrix (Shepperd's method).
inline Quat quaternion_of(const M3& r) {
  Quat q;
  const double tr = r.m[0][0] + r.m[1][1] + r.m[2][2];
  if (tr > 0) {
    double s = std::sqrt(tr + 1.0) * 2;
    q.w = 0.25 * s;
    q.x = (r.m[2][1] - r.m[1][2]) / s;
    q.y = (r.m[0][2] - r.m[2][0]) / s;
    q.z = (r.m[1][0] - r.m[0][1]) / s;
  } else if (r.m[0][0] > r.m[1][1] && r.m[0][0] > r.m[2][2]) {
    double s = std::sqrt(1.0 + r.m[0][0] - r.m[1][1] - r.m[2][2]) * 2;
    q.w = (r.m[2][1] - r.m[1][2]) / s;
    q.x = 0.25 * s;
    q.y = (r.m[0][1] + r.m[1][0]) / s;
    q.z = (r.m[0][2] + r.m[2][0]) / s;
  } else if (r.m[1][1] > r.m[2][2]) {
    double s = std::sqrt(1.0 + r.m[1][1] - r.m[0][0] - r.m[2][2]) * 2;
    q.w = (r.m[0][2] - r.m[2][0]) / s;
    q.x = (r.m[0][1] + r.m[1][0]) / s;
    q.y = 0.25 * s;
    q.z = (r.m[1][2] + r.m[2][1]) / s;
  } else {
    double s = std::sqrt(1.0 + r.m[2][2] - r.m[0][0] - r.m[1][1]) * 2;
    q.w = (r.m[1][0] - r.m[0][1]) / s;
    q.x = (r.m[0][2] + r.m[2][0]) / s;
    q.y = (r.m[1][2] + r.m[2][1]) / s;
    q.z = 0.25 * s;
  }
  q = normalized(q);
  if (q.w < 0) q = {-q.x, -q.y, -q.z, -q.w};
  return q;
}
// The rotation part of a linear map with scale (Gram-Schmidt on the columns, keeping column 2 = -forward
// exact first so the look direction of a scaled node is preserved).
inline M3 orthonormalized(const M3& a) {
  V3 z = normalized(a.col(2));
  V3 y = normalized(a.col(1) - dot(a.col(1), z) * z);
  V3 x = cross(y, z);
  M3 r;
  r.set_col(0, x);
  r.set_col(1, y);
  r.set_col(2, z);
  return r;
}


}  // namespace r2s2::sim::detail
